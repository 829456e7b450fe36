"""Rigid-body model of the planar 3RRR (thesis 7.3.3, eqs. 7.17-7.19; PaRoLa 4.3.1) as a
constrained system, integrated by :mod:`kinematics.dynamics.simulate`.

Coordinates ``q = (alpha1..3, beta1..3, x, y, phi)``: the actuated angles of the proximal
links (as in :mod:`kinematics.threerrr`), the absolute angles of the distal links A_j -> B_j,
and the platform pose (centre P and orientation). Six closure constraints
``O_j + a_j e(alpha_j) + b_j e(beta_j) - P - R(phi) c_j = 0`` (``c_j`` the platform joints
at phi = 0); the index-1 DAE ``M q'' + G^T lambda = f``, ``G q'' = -G' q'`` is solved through
the 6 x 6 system ``G M^-1 G^T``. As for the 5R, ``G`` keeps full rank at a parallel
singularity (only its passive 6 x 6 block degenerates), so the model carries its momentum
through it.

Bodies: proximal and distal links are bars with the centre of mass at their middle, masses
``m_prox``, ``m_dist`` (the same for the three legs) and centroidal inertias ``m l^2 / 12``;
the platform is a uniform equilateral triangle of side h (mass ``m_platform``, inertia
``m h^2 / 12`` about P). Gravity along -y, viscous friction at the motors (``b``) and at the
six passive joints (``b_passive``). ``M`` is block diagonal: one 2 x 2 block per leg, a
diagonal one for the platform.

The assembly-mode label is the sign of det J (:func:`kinematics.threerrr.det_parallel`):
0 where it is positive. numpy arrays of 9 coordinates (the 6 x 6 solve dominates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import FieldError, check_positive
from kinematics import threerrr as K
from kinematics.dynamics import _threerrr_kernels as _kernels
from kinematics.dynamics._fields import inertia_field, inertia_info
from kinematics.dynamics.fivebar import ModelState

Vec = list[float]
_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # rotation by +90 degrees


@dataclass(frozen=True)
class ThreeRRRInertia:
    """Masses, gravity and friction of a 3RRR (lengths in m, masses in kg, times in s)."""

    m_prox: float = inertia_field(0.2, "kg", "mass of each proximal link O_j-A_j")
    m_dist: float = inertia_field(0.2, "kg", "mass of each distal link A_j-B_j")
    m_platform: float = inertia_field(0.5, "kg", "mass of the platform (uniform triangle)")
    g: float = inertia_field(0.0, "m/s^2", "gravity along -y of the robot plane (0: off)")
    b: float = inertia_field(0.0, "N m s", "viscous friction at the actuated joints")
    b_passive: float = inertia_field(0.0, "N m s", "viscous friction at the six passive joints")

    def __post_init__(self) -> None:
        for name in ("m_prox", "m_dist", "m_platform"):
            check_positive(getattr(self, name), f"inertia.{name}")
        for name in ("g", "b", "b_passive"):
            check_positive(getattr(self, name), f"inertia.{name}", allow_zero=True)

    @staticmethod
    def field_info() -> dict[str, dict[str, str]]:
        return inertia_info(ThreeRRRInertia)


class ThreeRRRModel:
    """The constrained dynamics of one 3RRR design (``g`` of :mod:`kinematics.threerrr`)."""

    n_actuated = 3

    def __init__(self, g: K.Geometry, inertia: ThreeRRRInertia) -> None:
        self.geometry = g
        self.inertia = inertia
        a, b = np.asarray(g[0], dtype=float), np.asarray(g[1], dtype=float)
        i = inertia
        self._a, self._b = a, b
        self._o = K.base_points(g)
        self._c = K.platform_points(g)
        self._la = i.m_prox * a**2 / 12 + i.m_prox * a**2 / 4 + i.m_dist * a**2  # (3,)
        self._lc = i.m_dist * a * b / 2
        self._lb = i.m_dist * b**2 / 12 + i.m_dist * b**2 / 4
        self._mp = np.array([i.m_platform, i.m_platform, i.m_platform * g[2] ** 2 / 12])
        self._ga = i.g * (i.m_prox / 2 + i.m_dist) * a
        self._gb = i.g * i.m_dist / 2 * b
        self._gp = i.g * i.m_platform
        self._p = np.concatenate(
            [
                a,
                b,
                self._o.ravel(),
                self._c.ravel(),
                self._la,
                self._lc,
                self._lb,
                self._mp,
                self._ga,
                self._gb,
                [self._gp, i.b, i.b_passive],
            ]
        )
        self._tol = 1e-13 * K.scale_of(g)

    # -- kinematics --------------------------------------------------------------------

    def _split(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return q[0:3], q[3:6], q[6:9]

    def constraints(self, q: Vec) -> np.ndarray:
        al, be, p = self._split(np.asarray(q, dtype=float))
        ea = np.stack([np.cos(al), np.sin(al)], axis=-1)
        eb = np.stack([np.cos(be), np.sin(be)], axis=-1)
        return (self._o + self._a[:, None] * ea + self._b[:, None] * eb - p[:2] - self._rc(p[2])).ravel()

    def _rc(self, phi: float) -> np.ndarray:
        c, s = np.cos(phi), np.sin(phi)
        return self._c @ np.array([[c, s], [-s, c]])  # rows R(phi) c_j

    def _jacobian(self, q: np.ndarray) -> np.ndarray:
        al, be, p = self._split(q)
        G = np.zeros((6, 9))
        rows_x, rows_y, legs = np.array([0, 2, 4]), np.array([1, 3, 5]), np.arange(3)
        G[rows_x, legs], G[rows_y, legs] = -self._a * np.sin(al), self._a * np.cos(al)
        G[rows_x, legs + 3], G[rows_y, legs + 3] = -self._b * np.sin(be), self._b * np.cos(be)
        G[rows_x, 6] = G[rows_y, 7] = -1.0
        rc = self._rc(p[2])
        G[rows_x, 8], G[rows_y, 8] = rc[:, 1], -rc[:, 0]  # -J R(phi) c_j
        return G

    def _minv(self, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """M^-1 x for ``x (9,)`` or ``(9, k)``: the leg blocks inverted in closed form."""
        al, be, _ = self._split(q)
        cx = self._lc * np.cos(al - be)
        det = self._la * self._lb - cx * cx
        x = x.reshape(9, -1)
        out = np.empty_like(x)
        xa, xb = x[0:3], x[3:6]
        out[0:3] = ((self._lb / det)[:, None] * xa) - ((cx / det)[:, None] * xb)
        out[3:6] = ((self._la / det)[:, None] * xb) - ((cx / det)[:, None] * xa)
        out[6:9] = x[6:9] / self._mp[:, None]
        return out

    def _gamma(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        al, be, p = self._split(q)
        wa, wb, wp = self._split(qd)
        ea = np.stack([np.cos(al), np.sin(al)], axis=-1)
        eb = np.stack([np.cos(be), np.sin(be)], axis=-1)
        return (
            -(self._a * wa**2)[:, None] * ea - (self._b * wb**2)[:, None] * eb + self._rc(p[2]) * wp[2] ** 2
        ).ravel()

    def pose(self, q: Vec) -> tuple[float, ...]:
        return float(q[6]), float(q[7]), float(q[8])

    def det_j(self, q: Vec) -> float:
        """det J of :func:`kinematics.threerrr.det_parallel` (numba kernel; on the model's
        coordinates, the distal directions are the b_j e(beta_j))."""
        return float(_kernels.det_j(self._p, np.asarray(q, dtype=float)))

    def mode(self, q: Vec) -> int:
        return 0 if self.det_j(q) > 0 else 1

    # -- dynamics ----------------------------------------------------------------------

    def _mass(self, q: np.ndarray) -> np.ndarray:
        al, be, _ = self._split(q)
        M = np.zeros((9, 9))
        cx = self._lc * np.cos(al - be)
        for j in range(3):
            M[j, j], M[3 + j, 3 + j] = self._la[j], self._lb[j]
            M[j, 3 + j] = M[3 + j, j] = cx[j]
        M[6:, 6:] = np.diag(self._mp)
        return M

    def forces(self, q: Vec, qd: Vec) -> np.ndarray:
        """f(q, q') without the actuator torques (velocity terms, gravity, friction)."""
        al, be, p = self._split(np.asarray(q, dtype=float))
        wa, wb, wp = self._split(np.asarray(qd, dtype=float))
        s = self._lc * np.sin(al - be)
        bp, bm = self.inertia.b_passive, self.inertia.b
        ra, rp = wb - wa, wb - wp[2]  # relative rates at A_j and at B_j
        f = np.empty(9)
        f[0:3] = -s * wb**2 - self._ga * np.cos(al) - bm * wa + bp * ra
        f[3:6] = s * wa**2 - self._gb * np.cos(be) - bp * ra - bp * rp
        f[6], f[7], f[8] = 0.0, -self._gp, bp * rp.sum()
        return f

    def accelerations_numpy(self, q: Vec, qd: Vec, tau: Vec) -> Vec:
        """numpy reference of :meth:`accelerations`."""
        qq, vv = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        f = self.forces(qq, vv)  # type: ignore[arg-type]
        f[:3] += tau
        G = self._jacobian(qq)
        Minv_GT = self._minv(qq, G.T)
        u = self._minv(qq, f)[:, 0]
        lam = np.linalg.solve(G @ Minv_GT, G @ u + self._gamma(qq, vv))
        return (u - Minv_GT @ lam).tolist()

    def _correction(self, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        G = self._jacobian(q)
        Minv_GT = self._minv(q, G.T)
        return Minv_GT @ np.linalg.solve(G @ Minv_GT, r)

    def project_numpy(self, q: Vec, qd: Vec, tol: float = 1e-13) -> tuple[Vec, Vec]:
        """numpy reference of :meth:`project`."""
        qq, vv = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        scale = K.scale_of(self.geometry)
        for _ in range(4):
            r = self.constraints(qq)  # type: ignore[arg-type]
            if np.abs(r).sum() <= tol * scale:
                break
            qq = qq - self._correction(qq, r)
        vv = vv - self._correction(qq, self._jacobian(qq) @ vv)
        return qq.tolist(), vv.tolist()

    def accelerations(self, q: Vec, qd: Vec, tau: Vec) -> Vec:
        """q'' of the index-1 DAE for actuator torques ``tau`` (numba kernel)."""
        f = _kernels.accelerations(
            self._p, np.asarray(q, dtype=float), np.asarray(qd, dtype=float), np.asarray(tau, dtype=float)
        )
        return f.tolist()

    def project(self, q: Vec, qd: Vec, tol: float = 1e-13) -> tuple[Vec, Vec]:
        """Coordinate projection onto the constraints and their tangent space (metric M)."""
        qq, vv = _kernels.project(self._p, np.asarray(q, dtype=float), np.asarray(qd, dtype=float), self._tol)
        return qq.tolist(), vv.tolist()

    def energy(self, q: Vec, qd: Vec) -> float:
        qq, vv = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        al, be, p = self._split(qq)
        pot = float(np.sum(self._ga * np.sin(al) + self._gb * np.sin(be)) + self._gp * p[1])
        return 0.5 * float(vv @ self._mass(qq) @ vv) + pot

    def computed_torque(self, q: Vec, qd: Vec, v: Vec, damping: float = 1e-3) -> Vec:
        """``M_r v + n_r`` in the actuated coordinates (``q' = S alpha'``, ``S = [I;
        -G_p^-1 G_a]``); ``G_p`` (passive block) is inverted with Tikhonov damping, so the
        law stays finite at a parallel singularity."""
        qq, vv = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        G = self._jacobian(qq)
        ga, gp = G[:, :3], G[:, 3:]
        mu = damping * K.scale_of(self.geometry) ** 2
        gp_inv = np.linalg.solve(gp.T @ gp + mu * mu * np.eye(6), gp.T)
        S = np.vstack([np.eye(3), -gp_inv @ ga])
        a0 = np.concatenate([np.zeros(3), -gp_inv @ self._gamma(qq, vv)])
        M = self._mass(qq)
        tau = S.T @ M @ S @ np.asarray(v, dtype=float) + S.T @ (M @ a0 - self.forces(qq, vv))  # type: ignore[arg-type]
        return tau.tolist()

    def assemble(
        self, theta: tuple[float, ...], mode: int, theta_dot: tuple[float, ...] = (0.0, 0.0, 0.0)
    ) -> ModelState:
        """The state at actuated joints ``theta`` in FK solution ``mode`` (0..5, as in
        :func:`kinematics.threerrr.forward`) with actuated rates ``theta_dot``."""
        al = np.asarray(theta, dtype=float)
        f = K.forward(self.geometry, al)
        if not 0 <= mode < f.real.shape[-1]:
            raise FieldError("start.assembly_mode", f"must be in [0, {f.real.shape[-1] - 1}]")
        if bool(f.degenerate) or not bool(f.real[mode]):
            raise FieldError("start.assembly_mode", "that FK solution is not real at these joints")
        if int(f.multiplicity[mode]) > 1:
            raise FieldError("start.joints", "on a parallel singularity (two assembly modes coincide)")
        pose = f.pose[mode].real
        aj = K.elbows(self.geometry, al)
        bj = K.platform_joints(self.geometry, pose)
        be = np.arctan2(bj[:, 1] - aj[:, 1], bj[:, 0] - aj[:, 0])
        q = np.concatenate([al, be, pose])
        G = self._jacobian(q)
        rates = np.asarray(theta_dot, dtype=float)
        passive = np.linalg.solve(G[:, 3:], -G[:, :3] @ rates)
        qq, vv = self.project(q.tolist(), np.concatenate([rates, passive]).tolist())
        return ModelState(q=tuple(qq), qd=tuple(vv))


def warm_up() -> float:
    """Compile (or load from numba's cache) the model's kernels; returns the seconds taken
    (the Docker build calls it, so the first 3RRR simulation does not wait for numba)."""
    import time

    t0 = time.perf_counter()
    g = (np.full(3, 0.2), np.full(3, 0.2), 0.1, 0.4, 0.2, 0.35)
    m = ThreeRRRModel(g, ThreeRRRInertia())
    q = np.random.default_rng(0).uniform(-1.0, 1.0, 9).tolist()
    m.accelerations(q, [0.1] * 9, [0.0, 0.0, 0.0])
    m.project(q, [0.1] * 9)
    m.det_j(q)
    return time.perf_counter() - t0
