"""The Stewart platform with 2D self-motion manifolds (thesis 7.3.2).

As in 7.3.1 the task is t = (y, z) at fixed x and alpha, but now both beta and gamma are
irrelevant: psi = (beta, gamma) are passive, r = 2, and Algorithm 5 sweeps the 15 coordinate
planes (theta_j1, theta_j2) of the six leg lengths, solving (7.11)-(7.12) for (beta, gamma)
(:mod:`kinematics.barriers._stewart2d_kernels`) and (7.10) for the other four legs. Collisions
(optional, experiment 4 of table 7.1) between the eight cylinders of 7.3.1 through
:func:`kinematics.barriers.stewart.collides_compiled` (compiled bounds and cylinder tests,
fcl only within 1e-5 m of contact); :func:`kinematics.stewart_collision.collides` is the
reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from kinematics import stewart as K
from kinematics.barriers._stewart2d_kernels import stewart2d_jacobians, stewart2d_sweep
from kinematics.barriers.stewart import collides_compiled
from kinematics.stewart_collision import CollisionModel, checked_pairs, collides


@dataclass(frozen=True)
class StewartBarriers2D:
    """(7.9)-(7.12) for the design ``a, b (6, 3)`` at fixed ``x, alpha`` (7.3.2: x = 0.3,
    alpha = 0.63 rad, theta in [0.55, 1])."""

    a: np.ndarray
    b: np.ndarray
    x: float = 0.3
    alpha: float = 0.63
    theta_min: float = 0.55
    theta_max: float = 1.0
    collisions: bool = False
    model: CollisionModel = field(default_factory=CollisionModel)
    n: int = 6
    m: int = 2
    r: int = 2
    p: int = 2

    @property
    def lower(self) -> np.ndarray:
        return np.full(6, self.theta_min)

    @property
    def upper(self) -> np.ndarray:
        return np.full(6, self.theta_max)

    def _rx(self) -> np.ndarray:
        return K.euler_matrix(np.array([self.alpha, 0.0, 0.0]))

    def _p(self, t: np.ndarray) -> np.ndarray:
        return np.array([self.x, t[0], t[1]], dtype=float)

    def pose(self, t: np.ndarray, psi: np.ndarray) -> np.ndarray:
        """Poses ``(N, 6)`` (x, y, z, alpha, beta, gamma) for ``psi (N, 2)``."""
        n = len(psi)
        const = np.broadcast_to(np.array([self.x, t[0], t[1], self.alpha]), (n, 4))
        return np.concatenate([const, psi], axis=-1)

    def sweep(self, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Algorithm 5 on the 15 planes, compiled."""
        return stewart2d_sweep(
            np.ascontiguousarray(self.a, dtype=float),
            np.ascontiguousarray(self.b, dtype=float),
            self._rx(),
            self._p(np.asarray(t, dtype=float)),
            np.ascontiguousarray(values, dtype=float),
            float(self.theta_min),
            float(self.theta_max),
        )

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(7.11)-(7.12) at the swept pairs ``values (K, 2)`` of legs ``axes``: roots of the
        degree-8 resultant in tan(beta / 2) by the companion matrix (numpy), ``(K, 8, 6)``
        and ``(K, 8, 2)``, complex or NaN where a root is not real."""
        j1, j2 = axes
        p = self._p(np.asarray(t, dtype=float))
        rx = self._rx()
        d = p - self.a
        q = d @ rx  # rows q_j = R_x^T d_j
        dd = np.sum(self.b**2, -1) + np.sum(d**2, -1)
        # A_j, B_j, K_j as combinations of (cos beta, sin beta, 1)
        forms = []
        for j, v in ((j1, values[:, 0]), (j2, values[:, 1])):
            bj, qj = self.b[j], q[j]
            ca = np.array([2 * bj[0] * qj[0], -2 * bj[0] * qj[2], 2 * qj[1] * bj[1]])
            cb = np.array([-2 * bj[1] * qj[0], 2 * bj[1] * qj[2], 2 * qj[1] * bj[0]])
            ck = np.array([2 * bj[2] * qj[2], 2 * bj[2] * qj[0], dd[j]])
            ck_rows = np.broadcast_to(ck, (len(v), 3)).copy()
            ck_rows[:, 2] -= v**2
            forms.append((np.broadcast_to(ca, (len(v), 3)), np.broadcast_to(cb, (len(v), 3)), ck_rows))
        (a1, b1, c1), (a2, b2, c2) = forms

        def quad(c: np.ndarray) -> np.ndarray:
            # cos = (1 - u^2) / (1 + u^2), sin = 2 u / (1 + u^2): numerator in u, (K, 3) low first
            return np.stack([c[:, 0] + c[:, 2], 2 * c[:, 1], c[:, 2] - c[:, 0]], axis=-1)

        def mul(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            out = np.zeros((len(x), x.shape[1] + y.shape[1] - 1))
            for i in range(x.shape[1]):
                out[:, i : i + y.shape[1]] += x[:, i : i + 1] * y
            return out

        A1, B1, C1, A2, B2, C2 = (quad(c) for c in (a1, b1, c1, a2, b2, c2))
        e1 = mul(B1, C2) - mul(B2, C1)
        e2 = mul(C1, A2) - mul(C2, A1)
        e3 = mul(A1, B2) - mul(A2, B1)
        poly = mul(e1, e1) + mul(e2, e2) - mul(e3, e3)  # (K, 9), degree 8 in u, low first
        k = len(values)
        beta = np.full((k, 8), np.nan + 0j)
        lead = poly[:, -1]
        ok = np.abs(lead) > 1e-300
        if ok.any():
            comp = np.zeros((int(ok.sum()), 8, 8))
            comp[:, 1:, :-1] = np.eye(7)
            comp[:, :, -1] = -poly[ok, :-1] / lead[ok, None]
            u = np.linalg.eigvals(comp)
            beta[ok] = 2 * np.arctan(u)
        real = np.abs(beta.imag) <= 1e-7
        br = np.where(real, beta.real, np.nan)
        cbt, sbt = np.cos(br), np.sin(br)

        def ev(c: np.ndarray) -> np.ndarray:
            return c[:, None, 0] * cbt + c[:, None, 1] * sbt + c[:, None, 2]

        va1, vb1, vc1, va2, vb2, vc2 = (ev(c) for c in (a1, b1, c1, a2, b2, c2))
        det = va1 * vb2 - va2 * vb1
        with np.errstate(invalid="ignore", divide="ignore"):
            cg = (vb1 * vc2 - vb2 * vc1) / det
            sg = (vc1 * va2 - vc2 * va1) / det
        gamma = np.arctan2(sg, cg)
        gamma = np.where(np.abs(np.hypot(cg, sg) - 1.0) <= 1e-6, gamma, np.nan)
        psi = np.stack([br, gamma], axis=-1)
        pose = np.concatenate(
            [np.broadcast_to(np.array([self.x, t[0], t[1], self.alpha]), (k, 8, 4)), np.nan_to_num(psi)], -1
        )
        theta = K.inverse(self.a, self.b, pose)
        bad = np.isnan(psi).any(-1)
        theta = np.where(bad[..., None], np.nan, theta)
        theta[..., j1] = np.where(bad, np.nan, values[:, None, 0])
        theta[..., j2] = np.where(bad, np.nan, values[:, None, 1])
        return theta.astype(complex), psi.astype(complex)

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        legs = K.leg_vectors(self.a, self.b, self.pose(t, psi))
        return np.sum(legs**2, axis=-1) - theta**2

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return stewart2d_jacobians(
            np.ascontiguousarray(self.a, dtype=float),
            np.ascontiguousarray(self.b, dtype=float),
            self._rx(),
            self._p(np.asarray(t, dtype=float)),
            np.ascontiguousarray(theta, dtype=float),
            np.ascontiguousarray(psi, dtype=float),
        )

    @cached_property
    def _pairs(self) -> list[tuple[int, int]]:
        """The link pairs checked for this design."""
        return checked_pairs(self.a, self.b, self.model)

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """No collision between the cylinders of 7.3.1: :func:`collides_compiled`."""
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        return ~collides_compiled(self.a, self.b, self.pose(t, psi), self.model, self._pairs)

    def admissible_reference(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`admissible` with the numpy bounds and fcl of :func:`collides`."""
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        return ~collides(self.a, self.b, self.pose(t, psi), self.model)
