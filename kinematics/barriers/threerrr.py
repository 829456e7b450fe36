"""The 3RRR with 1D self-motion manifolds (thesis 7.3.3): actuated angles alpha_j control
the position t = (x, y) of the platform centre, its orientation psi = phi is passive.

Augmented joint coordinates (7.13): theta = (cos a1, sin a1, cos a2, sin a2, cos a3, sin a3),
each in [-1, 1], which removes the wrapping of angles from the kd-trees; (7.2) is then the six
equations (7.14)-(7.16) (unit circles) and (7.17)-(7.19) (distal link lengths), with the
geometry of :mod:`kinematics.threerrr`.

Solving (7.2) with theta_k swept (7.3.3): the partner coordinate of the same leg j = k // 2
follows from its unit circle (two signs), so alpha_j and A_j are known; (7.17)-(7.19) for leg j
is C cos phi + S sin phi + I = 0 in phi (two solutions); with phi the platform joints B_i of
the two other legs are known and their 2R inverse kinematics gives two elbows each. So 16
candidates per swept value, complex where a step has no real solution.

Collisions (optional): the distal links are rectangles of length b_j + 2 lambda and width w
centred on A_j B_j (fig. 7.13), tested pairwise with the separating axis theorem (in the
compiled sweep, only for the pairs that the distance of the two link axes leaves undecided).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from kinematics import threerrr as K
from kinematics.barriers._sweep_kernels import rrr_jacobians, rrr_links_free, rrr_sweep
from kinematics.fivebar import leg_angles

#: 2 lambda = w = 0.035 m (7.3.3)
LINK_WIDTH = 0.035
LINK_OVERHANG = 0.0175


@dataclass(frozen=True)
class ThreeRRRBarriers:
    """(7.13)-(7.19) for geometry ``g`` (:data:`kinematics.threerrr.Geometry`)."""

    g: K.Geometry
    collisions: bool = False
    width: float = LINK_WIDTH
    overhang: float = LINK_OVERHANG
    n: int = 6
    m: int = 2
    r: int = 1
    p: int = 1
    lower: np.ndarray = field(default_factory=lambda: -np.ones(6))
    upper: np.ndarray = field(default_factory=lambda: np.ones(6))
    #: cos alpha_j of the three legs index the matching boxes (cos and sin of one angle would not)
    bucket_axes: tuple[int, ...] = (0, 2, 4)

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        (k,) = axes
        j = k // 2
        a = np.asarray(self.g[0], dtype=float)
        b = np.asarray(self.g[1], dtype=float)
        o = K.base_points(self.g)
        rho = self.g[2] / np.sqrt(3.0)
        tj = K.PLATFORM_ANGLES
        v = values[:, 0]
        with np.errstate(invalid="ignore"):
            w = np.sqrt(1.0 - v**2)
            other = np.stack([w, -w], axis=1)  # (K, 2): the partner coordinate, two signs
            vv = np.broadcast_to(v[:, None], other.shape)
            cs, sn = (vv, other) if k % 2 == 0 else (other, vv)
            # phi from (7.17)-(7.19) of leg j: d . e(phi + t_j) = (|d|^2 + rho^2 - b_j^2) / (2 rho)
            dx = t[0] - o[j, 0] - a[j] * cs
            dy = t[1] - o[j, 1] - a[j] * sn
            dd = np.hypot(dx, dy)
            c = (dd**2 + rho**2 - b[j] ** 2) / (2 * rho * np.where(dd == 0, np.nan, dd))
            half = np.arccos(np.where(np.abs(c) <= 1.0, c, np.nan))
            base = np.arctan2(dy, dx) - tj[j]
            phi = np.stack([base + half, base - half], axis=-1)  # (K, 2, 2), NaN if unreal
        pose = np.stack([np.full(phi.shape, t[0]), np.full(phi.shape, t[1]), phi], axis=-1)
        bj = K.platform_joints(self.g, pose)  # (K, 2, 2, 3, 2)
        rest = [i for i in range(3) if i != j]
        with np.errstate(invalid="ignore"):
            e0 = leg_angles(o[rest[0]], float(a[rest[0]]), float(b[rest[0]]), bj[..., rest[0], :])
            e1 = leg_angles(o[rest[1]], float(a[rest[1]]), float(b[rest[1]]), bj[..., rest[1], :])
        shape = (len(v), 2, 2, 2, 2)
        theta = np.zeros((*shape, 6), dtype=complex)
        theta[..., 2 * j] = np.broadcast_to(cs[:, :, None, None, None], shape)
        theta[..., 2 * j + 1] = np.broadcast_to(sn[:, :, None, None, None], shape)
        al0 = np.broadcast_to(e0[:, :, :, :, None], shape)
        al1 = np.broadcast_to(e1[:, :, :, None, :], shape)
        theta[..., 2 * rest[0]] = np.cos(al0)
        theta[..., 2 * rest[0] + 1] = np.sin(al0)
        theta[..., 2 * rest[1]] = np.cos(al1)
        theta[..., 2 * rest[1] + 1] = np.sin(al1)
        psi = np.broadcast_to(phi[:, :, :, None, None], shape)[..., None].astype(complex)
        return theta.reshape(len(v), 16, 6), psi.reshape(len(v), 16, 1)

    @cached_property
    def _arrays_once(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        o = np.ascontiguousarray(K.base_points(self.g), dtype=float)
        a = np.ascontiguousarray(self.g[0], dtype=float) * np.ones(3)
        b = np.ascontiguousarray(self.g[1], dtype=float) * np.ones(3)
        plat = np.ascontiguousarray(K.platform_points(self.g), dtype=float)
        return o, a, b, float(self.g[2] / np.sqrt(3.0)), plat

    def _arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """O_j, a_j, b_j, the platform radius rho and B_j - P at phi = 0 (computed once)."""
        return self._arrays_once

    @property
    def sweep_admissible(self) -> bool:
        """:meth:`sweep` applies :meth:`admissible` itself (the collision test, fused into
        the compiled loop) when collisions are on."""
        return self.collisions

    def sweep(self, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Compiled :meth:`solve` over every augmented coordinate and swept value (7.3.3),
        keeping only the collision-free samples when collisions are on (the samples of
        :meth:`admissible` on the plain sweep, in the same order)."""
        o, a, b, rho, plat = self._arrays()
        theta, phi = rrr_sweep(
            o,
            a,
            b,
            rho,
            plat,
            np.ascontiguousarray(t, dtype=float),
            np.ascontiguousarray(values, dtype=float),
            float(self.width) if self.collisions else 0.0,
            float(self.overhang),
        )
        return theta, phi[:, None]

    def _links(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A_j and B_j ``(N, 3, 2)``."""
        o = K.base_points(self.g)
        a = np.asarray(self.g[0], dtype=float)
        u = theta.reshape(-1, 3, 2)
        aj = o + a[:, None] * u
        pose = np.concatenate([np.broadcast_to(t, (len(theta), 2)), psi], axis=-1)
        return aj, K.platform_joints(self.g, pose)

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        u = theta.reshape(-1, 3, 2)
        aj, bj = self._links(theta, psi, t)
        b = np.asarray(self.g[1], dtype=float)
        return np.concatenate([np.sum(u**2, -1) - 1.0, np.sum((bj - aj) ** 2, -1) - b**2], axis=-1)

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        o, a, _, rho, plat = self._arrays()
        return rrr_jacobians(
            o,
            a,
            rho,
            plat,
            np.ascontiguousarray(t, dtype=float),
            np.ascontiguousarray(theta, dtype=float),
            np.ascontiguousarray(psi[:, 0], dtype=float),
        )

    def jacobians_reference(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`jacobians` in numpy."""
        n = len(theta)
        a = np.asarray(self.g[0], dtype=float)
        rho = self.g[2] / np.sqrt(3.0)
        aj, bj = self._links(theta, psi, t)
        d = bj - aj  # D_j = P - O_j - a_j u_j - rho e(phi + t_j)
        ang = psi[:, 0, None] + np.array(K.PLATFORM_ANGLES)
        de = rho * np.stack([np.sin(ang), -np.cos(ang)], axis=-1)  # d(-rho e)/dphi
        f_theta = np.zeros((n, 6, 6))
        f_psi = np.zeros((n, 6, 1))
        f_t = np.zeros((n, 6, 2))
        for j in range(3):
            f_theta[:, j, 2 * j : 2 * j + 2] = 2 * theta[:, 2 * j : 2 * j + 2]
            f_theta[:, 3 + j, 2 * j : 2 * j + 2] = -2 * a[j] * d[:, j]
            f_psi[:, 3 + j, 0] = 2 * np.sum(d[:, j] * de[:, j], -1)
            f_t[:, 3 + j] = 2 * d[:, j]
        return f_theta, f_psi, f_t

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        o, a, _, _, plat = self._arrays()
        return rrr_links_free(
            o,
            a,
            plat,
            np.ascontiguousarray(t, dtype=float),
            np.ascontiguousarray(theta, dtype=float),
            np.ascontiguousarray(psi[:, 0], dtype=float),
            float(self.width),
            float(self.overhang),
        )

    def admissible_reference(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """:meth:`admissible` with numpy (:func:`rectangles_overlap`)."""
        if not self.collisions:
            return np.ones(len(theta), dtype=bool)
        aj, bj = self._links(theta, psi, t)
        ok = np.ones(len(theta), dtype=bool)
        for i, k in ((0, 1), (0, 2), (1, 2)):
            ok &= ~rectangles_overlap(aj[:, i], bj[:, i], aj[:, k], bj[:, k], self.width, self.overhang)
        return ok


def _rectangle(p: np.ndarray, q: np.ndarray, width: float, overhang: float) -> np.ndarray:
    """Corners ``(N, 4, 2)`` of the rectangle around segment p-q, extended by ``overhang``
    beyond both ends, of total width ``width``."""
    d = q - p
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    u = d / np.where(length > 0, length, 1.0)
    nrm = np.stack([-u[:, 1], u[:, 0]], axis=-1)
    a = p - overhang * u
    b = q + overhang * u
    h = 0.5 * width * nrm
    return np.stack([a - h, b - h, b + h, a + h], axis=1)


def rectangles_overlap(
    p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray, width: float, overhang: float
) -> np.ndarray:
    """bool ``(N,)``: the link rectangles around p1-q1 and p2-q2 intersect (separating axis
    theorem: two rectangles are disjoint iff their projections on one of the four edge
    normals are disjoint)."""
    r1 = _rectangle(p1, q1, width, overhang)
    r2 = _rectangle(p2, q2, width, overhang)
    sep = np.zeros(len(p1), dtype=bool)
    for r in (r1, r2):
        for e in (r[:, 1] - r[:, 0], r[:, 3] - r[:, 0]):
            ax = e / np.maximum(np.linalg.norm(e, axis=-1, keepdims=True), 1e-300)
            s1 = np.einsum("nkd,nd->nk", r1, ax)
            s2 = np.einsum("nkd,nd->nk", r2, ax)
            sep |= (s1.max(-1) < s2.min(-1)) | (s2.max(-1) < s1.min(-1))
    return ~sep
