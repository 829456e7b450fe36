"""Joint-space control laws of the dynamic simulation (thesis 4.4.7).

``pid``: an independent PID per actuated joint (PaRoLa's controller), ``tau_i = kp_i e_i +
ki_i int e_i - kd_i theta_i'``, with the error ``e = wrap(theta_ref - theta)`` on the torus
of revolute joints and the derivative taken on the measurement (a step reference gives no
derivative kick); the integral is frozen while the actuator saturates and the error would
push it further (conditional anti-windup).

``computed_torque``: ``tau = M_r(theta) v + n_r(theta, theta')`` with the same PID
``v`` as the commanded acceleration (then ``kp``, ``ki``, ``kd`` are in 1/s^2, 1/s^3 and
1/s: the gains of the unit-inertia error dynamics). The reduced model degenerates at a
parallel singularity (``M_r`` grows without bound), where saturation bounds the torque.

``off``: no torque (the unpowered robot, for energy checks).

Every law's output is clipped to ``+-tau_max``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from kinematics import FieldError, check_positive

Law = Literal["pid", "computed_torque", "off"]
LAWS: tuple[str, ...] = ("pid", "computed_torque", "off")


@dataclass(frozen=True)
class Gains:
    """Per-joint gains and torque limits (one entry per actuated joint)."""

    kp: tuple[float, ...]
    ki: tuple[float, ...]
    kd: tuple[float, ...]
    tau_max: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.kp)
        for name in ("kp", "ki", "kd", "tau_max"):
            values = getattr(self, name)
            if len(values) != n:
                raise FieldError(f"gains.{name}", f"needs {n} entries, got {len(values)}")
            for v in values:
                check_positive(v, f"gains.{name}", allow_zero=name != "tau_max")

    @staticmethod
    def uniform(n: int, kp: float, ki: float, kd: float, tau_max: float) -> Gains:
        """The same gains on all ``n`` joints."""
        return Gains((kp,) * n, (ki,) * n, (kd,) * n, (tau_max,) * n)


def wrap(a: float) -> float:
    """An angle to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def saturate(tau: list[float], limit: tuple[float, ...]) -> list[float]:
    """Clip each torque to +-limit."""
    return [min(max(t, -m), m) for t, m in zip(tau, limit, strict=True)]
