"""``/robots/{kind}/simulate``: the PID / computed-torque dynamic simulation (thesis 4.4.7).

A plain ``def`` route (FastAPI's thread pool: a run takes up to a few seconds). The body is
checked by pydantic for structure and by ``robots.dynamics`` for values; the maths is in
:mod:`kinematics.dynamics`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException, Request
from pydantic import Field

from app.api.cancel import cancellable_route
from app.api.deps import RobotDep
from app.api.responses import FastJSONResponse as JSONResponse
from app.api.schemas import Geometry, _Model
from app.jobs import ClusterUnavailable, QueueFull
from app.jobs.simulation import SimulationPlan, trajectory_json
from kinematics.cancel import cancel_requested
from kinematics.dynamics import Gains, Reference
from robots import Robot, dynamics

router = APIRouter(prefix="/robots", tags=["dynamics"])

PerJoint = Annotated[float | dict[str, float], Field(description="one number, or {joint: number}")]


class SimStart(_Model):
    joints: dict[str, float] = Field(..., description="actuated joints (rad)")
    assembly_mode: int = Field(0, ge=0, le=63, description="FK solution index (5R: 0 = P left of B1 -> B2)")
    velocities: dict[str, float] | None = Field(None, description="actuated joint rates (rad/s); default 0")


class SimReference(_Model):
    t: float = Field(..., ge=0.0, le=1e4, description="time (s) from which this step reference holds")
    joints: dict[str, float]


class SimGains(_Model):
    kp: PerJoint = 20.0
    ki: PerJoint = 0.0
    kd: PerJoint = 5.0
    tau_max: PerJoint = Field(default=20.0, description="actuator saturation (torque units)")


class SimulateRequest(_Model):
    geometry: Geometry = Field(None, description="overrides of the default design")
    inertia: dict[str, float | None] | None = Field(
        None,
        description="overrides of the model's masses, inertias, gravity g and friction b, b_passive "
        "(5R: m1..m4, mP, J1..J4; 3RRR: m_prox, m_dist, m_platform)",
    )
    start: SimStart
    references: list[SimReference] = Field(default_factory=list, max_length=1000)
    gains: SimGains = SimGains()
    law: Literal["pid", "computed_torque", "off"] = "pid"
    duration: float = Field(..., gt=0.0, le=1e4, description="simulated seconds (over 20 000 steps: a job)")
    dt: float = Field(1e-3, ge=1e-4, le=1e-2, description="integration step (s)")
    samples: int = Field(1000, ge=2, le=dynamics.MAX_SAMPLES, description="most samples returned")


class ModeChangeOut(_Model):
    t: float
    before: int
    after: int


class SimulateResponse(_Model):
    t: list[float]
    joints: dict[str, list[float]]
    pose: dict[str, list[float]]
    assembly_mode: list[int]
    det_j: list[float]
    effort: dict[str, list[float]]
    energy: list[float]
    mode_changes: list[ModeChangeOut]
    steps: int
    dt: float
    saturated: float = Field(..., description="fraction of steps with an actuator at its limit")
    energy_drift: float = Field(
        ..., description="max |E - E0| / |E0| (meaningful with law off and no friction)"
    )
    seconds: float = Field(..., description="wall time of the integration")


@router.post(
    "/{kind}/simulate",
    response_model=SimulateResponse,
    responses={202: {"description": "a run longer than 20 000 steps: a job, poll GET /jobs/{job}"}},
)
@cancellable_route
def simulate(robot: RobotDep, req: SimulateRequest, request: Request) -> JSONResponse:
    """Run the dynamic simulation; at most :data:`robots.dynamics.MAX_STEPS` steps while you
    wait, longer runs (up to :data:`robots.dynamics.MAX_JOB_STEPS`) as a job (202)."""
    if not dynamics.has_dynamics(robot):
        raise HTTPException(
            404, f"{robot.kind} has no dynamic model yet; simulate serves {sorted(dynamics.SPECS)}"
        )
    plan = _plan(robot, req)
    steps = dynamics.plan_steps(plan.duration, plan.dt, plan.references, plan.samples)
    # the start is checked now (a bad start is a 422, never a failed job)
    dynamics.start(
        robot, plan.geometry, plan.inertia, plan.joints, plan.assembly_mode, plan.gains, req.law, plan.dt
    )
    if steps <= dynamics.MAX_STEPS:
        # a client that disconnects stops the run (kinematics.cancel)
        return JSONResponse(trajectory_json(robot, plan.run(None, cancel_requested)))
    jobs = request.app.state.jobs
    try:
        job = jobs.submit(plan, request.client.host if request.client else "")
    except ClusterUnavailable as exc:
        raise HTTPException(503, str(exc)) from None
    except QueueFull as exc:
        raise HTTPException(429, str(exc), headers={"Retry-After": str(exc.retry_after)}) from None
    return JSONResponse({"job": job, "steps": steps}, status_code=202)


def _plan(robot: Robot, req: SimulateRequest) -> SimulationPlan:
    """The request validated into a job plan (FieldError naming the field)."""
    g = robot.geometry(req.geometry)
    q0 = dynamics.joint_vector(robot, req.start.joints, "start.joints")
    rates = (
        dynamics.joint_rates(robot, req.start.velocities, "start.velocities")
        if req.start.velocities
        else None
    )
    gains = Gains(
        *(
            dynamics.per_joint(robot, getattr(req.gains, k), f"gains.{k}")
            for k in ("kp", "ki", "kd", "tau_max")
        )
    )
    refs = tuple(
        Reference(r.t, dynamics.joint_vector(robot, r.joints, f"references.{i}.joints"))
        for i, r in enumerate(req.references)
    )
    return SimulationPlan(
        kind=robot.kind,
        geometry=g,
        inertia=dynamics.inertia(robot, req.inertia),
        joints=q0,
        assembly_mode=req.start.assembly_mode,
        velocities=rates,
        references=refs,
        gains=gains,
        law=req.law,
        duration=req.duration,
        dt=req.dt,
        samples=req.samples,
    )
