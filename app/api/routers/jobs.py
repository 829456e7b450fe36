"""``/jobs``, ``/robots/{kind}/workspace[-sweep]`` and ``/robots/{kind}/barriers``: workspaces
(ch. 6) and interior barriers (ch. 7) as background jobs.

Routes are plain ``def`` (FastAPI's thread pool) and only translate JSON; validation is
:func:`app.jobs.plan_workspace` (FieldError -> 422 naming the field), the maths runs on the
Dask workers.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, HTTPException, Query, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field

from app.api.deps import RobotDep
from app.barriers import plan_barriers
from app.jobs import ClusterUnavailable, JobManager, JobNotFound, JobNotReady, QueueFull, export

router = APIRouter(prefix="/jobs", tags=["jobs"])
robot_router = APIRouter(prefix="/robots", tags=["robots", "jobs"])


class _Model(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, extra="forbid")


class BoxIn(_Model):
    min: list[float] = Field(..., description="lower corner, one entry per workspace axis")
    max: list[float] = Field(..., description="upper corner")
    cells: list[int] = Field(..., description="cells per axis (nx, ny[, nz]); 1 = not split")


class GGIn(_Model):
    seeds: int | None = Field(None, description="N_s valid seed points (stage 1)")
    seed_beta: float | None = Field(None, description="beta of the seed sampling (1 = uniform)")
    Nc: int | None = Field(None, description="points per cell")
    nf_max: int | None = Field(None, description="consecutive failures before sigma /= omega")
    omega: float | None = Field(None, description="sigma divider (> 1)")
    sigma_init_factor: float | None = Field(None, description="sigma_init = factor * Delta q")


class WorkspaceRequest(_Model):
    geometry: dict[str, Any] | None = Field(None, description="overrides of the default design")
    type: Literal["reachable", "constant-orientation"] = "reachable"
    orientation: dict[str, Any] | None = Field(
        None, description="{pose name: value} of the coordinates outside the workspace axes"
    )
    tolerance: float | None = Field(None, description="epsilon of the inequalities (6.16)")
    constraint: Literal["inequalities", "solve"] = Field(
        "inequalities", description="constant orientation by narrow inequalities or by IK"
    )
    coordinates: str = Field("actuated", description="what is sampled (HyReCRo: or 'intermediate')")
    method: Literal["uniform", "beta", "gg"] = "gg"
    beta: float | None = Field(None, description="U-shaped beta parameter in (0, 1]")
    box: BoxIn
    points: int | None = Field(None, description="stop after this many points")
    time_budget_s: float | None = Field(None, description="stop after this many seconds")
    gg: GGIn | None = None
    cell_capacity: int | None = Field(None, description="points kept per cell (classical)")
    collisions: bool = True
    seed: int = 0


class SweepRequest(WorkspaceRequest):
    parameter: str = Field(..., description="geometry field to vary, e.g. 'h'")
    values: list[float] = Field(..., description="one workspace per value")


class JobCreated(BaseModel):
    job: str
    jobs: list[str] | None = None


class JobResultOut(BaseModel):
    model_config = ConfigDict(extra="allow")
    points: int
    cells_reached: int
    boundary_cells: int
    seconds: float


class JobStatusOut(BaseModel):
    model_config = ConfigDict(extra="allow")
    job: str
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: float
    result: dict[str, Any] | None = None
    error: str | None = None
    #: seconds from the request to the start of the run (queueing, worker set-up); the time
    #: budget counts from the request, so the run gets what is left of it
    setup_s: float | None = None


class GridIn(_Model):
    min: list[float] = Field(..., description="lower corner of the task box T (two task axes)")
    max: list[float] = Field(..., description="upper corner of T")
    counts: list[int] = Field(..., description="N_t nodes per task axis (Algorithm 8, lines 2-5)")


class BarrierRequest(_Model):
    geometry: dict[str, Any] | None = Field(None, description="overrides of the default design")
    grid: GridIn
    fixed: dict[str, float] | None = Field(
        None, description="fixed task coordinates (Stewart: x, alpha, and beta when r = 1)"
    )
    r: int | None = Field(
        None,
        description="self-motion manifold dimension (Stewart: 1, beta fixed, 7.3.1; 2, beta passive, 7.3.2)",
    )
    n_s: int | None = Field(None, description="N_s sweep points per joint axis (Algorithm 5)")
    sigma_c: float | None = Field(None, description="clustering factor (Algorithm 6)")
    sigma_m: float | None = Field(None, description="matching factor (7.7)")
    orientation: Literal["same", "rz90"] | None = Field(
        None, description="HyReCRo: R of foot B (7.20 / 7.21)"
    )
    n_a: int | None = Field(None, description="HyReCRo: draws per feasible region R_f")
    collisions: bool | None = None
    seed: int | None = None
    time_budget_s: float | None = Field(None, description="stop (partial result) after this many seconds")


def get_jobs(request: Request) -> JobManager:
    return request.app.state.jobs


JobsDep = Annotated[JobManager, Depends(get_jobs)]


def _body(req: WorkspaceRequest) -> dict[str, Any]:
    body = req.model_dump(exclude_none=True, exclude={"parameter", "values"})
    if "gg" in body and not body["gg"]:
        body.pop("gg")
    return body


def _owner(request: Request) -> str:
    """The client address a job is counted against (per-client queue cap)."""
    return request.client.host if request.client else ""


def _queue_full(exc: QueueFull) -> HTTPException:
    return HTTPException(429, str(exc), headers={"Retry-After": str(exc.retry_after)})


@robot_router.post(
    "/{kind}/workspace",
    status_code=202,
    response_model=JobCreated,
    responses={429: {"description": "too many queued or running jobs (see Retry-After)"}},
)
def start_workspace(
    robot: RobotDep, jobs: JobsDep, req: WorkspaceRequest, request: Request
) -> dict[str, Any]:
    """Start a workspace job (thesis ch. 6); poll ``GET /jobs/{job}``."""
    try:
        return {"job": jobs.submit_workspace(robot.kind, _body(req), _owner(request))}
    except ClusterUnavailable as exc:
        raise HTTPException(503, str(exc)) from None
    except QueueFull as exc:
        raise _queue_full(exc) from None


@robot_router.post(
    "/{kind}/workspace-sweep",
    status_code=202,
    response_model=JobCreated,
    responses={429: {"description": "too many queued or running jobs (see Retry-After)"}},
)
def start_sweep(robot: RobotDep, jobs: JobsDep, req: SweepRequest, request: Request) -> dict[str, Any]:
    """One workspace per value of a geometry parameter (5.3.2, 6.2.1.3), fanned out over the
    cluster; ``GET /jobs/{job}`` aggregates them, each entry of ``jobs`` is a normal job."""
    try:
        sweep, children = jobs.submit_sweep(
            robot.kind, _body(req), req.parameter, req.values, _owner(request)
        )
    except ClusterUnavailable as exc:
        raise HTTPException(503, str(exc)) from None
    except QueueFull as exc:
        raise _queue_full(exc) from None
    return {"job": sweep, "jobs": children}


@robot_router.post(
    "/{kind}/barriers",
    status_code=202,
    response_model=JobCreated,
    responses={429: {"description": "too many queued or running jobs (see Retry-After)"}},
)
def start_barriers(robot: RobotDep, jobs: JobsDep, req: BarrierRequest, request: Request) -> dict[str, Any]:
    """Start an interior-barrier job (thesis ch. 7: Stewart 7.3.1, 3RRR 7.3.3, HyReCRo 7.4);
    poll ``GET /jobs/{job}``, files from ``GET /jobs/{job}/points?format=npz|csv``. A HyReCRo
    result also carries its IK branches' workspaces (``branches``: sigma, nodes, workspace;
    ``barriers.branches``: the branches each point stops; npz ``branch_masks``,
    ``branch_sigma``, ``blocked``; csv ``blocks_<sigma1>_<sigma2>`` columns)."""
    try:
        plan = plan_barriers(robot.kind, req.model_dump(exclude_none=True))
        return {"job": jobs.submit(plan, _owner(request))}
    except ClusterUnavailable as exc:
        raise HTTPException(503, str(exc)) from None
    except QueueFull as exc:
        raise _queue_full(exc) from None


def _found(jobs: JobManager, job_id: str, call: Any) -> Any:
    try:
        return call(job_id)
    except JobNotFound:
        raise HTTPException(404, f"unknown job {job_id!r}") from None
    except JobNotReady as exc:
        raise HTTPException(409, str(exc)) from None


@router.get("/{job_id}", response_model=JobStatusOut, response_model_exclude_none=True)
def job_status(job_id: str, jobs: JobsDep) -> dict[str, Any]:
    return _found(jobs, job_id, jobs.status)


@router.delete("/{job_id}", response_model=JobStatusOut, response_model_exclude_none=True)
def cancel_job(job_id: str, jobs: JobsDep) -> dict[str, Any]:
    return _found(jobs, job_id, jobs.cancel)


@router.get("/{job_id}/points")
def job_points(
    job_id: str,
    jobs: JobsDep,
    format: Annotated[Literal["npz", "csv", "ply"], Query()] = "npz",  # noqa: A002
    subset: Annotated[Literal["all", "boundary"], Query()] = "all",
) -> Response:
    result, plan = _found(jobs, job_id, jobs.result)
    data, media = export(result, plan, format, subset)
    name = f"{plan.job_kind}-{plan.kind}-{job_id}{'-boundary' if subset == 'boundary' else ''}.{format}"
    return Response(data, media_type=media, headers={"Content-Disposition": f'attachment; filename="{name}"'})
