"""Two small redundant mechanisms whose self-motion manifolds are known in closed form.

:class:`CircleWithBand` is the 2-DOF mechanism of fig. 7.5a (thesis 7.2.5.1): links OP and
PQ of unit length, task t1 the orientation of OP, joint coordinates theta = Q, passive psi the
orientation of PQ, so (7.2) is f = theta - P(t1) - (cos psi, sin psi) = 0 and the manifold is
the unit circle C around P = (cos t1, sin t1). Collisions forbid Q in the band
H = {band_low < theta_2 < band_high}. With H = (1, 2) the workspace has the bidirectional
elusive barrier B at sin t1 = 1 (the isolated manifold V = (0, 2) exists only there); with
H = (1, 1.99) it splits into the barriers B1, B2 at sin t1 = 0.99 (fig. 7.6e), between which
there are two manifolds (the cap of C above H and the rest of C below H).

:class:`ReachTwoR` is a 2R serial arm whose task is the distance t from the base to the tip:
f = l1^2 + l2^2 + 2 l1 l2 cos theta_2 - t^2 (no passive variable). For |l1 - l2| < t < l1 + l2
the manifolds are the two lines theta_2 = +-acos(...) (the two elbows) swept by theta_1;
they merge at t = l1 + l2 and vanish beyond.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class CircleWithBand:
    """Fig. 7.5a with the forbidden band H of 7.2.5.1 (open interval of theta_2)."""

    band_low: float = 1.0
    band_high: float = 1.99
    n: int = 2
    m: int = 1
    r: int = 1
    p: int = 1
    lower: np.ndarray = field(default_factory=lambda: np.array([-2.2, -2.2]))
    upper: np.ndarray = field(default_factory=lambda: np.array([2.2, 2.2]))

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.cos(t[0]), np.sin(t[0])
        v = values[:, 0].astype(complex)
        if axes == (0,):
            base = np.arccos(v - c)
            psi = np.stack([base, -base], axis=1)
            theta = np.stack([np.broadcast_to(v[:, None], psi.shape), s + np.sin(psi)], axis=-1)
        else:
            base = np.arcsin(v - s)
            psi = np.stack([base, np.pi - base], axis=1)
            theta = np.stack([c + np.cos(psi), np.broadcast_to(v[:, None], psi.shape)], axis=-1)
        return theta, psi[..., None]

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        p = np.array([np.cos(t[0]), np.sin(t[0])])
        return theta - p - np.stack([np.cos(psi[:, 0]), np.sin(psi[:, 0])], axis=-1)

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(theta)
        f_theta = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
        f_psi = np.stack([np.sin(psi[:, 0]), -np.cos(psi[:, 0])], axis=-1)[..., None]
        f_t = np.broadcast_to(np.array([[np.sin(t[0])], [-np.cos(t[0])]]), (n, 2, 1)).copy()
        return f_theta, f_psi, f_t

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        return ~((theta[:, 1] > self.band_low) & (theta[:, 1] < self.band_high))


@dataclass(frozen=True)
class ReachTwoR:
    """2R arm, task = distance base-tip; joints theta_1, theta_2 in [-pi, pi]."""

    l1: float = 1.0
    l2: float = 0.6
    n: int = 2
    m: int = 1
    r: int = 1
    p: int = 0
    lower: np.ndarray = field(default_factory=lambda: np.array([-np.pi, -np.pi]))
    upper: np.ndarray = field(default_factory=lambda: np.array([np.pi, np.pi]))

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        k = len(values)
        if axes == (1,):
            # theta_1 does not enter f: no isolated solution (the theta_2 parametrisation
            # is singular everywhere)
            return np.full((k, 1, 2), np.nan + 0j), np.zeros((k, 1, 0))
        c = (t[0] ** 2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        e = np.arccos(complex(c))
        theta = np.zeros((k, 2, 2), dtype=complex)
        theta[:, :, 0] = values[:, :1]
        theta[:, 0, 1] = e
        theta[:, 1, 1] = -e
        return theta, np.zeros((k, 2, 0))

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        return (self.l1**2 + self.l2**2 + 2 * self.l1 * self.l2 * np.cos(theta[:, 1:2])) - t[0] ** 2

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = len(theta)
        f_theta = np.zeros((n, 1, 2))
        f_theta[:, 0, 1] = -2 * self.l1 * self.l2 * np.sin(theta[:, 1])
        return f_theta, np.zeros((n, 1, 0)), np.full((n, 1, 1), -2 * t[0])

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.ones(len(theta), dtype=bool)
