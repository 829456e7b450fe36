"""The Stewart platform with 1D self-motion manifolds (thesis 7.3.1).

The rotation gamma about the tool axis z_Sigma is irrelevant, so six leg lengths theta_j
control five task variables; the planar slice t = (y, z) is analysed at fixed (x, alpha,
beta), which become parameters. (7.2) is (7.9): |R_x(alpha) R_y(beta) R_z(gamma) b_j + p -
a_j|^2 - theta_j^2 = 0, j = 1..6, with the passive psi = gamma.

Solving (7.2) with theta_k swept: (7.9) for leg k is C cos gamma + S sin gamma + I = 0 with
known C, S, I (two solutions gamma = atan2(S, C) +- acos(-I / hypot(C, S))); then every other
theta_j follows from (7.10). Joint limits theta_min <= theta_j <= theta_max; collisions
(optional) between the eight cylinders of 7.3.1 (six legs, base and platform discs) through
:func:`kinematics.stewart_collision.collides`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from kinematics import stewart as K
from kinematics.barriers._collision_kernels import CONTACT_BAND, stewart_decide
from kinematics.barriers._sweep_kernels import stewart_jacobians, stewart_sweep
from kinematics.stewart_collision import CollisionModel, checked_pairs, collides, fcl_decide


@dataclass(frozen=True)
class StewartBarriers:
    """(7.9)-(7.10) for the design ``a, b (6, 3)`` at fixed ``x, alpha, beta`` (7.3.1:
    x = 0.3, alpha = 0.63 rad, beta = 0, theta in [0.55, 1])."""

    a: np.ndarray
    b: np.ndarray
    x: float = 0.3
    alpha: float = 0.63
    beta: float = 0.0
    theta_min: float = 0.55
    theta_max: float = 1.0
    collisions: bool = False
    model: CollisionModel = field(default_factory=CollisionModel)
    n: int = 6
    m: int = 2
    r: int = 1
    p: int = 1

    @property
    def lower(self) -> np.ndarray:
        return np.full(6, self.theta_min)

    @property
    def upper(self) -> np.ndarray:
        return np.full(6, self.theta_max)

    def _m(self) -> np.ndarray:
        """R_x(alpha) R_y(beta)."""
        return K.euler_matrix(np.array([self.alpha, self.beta, 0.0]))

    def pose(self, t: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Poses ``(*batch, 6)`` (x, y, z, alpha, beta, gamma) for ``gamma (*batch,)``."""
        g = np.asarray(gamma, dtype=float)
        const = np.array([self.x, t[0], t[1], self.alpha, self.beta])
        return np.concatenate([np.broadcast_to(const, (*g.shape, 5)), g[..., None]], axis=-1)

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        (k,) = axes
        p = np.array([self.x, t[0], t[1]])
        q = self._m().T @ (p - self.a[k])
        bk = self.b[k]
        C = 2 * (q[0] * bk[0] + q[1] * bk[1])
        S = 2 * (q[1] * bk[0] - q[0] * bk[1])
        v = values[:, 0]
        I = bk @ bk + (p - self.a[k]) @ (p - self.a[k]) + 2 * q[2] * bk[2] - v**2
        amp = np.hypot(C, S)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = -I / amp
            half = np.arccos(np.where(np.abs(c) <= 1.0, c, np.nan))
        base = np.arctan2(S, C)
        gamma = np.stack([base + half, base - half], axis=1)  # (K, 2), NaN where unreal
        theta = K.inverse(self.a, self.b, self.pose(t, np.nan_to_num(gamma)))
        theta = np.where(np.isnan(gamma)[..., None], np.nan, theta)
        return theta.astype(complex), gamma[..., None].astype(complex)

    def _p(self, t: np.ndarray) -> np.ndarray:
        return np.array([self.x, t[0], t[1]], dtype=float)

    def sweep(self, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Compiled :meth:`solve` over every leg and swept value (Algorithm 5, 7.3.1)."""
        theta, gamma = stewart_sweep(
            np.ascontiguousarray(self.a, dtype=float),
            np.ascontiguousarray(self.b, dtype=float),
            self._m(),
            self._p(t),
            np.ascontiguousarray(values, dtype=float),
            float(self.theta_min),
            float(self.theta_max),
        )
        return theta, gamma[:, None]

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        legs = K.leg_vectors(self.a, self.b, self.pose(t, psi[:, 0]))
        return np.sum(legs**2, axis=-1) - theta**2

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return stewart_jacobians(
            np.ascontiguousarray(self.a, dtype=float),
            np.ascontiguousarray(self.b, dtype=float),
            self._m(),
            self._p(t),
            np.ascontiguousarray(theta, dtype=float),
            np.ascontiguousarray(psi[:, 0], dtype=float),
        )

    def jacobians_reference(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`jacobians` in numpy."""
        n = len(theta)
        g = psi[:, 0]
        legs = K.leg_vectors(self.a, self.b, self.pose(t, g))  # (N, 6, 3)
        cg, sg = np.cos(g), np.sin(g)
        # d/dgamma of R_z(gamma) b = (-s bx - c by, c bx - s by, 0), rotated by R_x R_y
        bx, by = self.b[:, 0], self.b[:, 1]
        dz = np.stack(
            [-sg[:, None] * bx - cg[:, None] * by, cg[:, None] * bx - sg[:, None] * by, np.zeros((n, 6))], -1
        )
        dl = dz @ self._m().T
        f_theta = np.zeros((n, 6, 6))
        idx = np.arange(6)
        f_theta[:, idx, idx] = -2 * theta
        f_psi = 2 * np.sum(legs * dl, axis=-1)[..., None]
        f_t = 2 * legs[..., 1:3]
        return f_theta, f_psi, f_t

    @cached_property
    def _pairs(self) -> list[tuple[int, int]]:
        """The link pairs checked for this design."""
        return checked_pairs(self.a, self.b, self.model)

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """No collision: :func:`collides_compiled` (compiled bounds and cylinder tests, fcl
        only within :data:`CONTACT_BAND` of contact)."""
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        return ~collides_compiled(self.a, self.b, self.pose(t, psi[:, 0]), self.model, self._pairs)

    def admissible_reference(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`admissible` with the numpy bounds of :func:`collides`."""
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        return ~collides(self.a, self.b, self.pose(t, psi[:, 0]), self.model)


def collides_compiled(
    a: np.ndarray,
    b: np.ndarray,
    flat: np.ndarray,
    model: CollisionModel,
    pairs: list[tuple[int, int]],
    band: float = CONTACT_BAND,
) -> np.ndarray:
    """bool ``(N,)``: :func:`kinematics.stewart_collision.collides` at the real poses ``flat
    (N, 6)`` for the link pairs ``pairs``, in one compiled loop
    (:func:`kinematics.barriers._collision_kernels.stewart_decide`: the capsule/disc bounds,
    then a GJK test of the two cylinders of 7.3.1 with a separation or shrunk-intersection
    certificate); fcl decides only the pairs within ``band`` of contact."""
    rot = np.ascontiguousarray(K.euler_matrix(flat[:, 3:]), dtype=float)
    out, undecided = stewart_decide(
        np.ascontiguousarray(a, dtype=float),
        np.ascontiguousarray(b, dtype=float),
        rot,
        np.ascontiguousarray(flat[:, :3], dtype=float),
        np.array(pairs, dtype=np.int64).reshape(-1, 2),
        np.array(
            [model.leg_radius, model.base_radius, model.platform_radius, model.disc_height], dtype=float
        ),
        float(band),
    )
    fcl_decide(a, b, flat, model, pairs, undecided, out)
    return out
