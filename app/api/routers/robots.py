"""``/robots``: the same verbs for every registered robot (fk, ik, singularities, extras).

Routes are plain ``def`` so FastAPI runs them in its thread pool, off the event loop, except
FK and IK: their calls are often tiny, so :class:`app.api.offload.Offload` runs them inline
when their measured cost is (the thread hand-off cost as much as a 2RPR-PR FK). Routes only
translate JSON <-> arrays; the maths is in ``robots/`` and ``kinematics/``.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np
from fastapi import APIRouter, Body, HTTPException, Request

import robots
from app.api import options, schemas
from app.api.cancel import cancellable_route
from app.api.deps import RobotDep
from app.api.offload import Offload, batch_rows
from app.api.options import Options, option_values
from app.api.responses import FastJSONResponse as JSONResponse
from kinematics import FieldError
from kinematics.cancel import checkpoint
from robots import FKSolutions, IKSolutions, Robot

router = APIRouter(prefix="/robots", tags=["robots"])
#: per-(kind, verb) cost model deciding inline vs thread pool
OFFLOAD = Offload()
#: an FK batch of the robot's largest size is computed in this many chunks
FK_CHUNKS = 32


@router.get("", response_model=list[schemas.RobotInfo])
def list_robots() -> list[dict[str, Any]]:
    return [r.describe() for r in robots.REGISTRY.values()]


@router.get("/{kind}", response_model=schemas.RobotInfo)
def describe_robot(robot: RobotDep) -> dict[str, Any]:
    return robot.describe()


@router.post("/{kind}/fk", response_model=schemas.FKResponse)
async def forward_kinematics(robot: RobotDep, req: schemas.FKRequest, request: Request) -> JSONResponse:
    return await OFFLOAD.run((robot.kind, "fk"), batch_rows(req.joints), _fk, robot, req, request=request)


def _add_ik_route(kind: str, model: type[Options]) -> None:
    """``POST /robots/{kind}/ik`` with the robot's IK options model as its body."""
    robot = robots.get(kind)

    async def endpoint(req: Options, request: Request) -> JSONResponse:
        options = option_values(req)
        pose = options.pop("pose")
        rows = batch_rows(pose)
        return await OFFLOAD.run((kind, "ik"), rows, _ik, robot, req.geometry, pose, options, request=request)

    endpoint.__annotations__ = {"req": model, "request": Request, "return": JSONResponse}
    router.add_api_route(
        f"/{kind}/ik", endpoint, methods=["POST"], name=f"{kind}_ik", response_model=schemas.IKResponse
    )


for _kind, _model in options.IK.items():
    _add_ik_route(_kind, _model)


@router.post("/{kind}/ik", response_model=schemas.IKResponse)
async def inverse_kinematics(robot: RobotDep, req: schemas.IKRequest, request: Request) -> JSONResponse:
    extra = ik_options(robot, dict(req.model_extra or {}))
    rows = batch_rows(req.pose)
    return await OFFLOAD.run(
        (robot.kind, "ik"), rows, _ik, robot, req.geometry, req.pose, extra, request=request
    )


def _fk(robot: Robot, req: schemas.FKRequest) -> JSONResponse:
    g = robot.geometry(req.geometry)
    q = robot.parse_joints(req.joints)
    if q.ndim == 2 and q.shape[0] > robot.max_fk_batch:
        raise FieldError(
            "joints",
            f"{robot.kind} FK batches hold at most {robot.max_fk_batch} rows (computed while you wait); "
            "use fk-track to follow a path",
        )
    sols = _fk_chunks(robot, g, q)
    # joints outside the limits (but inside the declared ranges) are computed and flagged
    inside = robot.within_limits(g, q).tolist()
    if q.ndim == 1:
        return JSONResponse(
            {"solutions": fk_solutions(robot, sols, [()], None)[0], "joints_within_limits": inside}
        )
    order = robot.track(sols) if req.track else None
    batch = fk_solutions(robot, sols, [(b,) for b in range(q.shape[0])], order)
    return JSONResponse({"batch": batch, "joints_within_limits": inside})


def _fk_chunks(robot: Robot, g: Any, q: np.ndarray) -> FKSolutions:
    """``robot.fk`` of a batch in :data:`FK_CHUNKS` chunks (of the robot's largest batch),
    with a cancellation checkpoint before each: a client that disconnects stops the batch."""
    rows = max(1, robot.max_fk_batch // FK_CHUNKS)
    if q.ndim == 1 or len(q) <= rows:
        return robot.fk(g, q)
    parts = []
    for i in range(0, len(q), rows):
        checkpoint()
        parts.append(robot.fk(g, q[i : i + rows]))
    return FKSolutions.concatenate(parts)


def _ik(robot: Robot, geometry: dict[str, Any] | None, pose: Any, options: dict[str, Any]) -> JSONResponse:
    g = robot.geometry(geometry)
    x = robot.parse_pose(pose)
    sols = robot.ik(g, x, **options)
    w = sols.joints.shape[-2]
    if x.ndim == 1:
        return JSONResponse({"solutions": [ik_solution(robot, sols, (i,)) for i in range(w)]})
    return JSONResponse(
        {"batch": [[ik_solution(robot, sols, (b, i)) for i in range(w)] for b in range(x.shape[0])]}
    )


def _singularities(robot: Robot, body: dict[str, Any]) -> JSONResponse:
    options = dict(body)
    g = robot.geometry(options.pop("geometry", None))
    curves = robot.singularities(g, **options)
    return JSONResponse(
        {
            "curves": [
                {
                    "type": c.type,
                    "label": c.label,
                    "points": [
                        {"joints": robot.joints_dict(qj), "pose": robot.pose_dict(xj)}
                        for qj, xj in zip(c.joints, c.pose, strict=True)
                    ],
                }
                for c in curves
            ]
        }
    )


def _verb(robot: Robot, verb: str, body: dict[str, Any]) -> JSONResponse:
    handlers = robot.extra_verbs()
    if verb not in handlers:
        raise HTTPException(404, f"{robot.kind} has no verb {verb!r}; has {sorted(handlers)}")
    options = dict(body)
    g = robot.geometry(options.pop("geometry", None))
    return JSONResponse(handlers[verb](g, options))


def _add_option_route(kind: str, verb: str, model: type[Options]) -> None:
    """``POST /robots/{kind}/{verb}`` with the verb's options model as its body."""
    robot = robots.get(kind)
    required = any(f.is_required() for f in model.model_fields.values())

    def endpoint(body: Options | None = None) -> JSONResponse:
        values = {
            "geometry": None if body is None else body.geometry,
            **option_values(body or model.model_validate({})),
        }
        if verb == "singularities":
            return _singularities(robot, values)
        return _verb(robot, verb, values)

    endpoint.__annotations__ = {"body": model if required else model | None, "return": JSONResponse}
    if required:
        endpoint.__defaults__ = None
    router.add_api_route(
        f"/{kind}/{verb}",
        cancellable_route(endpoint),
        methods=["POST"],
        name=f"{kind}_{verb}",
        summary=f"{robot.name}: {verb}",
        description=model.__doc__ or "",
        response_model=schemas.SingularitiesResponse if verb == "singularities" else None,
    )


for _kind in robots.REGISTRY:
    if _kind in options.SINGULARITIES:
        _add_option_route(_kind, "singularities", options.SINGULARITIES[_kind])
for (_kind, _verb_name), _model in options.VERBS.items():
    _add_option_route(_kind, _verb_name, _model)


@router.post("/{kind}/singularities", include_in_schema=False)
@cancellable_route
def singularities(
    robot: RobotDep,
    body: dict[str, Any] = Body(default_factory=dict),  # noqa: B008
) -> JSONResponse:
    """A robot without an options model (none today: tests/app/test_api_options.py)."""
    return _singularities(robot, body)


@router.post("/{kind}/{verb}", include_in_schema=False)
@cancellable_route
def robot_verb(
    robot: RobotDep,
    verb: str,
    body: dict[str, Any] = Body(default_factory=dict),  # noqa: B008
) -> JSONResponse:
    """Robot-specific verbs (e.g. ``hyrecro/psik``), listed by ``Robot.extra_verbs``: the
    404 of an unknown verb, and the verbs without an options model."""
    return _verb(robot, verb, body)


def ik_options(robot: Robot, extra: dict[str, Any]) -> dict[str, Any]:
    """The extra IK request fields, checked against the keyword-only parameters of
    ``robot.ik`` (FieldError naming the first unknown field)."""
    params = inspect.signature(robot.ik).parameters.values()
    accepted = {p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY}
    unknown = sorted(set(extra) - accepted)
    if unknown:
        raise FieldError(unknown[0], f"unknown field; {robot.kind} IK accepts {sorted(accepted)}")
    return extra


def _named(names: tuple[str, ...], values: np.ndarray) -> dict[str, float]:
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def fk_solutions(
    robot: Robot, sols: FKSolutions, rows: list[tuple], order: np.ndarray | None
) -> list[list[dict[str, Any]]]:
    """JSON of every solution of every batch row (``order[b]``: tracked label order).

    Converts whole arrays with ``tolist`` once (10^4 x 6 solutions in ~0.1 s); robots that
    customise ``pose_dict`` or ``solution_extra`` go through them per solution.
    """
    custom = type(robot).pose_dict is not Robot.pose_dict or (
        type(robot).solution_extra is not Robot.solution_extra
    )
    out = []
    if custom:
        for r in rows:
            idx = order[r[0]] if order is not None else range(sols.count)
            out.append([fk_solution(robot, sols, (*r, int(i))) for i in idx])
        return out
    names = robot.pose_names
    re, im = np.real(sols.pose).tolist(), np.imag(sols.pose).tolist()
    real, mult = sols.real.tolist(), sols.multiplicity.tolist()
    if not rows[0]:  # single configuration: add the batch axis
        re, im, real, mult = [re], [im], [real], [mult]
        rows = [(0,)]
    for (b,) in rows:
        idx = order[b].tolist() if order is not None else range(sols.count)
        sol = []
        for i in idx:
            d: dict[str, Any] = {
                "pose": dict(zip(names, re[b][i], strict=True)),
                "imag": dict(zip(names, im[b][i], strict=True)),
                "real": real[b][i],
            }
            if mult[b][i] > 0:
                d["multiplicity"] = mult[b][i]
            sol.append(d)
        out.append(sol)
    return out


def fk_solution(robot: Robot, sols: FKSolutions, index: tuple) -> dict[str, Any]:
    x = sols.pose[index]
    out: dict[str, Any] = {
        "pose": robot.pose_dict(np.real(x)),
        "imag": robot.pose_dict(np.imag(x)),
        "real": bool(sols.real[index]),
    }
    m = int(sols.multiplicity[index])
    if m > 0:
        out["multiplicity"] = m
    out.update(robot.solution_extra(sols.extra, index))
    return out


def ik_solution(robot: Robot, sols: IKSolutions, index: tuple) -> dict[str, Any]:
    out: dict[str, Any] = {
        "joints": robot.joints_dict(sols.joints[index]),
        "real": bool(sols.real[index]),
        "within_limits": bool(sols.within_limits[index]),
    }
    if not sols.real[index]:
        out["joints_imag"] = _named(robot.joint_names, np.imag(sols.joints[index]))
    out.update(robot.solution_extra(sols.extra, index))
    return out


__all__ = ["router", "FieldError"]
