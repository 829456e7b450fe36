"""The workspace job (thesis ch. 6): :class:`WorkspacePlan`, its validation from the JSON of
``POST /robots/{kind}/workspace``, the box suggested for it and its run on a worker."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal

import numpy as np

import robots
from app.jobs import exports as X
from app.jobs.kinds import CancelFn, ProgressFn, ResultCodec, register_plan
from app.results import WORKSPACE_CODEC
from kinematics import FieldError, check_int, check_number
from kinematics import workspace as W
from robots import WorkspaceSpec, orientation_names

Method = Literal["uniform", "beta", "gg"]

#: Limits of one job (a job must end: every run has a time budget).
MAX_TIME_BUDGET_S = 3600.0
DEFAULT_GG_BUDGET_S = 600.0
DEFAULT_POINTS = 100_000
MAX_POINTS = 50_000_000


@register_plan
@dataclass(frozen=True)
class WorkspacePlan:
    """One validated workspace computation (plain data, sent to a worker): a
    :class:`app.jobs.kinds.JobPlan` of kind ``"workspace"``."""

    job_kind: ClassVar[str] = "workspace"
    export_formats: ClassVar[tuple[str, ...]] = X.FORMATS
    codec: ClassVar[ResultCodec] = WORKSPACE_CODEC

    kind: str
    geometry: Mapping[str, Any] | None
    spec: WorkspaceSpec
    box_lo: tuple[float, ...]
    box_hi: tuple[float, ...]
    cells: tuple[int, ...]
    method: Method
    beta: float | None
    points: int | None
    time_budget_s: float
    gg: W.GGParams
    seed: int
    cell_capacity: int
    axes: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()
    #: wall-clock time (``time.time()``) by which the run must end: the time budget counts
    #: from the request (the click in the lab), queueing and set-up included
    deadline: float | None = None

    def build(self) -> tuple[W.Problem, W.CellGrid]:
        robot = robots.get(self.kind)
        g = robot.geometry(self.geometry)
        return robot.workspace_problem(g, self.spec), W.grid_from(self.box_lo, self.box_hi, self.cells)

    def run(self, progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> W.WorkspaceResult:
        return run_plan(self, progress, cancel)

    def result_json(self, result: W.WorkspaceResult) -> dict[str, Any]:
        return X.result_json(result, self)

    def fraction(self, result: W.WorkspaceResult) -> float:
        """The fraction of the grid's cells the result reached."""
        return round(min(1.0, result.cells_reached / max(1, result.grid.size)), 6)

    def export(self, result: W.WorkspaceResult, fmt: str, subset: str = "all") -> tuple[bytes, str]:
        return X.export_workspace(result, self, fmt, subset)


def plan_workspace(kind: str, body: Mapping[str, Any]) -> WorkspacePlan:
    """Validate a workspace request (the JSON of ``POST /robots/{kind}/workspace``, already
    structurally checked by pydantic); FieldError names the offending field."""
    robot = robots.get(kind)
    g = robot.geometry(body.get("geometry"))
    box = body.get("box") or {}
    lo, hi, cells = box.get("min"), box.get("max"), box.get("cells")
    for name, v in (("min", lo), ("max", hi), ("cells", cells)):
        if not isinstance(v, list | tuple) or not v:
            raise FieldError(f"box.{name}", "required: a list with one entry per workspace axis")
    spec = WorkspaceSpec(
        type=body.get("type", "reachable"),
        orientation=body.get("orientation"),
        tolerance=body.get("tolerance"),
        constraint=body.get("constraint", "inequalities"),
        collisions=bool(body.get("collisions", True)),
        box_lo=tuple(float(v) for v in lo),
        box_hi=tuple(float(v) for v in hi),
        coordinates=body.get("coordinates", "actuated"),
    )
    problem = robot.workspace_problem(g, spec)  # validates type/orientation/tolerance now
    # a robot may refuse a map only when it runs (e.g. a too slow FK): probe it once here
    problem.map(problem.space.sample(np.random.default_rng(0), 2))
    axes = problem.axes
    for name, v in (("min", lo), ("max", hi), ("cells", cells)):
        if len(v) != len(axes):
            raise FieldError(f"box.{name}", f"needs {len(axes)} entries, one per axis {list(axes)}")
    grid = W.grid_from(lo, hi, cells)
    method = body.get("method", "gg")
    if method not in ("uniform", "beta", "gg"):
        raise FieldError("method", "must be 'uniform', 'beta' or 'gg'")
    beta = body.get("beta")
    if beta is not None and method != "beta":
        raise FieldError("beta", "only with method 'beta' (GG seeds use gg.seed_beta)")
    if method == "beta":
        beta = W.check_beta(0.1 if beta is None else beta, "beta")
    points = body.get("points")
    budget = body.get("time_budget_s")
    if points is not None:
        check_int(points, "points", 1, MAX_POINTS)
    if budget is not None:
        check_number(budget, "time_budget_s", 0.0, MAX_TIME_BUDGET_S, open_lo=True)
    if method != "gg" and points is None and budget is None:
        points = DEFAULT_POINTS
    if budget is None:
        budget = DEFAULT_GG_BUDGET_S if method == "gg" or points is not None else None
    gg_body = dict(body.get("gg") or {})
    if gg_body and method != "gg":
        raise FieldError("gg", "only with method 'gg'")
    try:
        gg = W.GGParams(**gg_body)
    except TypeError as exc:
        raise FieldError("gg", str(exc)) from None
    capacity = body.get("cell_capacity", gg.Nc if method == "gg" else 10)
    check_int(capacity, "cell_capacity", 1, 1000)
    if grid.size * (gg.Nc if method == "gg" else capacity) > W.MAX_SLOTS:
        raise FieldError("box.cells", f"cells x points per cell must be <= {W.MAX_SLOTS}")
    seed = body.get("seed", 0)
    check_int(seed, "seed", 0, 2**63 - 1)
    return WorkspacePlan(
        kind=kind,
        geometry=body.get("geometry"),
        spec=spec,
        box_lo=tuple(float(v) for v in lo),
        box_hi=tuple(float(v) for v in hi),
        cells=tuple(int(c) for c in cells),
        method=method,
        beta=beta,
        points=points,
        time_budget_s=float(budget) if budget is not None else MAX_TIME_BUDGET_S,
        gg=gg,
        seed=int(seed),
        cell_capacity=int(capacity),
        axes=tuple(axes),
        joint_names=tuple(problem.space.names),
    )


def suggest_box(
    kind: str,
    body: Mapping[str, Any],
    samples: int = 20_000,
    *,
    around: tuple[Sequence[float], float] | None = None,
    time_limit_s: float | None = None,
) -> dict[str, list]:
    """A box B around a quick classical sample of the workspace described by ``body`` (its
    ``box`` is ignored), for callers that do not know the extent (the lab).

    ``constraint="solve"`` samples the task-space axes: their box comes from the reachable
    workspace sampled through the FK, or, for a robot whose FK is too slow to sample (the
    Stewart), from IK samples in the cube ``around = (centre, half-width)`` (e.g. the current
    position and the robot's size). ``time_limit_s`` stops the sampling early (after at least
    one batch with a valid point)."""
    robot = robots.get(kind)
    g = robot.geometry(body.get("geometry"))
    probe = dict(body)
    spec = WorkspaceSpec(
        type=probe.get("type", "reachable"),
        orientation=probe.get("orientation"),
        tolerance=probe.get("tolerance"),
        constraint=probe.get("constraint", "inequalities"),
        collisions=bool(probe.get("collisions", True)),
        coordinates=probe.get("coordinates", "actuated"),
    )
    if spec.type == "constant-orientation" and spec.constraint == "solve":
        axes = robot.workspace_axes()
        try:  # the independent coordinates may be the position itself: bound the reachable one
            reach = robot.workspace_problem(g, WorkspaceSpec(collisions=spec.collisions))
            lo, hi = _sampled_box(reach, samples, time_limit_s)
        except FieldError as exc:
            if exc.field != "constraint" or around is None:
                raise
            centre, half = np.asarray(around[0], dtype=float)[: len(axes)], float(around[1])
            lo, hi = centre - half, centre + half
            # few samples of a large cube hit the workspace: search again in the box they
            # give, grown by half its size on every side
            limit = None if time_limit_s is None else time_limit_s / 2
            spec = replace(spec, box_lo=tuple(lo), box_hi=tuple(hi))
            lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, limit, beta=None)
            lo, hi = lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo)
            time_limit_s = limit
        spec = replace(spec, box_lo=tuple(lo), box_hi=tuple(hi))
        lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, time_limit_s, beta=None)
        d = len(axes)
        lo, hi = lo[:d], hi[:d]
    else:
        lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, time_limit_s)
    return {"min": [float(v) for v in lo], "max": [float(v) for v in hi]}


def workspace_modes(kind: str, geometry: Mapping[str, Any] | None = None) -> list[tuple[str, str]]:
    """The ``(type, constraint)`` pairs the robot can compute (a robot may refuse one, e.g.
    the Stewart refuses sampling its joints through the 40-path FK), each probed on two
    samples; a reachable workspace has no constraint (``""``)."""
    robot = robots.get(kind)
    g = robot.geometry(geometry)
    axes = robot.workspace_axes()
    x0 = np.zeros(len(robot.pose_names))
    orientation = {n: float(x0[robot.pose_names.index(n)]) for n in orientation_names(robot)}
    candidates = [("reachable", "", WorkspaceSpec())]
    if orientation:
        for constraint in ("inequalities", "solve"):
            spec = WorkspaceSpec(
                type="constant-orientation",
                orientation=orientation,
                constraint=constraint,  # type: ignore[arg-type]
                box_lo=(0.0,) * len(axes),
                box_hi=(1.0,) * len(axes),
            )
            candidates.append(("constant-orientation", constraint, spec))
    out = []
    for type_, constraint, spec in candidates:
        try:
            problem = robot.workspace_problem(g, spec)
            problem.map(problem.space.sample(np.random.default_rng(0), 2))
        except FieldError:
            continue
        out.append((type_, constraint))
    return out


def _sampled_box(
    problem: W.Problem, samples: int, time_limit_s: float | None, beta: float | None = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`kinematics.workspace.bounding_box` of up to ``samples`` samples, drawn in
    batches of 2,000 until ``time_limit_s`` (the union of the batches' boxes)."""
    if time_limit_s is None:
        return W.bounding_box(problem, samples, beta=beta)
    end = time.monotonic() + time_limit_s
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    done = 0
    while done < samples and (not boxes or time.monotonic() < end):
        n = min(2000, samples - done)
        try:
            boxes.append(W.bounding_box(problem, n, seed=len(boxes) + done, beta=beta))
        except FieldError as exc:
            if exc.field != "box":  # not just "no valid point in this batch"
                raise
        done += n
    if not boxes:
        raise FieldError("box", f"no valid point among {done} samples: give the box explicitly")
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def run_plan(
    plan: WorkspacePlan,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> W.WorkspaceResult:
    """Run one plan (in a worker, or inline in tests and scripts)."""
    problem, grid = plan.build()
    if plan.method == "gg":
        return W.gaussian_growth(
            problem,
            grid,
            plan.gg,
            time_budget_s=plan.time_budget_s,
            max_points=plan.points,
            seed=plan.seed,
            progress=progress,
            cancel=cancel,
        )
    return W.monte_carlo(
        problem,
        grid,
        beta=plan.beta if plan.method == "beta" else None,
        points=plan.points,
        time_budget_s=plan.time_budget_s,
        capacity=plan.cell_capacity,
        seed=plan.seed,
        progress=progress,
        cancel=cancel,
    )
