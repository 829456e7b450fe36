"""Dynamic simulation of the robots that have a rigid-body model (thesis 4.4.7): the
model's parameters (masses, inertias, gravity, friction) as a frozen dataclass per kind, and
the construction of a :class:`kinematics.dynamics.Simulation` from names and JSON-like
values (FieldError naming the field on bad input). The maths is in
:mod:`kinematics.dynamics`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_finite
from kinematics.dynamics import (
    LAWS,
    ConstrainedModel,
    FiveBarInertia,
    FiveBarModel,
    Gains,
    Law,
    Reference,
    Simulation,
    ThreeRRRInertia,
    ThreeRRRModel,
    Trajectory,
)
from kinematics.dynamics.delta import DeltaInertia, DeltaModel
from kinematics.dynamics.simulate import DT_MAX, DT_MIN
from robots._base import Robot, design_scale

Inertia = FiveBarInertia | ThreeRRRInertia | DeltaInertia


@dataclass(frozen=True)
class DynamicsSpec:
    """A kind's inertial-parameter dataclass and its model (built from ``g.g`` of the
    robot's geometry and the inertia)."""

    inertia: type[FiveBarInertia] | type[ThreeRRRInertia] | type[DeltaInertia]
    model: type[FiveBarModel] | type[ThreeRRRModel] | type[DeltaModel]


#: kinds with a dynamic model
SPECS: dict[str, DynamicsSpec] = {
    "5r": DynamicsSpec(FiveBarInertia, FiveBarModel),
    "3rrr": DynamicsSpec(ThreeRRRInertia, ThreeRRRModel),
    "delta": DynamicsSpec(DeltaInertia, DeltaModel),
}
#: longest synchronous run (integration steps); longer ones are jobs
MAX_STEPS = 20_000
#: most samples returned by one run
MAX_SAMPLES = 10_000
#: declared range of an inertial value, relative to its scale (:func:`_inertia_scale`)
INERTIA_CEILING = 1e6
INERTIA_FLOOR = 1e-6
#: the scale of gravity (m/s^2; the planar models' u/s^2 alike)
STANDARD_GRAVITY = 9.81


def has_dynamics(robot: Robot) -> bool:
    return robot.kind in SPECS


def inertia(robot: Robot, values: Mapping[str, Any] | None = None) -> Inertia:
    """The robot's default inertial parameters updated with ``values`` (FieldError
    ``inertia.<name>`` on an unknown name or a bad value)."""
    cls = _spec(robot).inertia
    values = dict(values or {})
    known = {f.name for f in dataclasses.fields(cls)}
    for name in values:
        if name not in known:
            raise FieldError(f"inertia.{name}", f"unknown field; {robot.kind} has {sorted(known)}")
    units = {f.name: f.metadata["unit"] for f in dataclasses.fields(cls)}
    for name, v in values.items():
        if v is not None:
            _check_inertial(v, f"inertia.{name}", _inertia_scale(robot, units[name]))
    return cls(**values)


def _inertia_scale(robot: Robot, unit: str) -> float:
    """The scale of an inertial value of ``unit``: the largest default mass (kg), standard
    gravity (an acceleration), else the largest default mass x the design scale squared
    (inertias and viscous friction, kg u^2 [/s])."""
    cls = _spec(robot).inertia
    defaults = cls()
    mass = max(
        [
            float(getattr(defaults, f.name) or 0.0)
            for f in dataclasses.fields(cls)
            if f.metadata["unit"] == "kg"
        ],
        default=1.0,
    )
    if unit == "kg":
        return mass
    if unit.endswith("/s^2"):
        return STANDARD_GRAVITY
    return mass * design_scale(robot.default_geometry) ** 2


def _check_inertial(value: Any, field: str, scale: float) -> None:
    """The declared range of an inertial value: finite, at most ``INERTIA_CEILING`` x its
    scale and, unless 0, at least ``INERTIA_FLOOR`` x it (the ratio guard: the mass matrix
    is inverted, so its entries must stay within a sane ratio)."""
    v = abs(check_finite(value, field))
    if v > INERTIA_CEILING * scale:
        raise FieldError(
            field,
            f"magnitude must be at most {INERTIA_CEILING * scale:.6g} ({INERTIA_CEILING:g} x its scale)",
        )
    if 0 < v < INERTIA_FLOOR * scale:
        raise FieldError(
            field, f"must be 0 or at least {INERTIA_FLOOR * scale:.6g} ({INERTIA_FLOOR:g} x its scale)"
        )


def inertia_fields(robot: Robot) -> dict[str, dict[str, str]]:
    """Unit and meaning of each inertial parameter of ``robot`` (the lab's labels)."""
    return _spec(robot).inertia.field_info()


def model(robot: Robot, g: Any, inertia_: Inertia) -> ConstrainedModel:
    """The constrained rigid-body model of ``robot`` with geometry ``g``."""
    spec = _spec(robot)
    if not isinstance(inertia_, spec.inertia):
        raise FieldError("inertia", f"{robot.kind} takes {spec.inertia.__name__}")
    return spec.model(g.g, inertia_)  # type: ignore[arg-type]


def _spec(robot: Robot) -> DynamicsSpec:
    if robot.kind not in SPECS:
        raise FieldError("kind", f"no dynamic model for {robot.kind}; available for {sorted(SPECS)}")
    return SPECS[robot.kind]


def per_joint(robot: Robot, value: float | Mapping[str, float], field: str) -> tuple[float, ...]:
    """A gain given as one number (every joint) or ``{joint: number}`` (all joints)."""
    if isinstance(value, Mapping):
        missing = [n for n in robot.joint_names if n not in value]
        unknown = [n for n in value if n not in robot.joint_names]
        if unknown:
            raise FieldError(
                f"{field}.{unknown[0]}", f"unknown joint; {robot.kind} has {list(robot.joint_names)}"
            )
        if missing:
            raise FieldError(f"{field}.{missing[0]}", "missing")
        return tuple(value[n] for n in robot.joint_names)
    return (value,) * len(robot.joint_names)


def joint_vector(robot: Robot, values: Mapping[str, Any], field: str) -> tuple[float, ...]:
    """One joint vector from ``{name: number}``, inside the declared ranges (FieldError
    naming the joint)."""
    q = robot.parse_joints(values, field)
    if q.ndim != 1:
        raise FieldError(field, "must be one joint vector, not a batch")
    return tuple(float(v) for v in q)


#: largest actuated joint rate accepted at the start (rad/s)
MAX_RATE = 100.0


def joint_rates(robot: Robot, values: Mapping[str, Any], field: str) -> tuple[float, ...]:
    """Actuated joint rates from ``{name: number}``, each within +-:data:`MAX_RATE`."""
    for name in values:
        if name not in robot.joint_names:
            raise FieldError(f"{field}.{name}", f"unknown joint; {robot.kind} has {list(robot.joint_names)}")
    out = []
    for name in robot.joint_names:
        if name not in values:
            raise FieldError(f"{field}.{name}", "missing")
        v = values[name]
        if not isinstance(v, int | float) or isinstance(v, bool) or not abs(v) <= MAX_RATE:
            raise FieldError(f"{field}.{name}", f"must be a number in [-{MAX_RATE}, {MAX_RATE}] rad/s")
        out.append(float(v))
    return tuple(out)


def start(
    robot: Robot,
    g: Any,
    inertia_: Inertia,
    joints: Sequence[float] | np.ndarray,
    assembly_mode: int,
    gains: Gains,
    law: Law,
    dt: float = 1e-3,
    velocities: Sequence[float] | None = None,
) -> Simulation:
    """A simulation at rest (or with actuated ``velocities``) at ``joints`` in
    ``assembly_mode``."""
    if law not in LAWS:
        raise FieldError("law", f"must be one of {list(LAWS)}")
    m = model(robot, g, inertia_)
    n = len(robot.joint_names)
    rates = tuple(float(v) for v in velocities) if velocities is not None else (0.0,) * n
    s = m.assemble(tuple(float(v) for v in joints), assembly_mode, rates)  # type: ignore[attr-defined]
    return Simulation(m, gains, law, s.q, s.qd, dt=dt)


@dataclass(frozen=True)
class SimulationRun:
    """A finished (or stopped) run: its trajectory, the wall time it took (s) and why it
    stopped early (``""``: it ran to the end)."""

    trajectory: Trajectory
    seconds: float
    stopped: str = ""
    steps_planned: int = 0


#: longest run as a job (integration steps: 10 simulated minutes at the default step)
MAX_JOB_STEPS = 600_000
#: integration steps between progress reports and cancellation checks of a run
CHUNK_STEPS = 2_000


def plan_steps(duration: float, dt: float, references: Sequence[Reference], samples: int) -> int:
    """Integration steps of a run; FieldError naming the field for an over-long run,
    bad ``samples`` or unsorted references (the first must start at t = 0)."""
    if not DT_MIN <= dt <= DT_MAX:
        raise FieldError("dt", f"must lie in [{DT_MIN}, {DT_MAX}] s")
    steps = int(math.ceil(duration / dt - 1e-9))
    if steps < 1:
        raise FieldError("duration", f"{duration} s is shorter than one step (dt = {dt} s)")
    if steps > MAX_JOB_STEPS:
        raise FieldError("duration", f"duration / dt = {steps} steps; at most {MAX_JOB_STEPS} (raise dt)")
    if not 2 <= samples <= MAX_SAMPLES:
        raise FieldError("samples", f"must lie in [2, {MAX_SAMPLES}]")
    if references and references[0].t != 0.0:
        raise FieldError("references.0.t", "the first reference must start at t = 0")
    for i in range(1, len(references)):
        if references[i].t < references[i - 1].t:
            raise FieldError(f"references.{i}.t", "references must be sorted by time")
    return steps


def run(
    sim: Simulation,
    duration: float,
    references: Sequence[Reference],
    samples: int,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
    deadline: float | None = None,
) -> SimulationRun:
    """Run ``sim`` for ``duration`` seconds with the step ``references``, returning at most
    ``samples`` + 1 samples, in chunks of :data:`CHUNK_STEPS` steps between which it reports
    ``progress(fraction)`` and stops early once ``cancel()`` is true or ``time.time()``
    passes ``deadline``. A diverging or degenerate integration is a FieldError, never NaN."""
    steps = plan_steps(duration, sim.dt, references, samples)
    every = max(1, math.ceil(steps / samples))
    chunk = every * max(1, CHUNK_STEPS // every)
    t0 = time.perf_counter()
    parts: list[Trajectory] = []
    done, stopped = 0, ""
    try:
        while done < steps:
            n = min(chunk, steps - done)
            parts.append(sim.run(n, references, every=every))
            done += n
            if progress is not None:
                progress(done / steps)
            if done < steps and cancel is not None and cancel():
                stopped = "cancelled"
                break
            if done < steps and deadline is not None and time.time() > deadline:
                stopped = "time budget"
                break
    except FieldError:
        raise
    except (FloatingPointError, ZeroDivisionError, OverflowError, ValueError, np.linalg.LinAlgError):
        # a diverged state reaches a singular constraint matrix or math.cos(inf)
        raise FieldError(
            "gains", "the integration diverged: lower the gains or tau_max, or reduce dt"
        ) from None
    traj = join(parts)
    if not np.all(np.isfinite(traj.tau)):
        raise FieldError("gains", "the integration diverged: lower the gains or tau_max, or reduce dt")
    return SimulationRun(traj, time.perf_counter() - t0, stopped, steps)


def join(parts: Sequence[Trajectory]) -> Trajectory:
    """One trajectory from consecutive runs (each run's last sample is the next one's first)."""
    if len(parts) == 1:
        return parts[0]

    def cat(name: str) -> np.ndarray:
        arrays = [getattr(p, name)[:-1] for p in parts[:-1]] + [getattr(parts[-1], name)]
        return np.concatenate(arrays)

    steps = sum(p.steps for p in parts)
    return dataclasses.replace(
        parts[0],
        t=cat("t"),
        theta=cat("theta"),
        q=cat("q"),
        pose=cat("pose"),
        mode=cat("mode"),
        det_j=cat("det_j"),
        tau=cat("tau"),
        energy=cat("energy"),
        mode_changes=tuple(c for p in parts for c in p.mode_changes),
        steps=steps,
        saturated=sum(p.saturated * p.steps for p in parts) / max(steps, 1),
    )
