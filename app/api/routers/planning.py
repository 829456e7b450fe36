"""``POST /robots/{kind}/plan``: path planning in the actuated-joint space (thesis 4.4.6).

Only robots that declare planning (:class:`robots.PlanningRobot`) answer; others get a 404.
The route translates JSON <-> arrays; the planner is in ``robots/_planning.py`` and
``kinematics/planning.py``. It runs in the thread pool and stops when its client
disconnects (at the next FK batch of a cold lattice, or inside the A* search).
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, HTTPException
from pydantic import Field

from app.api.cancel import cancellable_route
from app.api.deps import RobotDep
from app.api.responses import FastJSONResponse as JSONResponse
from app.api.schemas import Geometry, _Model
from robots import PlanningRobot, PlanResult, Robot

router = APIRouter(prefix="/robots", tags=["planning"])


class PlanRequest(_Model):
    geometry: Geometry = Field(None, description="overrides of the default design")
    start: dict[str, Any] = Field(
        ...,
        description='{"joints": {name: number}, "assembly_mode"?: int} or '
        '{"pose": {name: number}, "working_mode"?: int}',
    )
    goal: dict[str, Any] = Field(..., description="as start; defaults to the start's modes")
    planner: Literal["naive", "astar"] = "astar"
    assembly_mode: int | None = Field(
        None, description="FK solution index of endpoints given by joints without their own"
    )
    clearance: float | None = Field(
        None, description="least |det J_pose| kept (dimensionless, robot-normalised; default 0.02)"
    )
    grid: int | None = Field(None, description="lattice cells per axis (2 axes: 8..512, 3 axes: 8..64)")
    allow_mode_change: Literal["none", "nonsingular"] = "none"
    fixed: str | None = Field(None, description="3-joint robots: plan in the slice of this joint")
    smooth: bool = Field(True, description="astar: shorten the lattice path by string-pulling")


class PlanResponse(_Model):
    planner: str
    joints: list[dict[str, float]]
    pose: list[dict[str, float]]
    real: list[bool]
    det: list[float]
    feasible: bool
    length: float
    raw_length: float
    min_det: float
    nodes_expanded: int
    seconds: float
    clearance: float
    unassemblable_fraction: float
    mode_changed: bool
    cusps: list[dict[str, float]]
    fixed: str | None
    start_mode: int | None
    goal_mode: int | None
    reason: str | None = None


def _endpoint_mode(value: dict[str, Any], mode: int | None) -> dict[str, Any]:
    """The endpoint with the request's ``assembly_mode`` when it gives joints and none."""
    if mode is not None and isinstance(value, dict) and "joints" in value and "assembly_mode" not in value:
        return {**value, "assembly_mode": mode}
    return value


@router.post("/{kind}/plan", response_model=PlanResponse)
@cancellable_route
def plan(robot: RobotDep, req: PlanRequest) -> JSONResponse:
    """Plan a path from ``start`` to ``goal``: ``naive`` (straight line between the
    preimages) or ``astar`` (never unassemblable, never across a parallel singularity)."""
    if not isinstance(robot, PlanningRobot):
        raise HTTPException(404, f"{robot.kind} does not support planning")
    g = robot.geometry(req.geometry)
    start = robot.parse_endpoint(_endpoint_mode(req.start, req.assembly_mode), "start")
    goal = robot.parse_endpoint(_endpoint_mode(req.goal, req.assembly_mode), "goal")
    res = robot.plan(
        g,
        start,
        goal,
        planner=req.planner,
        clearance=req.clearance,
        grid=req.grid,
        allow_mode_change=req.allow_mode_change,
        fixed=req.fixed,
        smooth=req.smooth,
    )
    return JSONResponse(plan_json(robot, res))


def plan_json(robot: Robot, res: PlanResult) -> dict[str, Any]:
    """JSON of a :class:`robots.PlanResult` (one object per joint vector and pose)."""
    return {
        "planner": res.planner,
        "joints": [robot.joints_dict(q) for q in res.joints],
        "pose": [robot.pose_dict(x) for x in res.pose],
        "real": res.real.tolist(),
        "det": res.det.tolist(),
        "feasible": res.feasible,
        "length": res.length,
        "raw_length": res.raw_length,
        "min_det": res.min_det,
        "nodes_expanded": res.nodes_expanded,
        "seconds": res.seconds,
        "clearance": res.clearance,
        "unassemblable_fraction": res.unassemblable_fraction,
        "mode_changed": res.mode_changed,
        "cusps": [robot.joints_dict(c) for c in res.cusps],
        "fixed": res.fixed,
        "start_mode": None if res.start is None else res.start.solution,
        "goal_mode": None if res.goal is None else res.goal.solution,
        "reason": res.reason,
    }
