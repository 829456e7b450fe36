"""Time integration of a constrained robot model under joint-space control (thesis 4.4.7).

Integrator: the classical explicit Runge-Kutta 4 on the index-1 DAE of the model (state
``(q, q')``), with a fixed step ``dt`` and, after every step, coordinate projection of
``q`` onto the constraints and of ``q'`` onto their tangent space (in the metric of the mass
matrix). Why: the fixed step makes the cost per simulated second constant (the lab animates
in real time); 4th order keeps the energy error of the unforced, frictionless motion at
~1e-9 per simulated second for the default 1 ms step; and projection removes the linear
drift of the closure constraints that an index-1 formulation accumulates, with no gains to
tune (Baumgarte's alpha, beta would have to follow ``dt`` and would alter the motion near a
singularity, where the constraint forces are large). A symplectic scheme (RATTLE) would
bound the energy error forever, but the controlled, damped runs this serves are not
Hamiltonian, and the measured drift of RK4 is already far below what a plot can show.

The controller is sampled at every step and held over it (zero-order hold), like a digital
controller running at ``1 / dt``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from kinematics import FieldError
from kinematics.dynamics.control import Gains, Law, saturate, wrap

Vec = list[float]


class ConstrainedModel(Protocol):
    """What the integrator needs from a robot model (see :class:`~kinematics.dynamics.
    fivebar.FiveBarModel`): coordinates whose first ``n_actuated`` entries are the actuated
    joints."""

    n_actuated: int

    def accelerations(self, q: Vec, qd: Vec, tau: Vec) -> Vec: ...
    def project(self, q: Vec, qd: Vec, tol: float = ...) -> tuple[Vec, Vec]: ...
    def energy(self, q: Vec, qd: Vec) -> float: ...
    def det_j(self, q: Vec) -> float: ...
    def mode(self, q: Vec) -> int: ...
    def pose(self, q: Vec) -> tuple[float, ...]: ...
    def computed_torque(self, q: Vec, qd: Vec, v: Vec) -> Vec: ...


@dataclass(frozen=True)
class Reference:
    """A step reference: from time ``t`` (s) on, the actuated joints aim at ``theta``."""

    t: float
    theta: tuple[float, ...]


@dataclass(frozen=True)
class ModeChange:
    """The assembly-mode label changed from ``before`` to ``after`` during the step ending
    at time ``t`` (det J changed sign: a crossing of, or reflection at, the singularity)."""

    t: float
    before: int
    after: int


@dataclass(frozen=True)
class Trajectory:
    """Samples of a run (every ``every``-th step, the initial state first).

    ``t (n,)`` s; ``theta (n, a)`` actuated joints wrapped to [-pi, pi); ``q (n, m)`` all
    model coordinates (unwrapped); ``pose (n, p)``; ``mode (n,)`` label; ``det_j (n,)``;
    ``tau (n, a)`` the actuator effort applied over the step starting at that sample;
    ``energy (n,)`` T + V. ``mode_changes`` are detected at every step, not only at the
    samples; ``saturated`` is the fraction of steps with an actuator at its limit."""

    t: np.ndarray
    theta: np.ndarray
    q: np.ndarray
    pose: np.ndarray
    mode: np.ndarray
    det_j: np.ndarray
    tau: np.ndarray
    energy: np.ndarray
    mode_changes: tuple[ModeChange, ...]
    steps: int
    dt: float
    saturated: float

    @property
    def energy_drift(self) -> float:
        """max |E(t) - E(0)| over the samples, relative to max(|E(0)|, kinetic scale)."""
        e = self.energy
        return float(np.max(np.abs(e - e[0])) / max(abs(float(e[0])), float(np.ptp(e)), 1e-300))


#: bounds of the integration step (s)
DT_MIN, DT_MAX = 1e-4, 1e-2


class Simulation:
    """A running simulation: model, control law, gains, state, current reference and the
    PID integrals. :meth:`run` advances it (the lab calls it once per animation frame;
    :func:`simulate` once for a whole reference schedule)."""

    def __init__(
        self,
        model: ConstrainedModel,
        gains: Gains,
        law: Law,
        q: Sequence[float],
        qd: Sequence[float],
        dt: float = 1e-3,
    ) -> None:
        if not DT_MIN <= dt <= DT_MAX:
            raise FieldError("dt", f"must lie in [{DT_MIN}, {DT_MAX}] s")
        if len(gains.kp) != model.n_actuated:
            raise FieldError("gains", f"needs {model.n_actuated} entries per gain")
        self.model = model
        self.gains = gains
        self.law: Law = law
        self.dt = float(dt)
        self.time = 0.0
        self.q: Vec = [float(v) for v in q]
        self.qd: Vec = [float(v) for v in qd]
        n = model.n_actuated
        self.reference: tuple[float, ...] = tuple(self.q[:n])
        self.integral: Vec = [0.0] * n
        self._mode = model.mode(self.q)

    def set_reference(self, theta: Sequence[float] | np.ndarray) -> None:
        """A new step reference for the actuated joints (kept until the next one)."""
        self.reference = tuple(float(v) for v in theta)

    def control(self) -> tuple[Vec, Vec]:
        """The law's torque at the current state, before and after saturation."""
        n = self.model.n_actuated
        if self.law == "off":
            zero = [0.0] * n
            return zero, zero
        g = self.gains
        e = [wrap(self.reference[i] - self.q[i]) for i in range(n)]
        v = [g.kp[i] * e[i] + g.ki[i] * self.integral[i] - g.kd[i] * self.qd[i] for i in range(n)]
        if self.law == "computed_torque":
            v = self.model.computed_torque(self.q, self.qd, v)
        return v, saturate(v, g.tau_max)

    def _step(self, tau: Vec) -> None:
        q, qd, h = self.q, self.qd, self.dt
        acc = self.model.accelerations
        a1 = acc(q, qd, tau)
        q2 = [q[k] + 0.5 * h * qd[k] for k in range(len(q))]
        v2 = [qd[k] + 0.5 * h * a1[k] for k in range(len(q))]
        a2 = acc(q2, v2, tau)
        q3 = [q[k] + 0.5 * h * v2[k] for k in range(len(q))]
        v3 = [qd[k] + 0.5 * h * a2[k] for k in range(len(q))]
        a3 = acc(q3, v3, tau)
        q4 = [q[k] + h * v3[k] for k in range(len(q))]
        v4 = [qd[k] + h * a3[k] for k in range(len(q))]
        a4 = acc(q4, v4, tau)
        qn = [q[k] + h / 6 * (qd[k] + 2 * v2[k] + 2 * v3[k] + v4[k]) for k in range(len(q))]
        vn = [qd[k] + h / 6 * (a1[k] + 2 * a2[k] + 2 * a3[k] + a4[k]) for k in range(len(q))]
        self.q, self.qd = self.model.project(qn, vn)

    def run(self, steps: int, references: Sequence[Reference] = (), every: int = 1) -> Trajectory:
        """Advance ``steps`` steps, switching to each of ``references`` (sorted by ``t``, in
        the simulation's clock :attr:`time`) when its time comes; sample every ``every``
        steps (and the initial state)."""
        model, n, h = self.model, self.model.n_actuated, self.dt
        pending = sorted(references, key=lambda r: r.t)
        k_ref = 0
        rows: list[tuple[float, ...]] = []
        changes: list[ModeChange] = []
        saturated = 0

        def sample(tau: Vec) -> None:
            rows.append(
                (
                    self.time,
                    *self.q,
                    *model.pose(self.q),
                    float(self._mode),
                    model.det_j(self.q),
                    *tau,
                    model.energy(self.q, self.qd),
                )
            )

        for k in range(steps):
            while k_ref < len(pending) and pending[k_ref].t <= self.time + 1e-12:
                self.set_reference(pending[k_ref].theta)
                k_ref += 1
            raw, tau = self.control()
            if raw != tau:
                saturated += 1
            if k % every == 0:
                sample(tau)
            self._step(tau)
            if not all(math.isfinite(v) for v in self.q + self.qd):
                raise FloatingPointError("the simulation diverged (reduce dt or the gains)")
            self.time += h
            self._integrate_error(raw, tau)
            mode = model.mode(self.q)
            if mode != self._mode:
                changes.append(ModeChange(self.time, self._mode, mode))
                self._mode = mode
        sample(self.control()[1])
        return _trajectory(rows, n, len(self.q), changes, steps, h, saturated / max(steps, 1))

    def _integrate_error(self, raw: Vec, tau: Vec) -> None:
        """Conditional anti-windup: no integration while saturated and pushing outwards."""
        for i in range(self.model.n_actuated):
            e = wrap(self.reference[i] - self.q[i])
            if raw[i] == tau[i] or (e > 0) != (raw[i] > 0):
                self.integral[i] += e * self.dt


def _trajectory(
    rows: list[tuple[float, ...]],
    n: int,
    m: int,
    changes: list[ModeChange],
    steps: int,
    dt: float,
    sat: float,
) -> Trajectory:
    a = np.array(rows, dtype=float)
    q = a[:, 1 : 1 + m]
    p = len(rows[0]) - (1 + m + 2 + n + 1)
    pose = a[:, 1 + m : 1 + m + p]
    c = 1 + m + p
    return Trajectory(
        t=a[:, 0],
        theta=(q[:, :n] + np.pi) % (2 * np.pi) - np.pi,
        q=q,
        pose=pose,
        mode=a[:, c].astype(int),
        det_j=a[:, c + 1],
        tau=a[:, c + 2 : c + 2 + n],
        energy=a[:, -1],
        mode_changes=tuple(changes),
        steps=steps,
        dt=dt,
        saturated=sat,
    )


def count_reflections(traj: Trajectory) -> int:
    """Number of assembly-mode changes (each one a reflection of the joint trajectory at
    the singularity locus, or a crossing of it)."""
    return len(traj.mode_changes)
