"""``/hardware``: the real robots configured with ``--hardware NAME=PORT``.

Reading (list, state, gains) and the protective ``stop`` need nothing (the lab's STOP button
is open to every viewer too); controlling needs ``Authorization: Bearer
<PAROLAB_HARDWARE_TOKEN>`` (401 otherwise, 429 after repeated wrong tokens from one address)
and the lease (``X-Parolab-Lease`` header, 409 otherwise). A disconnected controller answers 503; a
target outside the joint limits is 422 naming the joint and nothing moves. Routes are
plain ``def``: serial requests block for up to ~0.3 s, off the event loop.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from typing import Annotated, Any

from fastapi import APIRouter, FastAPI, Header, HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field

from app.api.deps import ControlDep, LinkDep
from app.hardware.driver import HardwareLink, HardwareSet, LeaseError, LinkError, Refused
from app.hardware.profile import GAIN_BOUNDS
from app.settings import Settings
from kinematics import FieldError

router = APIRouter(prefix="/hardware", tags=["hardware"])
log = logging.getLogger("parolab.hardware")

LeaseHeader = Annotated[
    str | None, Header(alias="X-Parolab-Lease", description="the id returned by POST .../lease")
]


class _Model(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, extra="forbid")


class HardwareInfo(BaseModel):
    id: str
    robot: str | None
    preset: str | None = Field(description="the robot preset whose joint limits the controller has")
    port: str
    connected: bool
    read_only: bool


class JointLimitOut(BaseModel):
    name: str
    min: float
    max: float
    vmax: float


class LeaseOut(BaseModel):
    held: bool
    expires_in: float


class HardwareState(BaseModel):
    id: str
    robot: str | None
    preset: str | None
    connected: bool
    stopped: bool
    armed: bool
    fault: str
    joints: dict[str, float]
    target: dict[str, float]
    age: float | None = Field(description="seconds since the last good STATE; null if never")
    error: str | None
    limits: list[JointLimitOut]
    lease: LeaseOut


class LeaseGrant(BaseModel):
    lease: str
    expires_in: float


class TargetRequest(_Model):
    joints: dict[str, Any] = Field(..., description="{name: number} for every joint, robot units")


class Gains(_Model):
    kp: float = Field(..., ge=0)
    ki: float = Field(..., ge=0)
    kd: float = Field(..., ge=0)


def _bounded(name: str) -> Any:
    lo, hi = GAIN_BOUNDS[name]
    return Field(..., ge=lo, le=hi, description=f"protective bounds [{lo}, {hi}] (app/hardware/profile.py)")


class PidRequest(_Model):
    joint: str
    kp: float = _bounded("kp")
    ki: float = _bounded("ki")
    kd: float = _bounded("kd")


class CommandResult(BaseModel):
    ok: bool
    detail: str
    state: HardwareState


def install(api: FastAPI, settings: Settings) -> HardwareSet:
    """Create and start the configured links and mount the router; the app's lifespan stops
    ``api.state.hardware`` on shutdown."""
    hardware = HardwareSet(list(settings.hardware), token=settings.hardware_token)
    api.state.hardware = hardware
    api.include_router(router, prefix="/api/v1")
    hardware.start()
    return hardware


def _state(link: HardwareLink) -> dict[str, Any]:
    s = link.state()
    return {
        "id": link.name,
        "robot": link.robot,
        "preset": link.preset,
        "connected": s.connected,
        "stopped": not s.armed,
        "armed": s.armed,
        "fault": s.fault,
        "joints": s.joints,
        "target": s.target,
        "age": (time.monotonic() - s.updated) if s.updated else None,
        "error": s.error,
        "limits": [dataclasses.asdict(j) for j in link.limits],
        "lease": link.lease_info(),
    }


def _connected(link: HardwareLink) -> None:
    if not link.state().connected or not link.limits:
        raise HTTPException(503, f"hardware {link.name!r} is not connected: {link.state().error}")


def _call(fn: Any, *args: Any) -> Any:
    """Run a controller command, mapping link failures to HTTP."""
    try:
        return fn(*args)
    except LinkError as exc:
        raise HTTPException(503, str(exc)) from None
    except Refused as exc:
        if exc.code == "STOPPED":
            raise HTTPException(
                409, f"controller stopped (fault {' '.join(exc.detail)}); arm first"
            ) from None
        if exc.code == "LIMIT":
            raise HTTPException(
                422, f"controller refused joint {' '.join(exc.detail)}: outside limits"
            ) from None
        raise HTTPException(502, f"controller error {exc}") from None


def _lease(link: HardwareLink, lease: str | None) -> None:
    try:
        link.check_lease(lease)
    except LeaseError as exc:
        raise HTTPException(409, str(exc)) from None


@router.get("", response_model=list[HardwareInfo])
def list_hardware(request: Request) -> list[dict[str, Any]]:
    read_only = request.app.state.hardware.gate.read_only
    return [
        {
            "id": link.name,
            "robot": link.robot,
            "preset": link.preset,
            "port": link.port,
            "connected": link.state().connected,
            "read_only": read_only,
        }
        for link in request.app.state.hardware.links.values()
    ]


@router.get("/{hw_id}/state", response_model=HardwareState)
def hardware_state(link: LinkDep) -> dict[str, Any]:
    return _state(link)


@router.post("/{hw_id}/lease", response_model=LeaseGrant)
def take_lease(link: LinkDep, _: ControlDep, lease: LeaseHeader = None) -> dict[str, Any]:
    try:
        lease_id, expires_in = link.take_lease(lease)
    except LeaseError as exc:
        raise HTTPException(409, str(exc)) from None
    return {"lease": lease_id, "expires_in": expires_in}


@router.delete("/{hw_id}/lease", response_model=CommandResult)
def release_lease(link: LinkDep, _: ControlDep, lease: LeaseHeader = None) -> dict[str, Any]:
    try:
        link.release_lease(lease)
    except LeaseError as exc:
        raise HTTPException(409, str(exc)) from None
    return {"ok": True, "detail": "lease released; controller stopped", "state": _state(link)}


@router.post("/{hw_id}/heartbeat", response_model=LeaseGrant)
def heartbeat(link: LinkDep, _: ControlDep, lease: LeaseHeader = None) -> dict[str, Any]:
    try:
        expires_in = link.heartbeat(lease)
    except LeaseError as exc:
        raise HTTPException(409, str(exc)) from None
    return {"lease": lease, "expires_in": expires_in}


@router.post("/{hw_id}/stop", response_model=CommandResult)
def stop(link: LinkDep, request: Request) -> dict[str, Any]:
    """Protective stop, open to every client like the lab's STOP button: no token, no lease,
    accepted while disconnected (a reconnecting controller is stopped anyway). ``ok`` says
    whether the controller acknowledged it."""
    peer = request.client.host if request.client else "unknown"
    log.info("protective stop of %s requested by %s", link.name, peer)
    ok = link.stop()
    detail = "controller stopped (latched until armed)" if ok else "controller unreachable"
    return {"ok": ok, "detail": detail, "state": _state(link)}


@router.post("/{hw_id}/arm", response_model=CommandResult)
def arm(link: LinkDep, _: ControlDep, lease: LeaseHeader = None) -> dict[str, Any]:
    """Clear a latched stop or watchdog; the targets become the measured joints."""
    _lease(link, lease)
    _connected(link)
    _call(link.arm)
    return {"ok": True, "detail": "armed", "state": _state(link)}


@router.post("/{hw_id}/target", response_model=CommandResult)
def target(link: LinkDep, _: ControlDep, req: TargetRequest, lease: LeaseHeader = None) -> dict[str, Any]:
    _lease(link, lease)
    _connected(link)
    values = parse_target(link, req.joints)
    _call(link.send_target, values)
    return {"ok": True, "detail": "target sent", "state": _state(link)}


@router.get("/{hw_id}/pid", response_model=dict[str, Gains])
def get_pid(link: LinkDep) -> dict[str, Any]:
    _connected(link)
    out = {}
    for i, j in enumerate(link.limits):
        kp, ki, kd = _call(link.pid, i)
        out[j.name] = {"kp": kp, "ki": ki, "kd": kd}
    return out


@router.post("/{hw_id}/pid", response_model=dict[str, Gains])
def set_pid(link: LinkDep, _: ControlDep, req: PidRequest, lease: LeaseHeader = None) -> dict[str, Any]:
    _lease(link, lease)
    _connected(link)
    names = [j.name for j in link.limits]
    if req.joint not in names:
        raise FieldError("joint", f"unknown joint {req.joint!r}; expected one of {names}")
    kp, ki, kd = _call(link.pid, names.index(req.joint), (req.kp, req.ki, req.kd))
    return {req.joint: {"kp": kp, "ki": ki, "kd": kd}}


def parse_target(link: HardwareLink, joints: dict[str, Any]) -> list[float]:
    """One value per joint, each inside the controller's limits; FieldError naming the joint."""
    import robots

    robot = robots.get(link.robot) if link.robot else None
    if robot is not None:
        q = robot.parse_joints(joints)
        if q.ndim != 1:
            raise FieldError("joints", "one configuration, not a batch")
        values = [float(v) for v in q]
    else:  # pragma: no cover - a connected link always has a registered robot
        raise HTTPException(503, "controller robot unknown")
    for j, v in zip(link.limits, values, strict=True):
        if not j.min <= v <= j.max:
            raise FieldError(f"joints.{j.name}", f"{v} outside the joint limits [{j.min}, {j.max}]")
    return values
