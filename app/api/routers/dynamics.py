"""``/robots/{kind}/simulate``: the PID / computed-torque dynamic simulation (thesis 4.4.7).

A plain ``def`` route (FastAPI's thread pool: a run takes up to a few seconds). The body is
checked by pydantic for structure and by ``robots.dynamics`` for values; the maths is in
:mod:`kinematics.dynamics`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, HTTPException
from pydantic import Field

from app.api.deps import RobotDep
from app.api.responses import FastJSONResponse as JSONResponse
from app.api.schemas import Geometry, _Model
from kinematics.dynamics import Gains, Reference
from robots import dynamics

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
    tau_max: PerJoint = Field(20.0, description="actuator saturation (torque units)")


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
    duration: float = Field(..., gt=0.0, le=1e4, description="simulated seconds")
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


@router.post("/{kind}/simulate", response_model=SimulateResponse)
def simulate(robot: RobotDep, req: SimulateRequest) -> JSONResponse:
    if not dynamics.has_dynamics(robot):
        raise HTTPException(
            404, f"{robot.kind} has no dynamic model yet; simulate serves {sorted(dynamics.SPECS)}"
        )
    g = robot.geometry(req.geometry)
    inertia = dynamics.inertia(robot, req.inertia)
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
    refs = [
        Reference(r.t, dynamics.joint_vector(robot, r.joints, f"references.{i}.joints"))
        for i, r in enumerate(req.references)
    ]
    sim = dynamics.start(robot, g, inertia, q0, req.start.assembly_mode, gains, req.law, req.dt, rates)
    out = dynamics.run(sim, req.duration, refs, req.samples)
    tr = out.trajectory
    names = robot.joint_names
    return JSONResponse(
        {
            "t": tr.t.tolist(),
            "joints": {n: tr.theta[:, i].tolist() for i, n in enumerate(names)},
            "pose": {n: tr.pose[:, i].tolist() for i, n in enumerate(robot.pose_names)},
            "assembly_mode": tr.mode.tolist(),
            "det_j": tr.det_j.tolist(),
            "effort": {n: tr.tau[:, i].tolist() for i, n in enumerate(names)},
            "energy": tr.energy.tolist(),
            "mode_changes": [{"t": c.t, "before": c.before, "after": c.after} for c in tr.mode_changes],
            "steps": tr.steps,
            "dt": tr.dt,
            "saturated": tr.saturated,
            "energy_drift": tr.energy_drift,
            "seconds": out.seconds,
        }
    )
