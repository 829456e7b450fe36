"""Rigid-body model of the Delta robot (thesis 4.3.1, fig. 4.3e) as a constrained system,
integrated by :mod:`kinematics.dynamics.simulate`.

The usual lumped-mass model of the Delta: each forearm parallelogram (mass ``m_forearm``) is
split into two halves, one at the elbow E_i and one at the platform; the arms are bars
turning about their hinges (mass ``m_arm``, centre of mass at the middle); the platform is a
point mass ``m_platform`` at P (it only translates). Coordinates ``q = (theta1..3, x, y, z)``
with the three constraints ``|P - C_i(theta_i)|^2 - lb^2 = 0`` of :mod:`kinematics.delta`
(``C_i = E_i - r u_i``). The mass matrix is constant and diagonal; the index-1 DAE is
solved through the 3 x 3 system ``G M^-1 G^T`` (Cramer's rule, plain floats). ``G`` keeps
full rank at a parallel singularity (only its 3 x 3 pose block, ``J_pose``, degenerates), so
the model carries its momentum through it. Gravity along -z; viscous friction ``b`` at the
motors (the lumped model has no passive joint rates).

The assembly-mode label is the sign of det J_pose (:func:`kinematics.delta.det_jpose`),
0 where it is positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinematics import FieldError, check_positive
from kinematics import delta as K
from kinematics.dynamics._fields import inertia_field, inertia_info
from kinematics.dynamics.fivebar import ModelState

Vec = list[float]
_U = [(float(K.U[i, 0]), float(K.U[i, 1])) for i in range(3)]


@dataclass(frozen=True)
class DeltaInertia:
    """Masses, gravity and friction of a Delta (lengths in m, masses in kg, times in s)."""

    m_arm: float = inertia_field(0.2, "kg", "mass of each arm (bar hinged on the base)")
    m_forearm: float = inertia_field(
        0.1, "kg", "mass of each forearm parallelogram (half at the elbow, half at P)"
    )
    m_platform: float = inertia_field(0.3, "kg", "mass of the platform")
    g: float = inertia_field(0.0, "m/s^2", "gravity along -z (0: off)")
    b: float = inertia_field(0.0, "N m s", "viscous friction at the actuated joints")

    def __post_init__(self) -> None:
        for name in ("m_arm", "m_platform"):
            check_positive(getattr(self, name), f"inertia.{name}")
        for name in ("m_forearm", "g", "b"):
            check_positive(getattr(self, name), f"inertia.{name}", allow_zero=True)

    @staticmethod
    def field_info() -> dict[str, dict[str, str]]:
        return inertia_info(DeltaInertia)


def _det3(m: list[list[float]]) -> float:
    return (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )


def _solve3(m: list[list[float]], r: list[float]) -> list[float]:
    """Cramer's rule for a 3 x 3 system."""
    (a, b, c), (d, e, f), (g, h, i) = m
    ei_fh, fg_di, dh_eg = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * ei_fh + b * fg_di + c * dh_eg
    x = r[0] * ei_fh + b * (f * r[2] - r[1] * i) + c * (r[1] * h - e * r[2])
    y = a * (r[1] * i - f * r[2]) + r[0] * fg_di + c * (d * r[2] - r[1] * g)
    z = a * (e * r[2] - r[1] * h) + b * (r[1] * g - d * r[2]) + r[0] * dh_eg
    return [x / det, y / det, z / det]


class DeltaModel:
    """The constrained dynamics of one Delta design (``g = (R, r, la, lb)``)."""

    n_actuated = 3

    def __init__(self, g: K.Geometry, inertia: DeltaInertia) -> None:
        self.geometry = g
        self.inertia = inertia
        R, r, la, lb = g
        i = inertia
        self._R, self._r, self._la, self._lb = R, r, la, lb
        ia = i.m_arm * la**2 / 3 + 0.5 * i.m_forearm * la**2
        mp = i.m_platform + 1.5 * i.m_forearm
        self._m = [ia, ia, ia, mp, mp, mp]
        self._g_arm = i.g * (i.m_arm / 2 + 0.5 * i.m_forearm) * la
        self._g_p = i.g * mp

    def _legs(self, q: Vec) -> tuple[list[list[float]], list[list[float]], list[list[float]]]:
        """Per arm: d_i = P - C_i, C_i' = dC_i/dtheta_i and C_i''."""
        R, r, la = self._R, self._r, self._la
        d, c1, c2 = [], [], []
        for k in range(3):
            ux, uy = _U[k]
            ct, st = math.cos(q[k]), math.sin(q[k])
            rad = R + la * ct - r
            d.append([q[3] - rad * ux, q[4] - rad * uy, q[5] + la * st])
            c1.append([-la * st * ux, -la * st * uy, -la * ct])
            c2.append([-la * ct * ux, -la * ct * uy, la * st])
        return d, c1, c2

    def constraints(self, q: Vec) -> list[float]:
        d, _, _ = self._legs(q)
        return [sum(v * v for v in di) - self._lb**2 for di in d]

    def _jacobian(self, q: Vec) -> list[list[float]]:
        d, c1, _ = self._legs(q)
        G = []
        for k in range(3):
            row = [0.0] * 6
            row[k] = -2 * sum(a * b for a, b in zip(d[k], c1[k], strict=True))
            row[3], row[4], row[5] = 2 * d[k][0], 2 * d[k][1], 2 * d[k][2]
            G.append(row)
        return G

    def _gamma(self, q: Vec, qd: Vec) -> list[float]:
        d, c1, c2 = self._legs(q)
        out = []
        for k in range(3):
            w = qd[k]
            dd = [qd[3 + j] - c1[k][j] * w for j in range(3)]
            out.append(
                2 * sum(v * v for v in dd) - 2 * w * w * sum(a * b for a, b in zip(d[k], c2[k], strict=True))
            )
        return out

    def pose(self, q: Vec) -> tuple[float, ...]:
        return float(q[3]), float(q[4]), float(q[5])

    def det_j(self, q: Vec) -> float:
        """det J_pose = 8 det[P - C_i] (:func:`kinematics.delta.det_jpose`)."""
        d, _, _ = self._legs(q)
        return 8 * _det3(d)

    def mode(self, q: Vec) -> int:
        return 0 if self.det_j(q) > 0 else 1

    def forces(self, q: Vec, qd: Vec) -> list[float]:
        b = self.inertia.b
        f = [self._g_arm * math.cos(q[k]) - b * qd[k] for k in range(3)]
        return [*f, 0.0, 0.0, -self._g_p]

    def _multipliers(self, G: list[list[float]], rhs: list[float]) -> list[float]:
        """(G M^-1 G^T)^-1 rhs; row i of G has only its theta_i entry and the three P
        entries, and M is diagonal, so G M^-1 G^T is built in closed form."""
        ia, mp = self._m[0], self._m[3]
        A = [
            [
                (G[i][i] ** 2 / ia if i == j else 0.0)
                + (G[i][3] * G[j][3] + G[i][4] * G[j][4] + G[i][5] * G[j][5]) / mp
                for j in range(3)
            ]
            for i in range(3)
        ]
        return _solve3(A, rhs)

    def _minv_gt(self, G: list[list[float]], lam: list[float]) -> list[float]:
        """M^-1 G^T lam."""
        ia, mp = self._m[0], self._m[3]
        out = [G[k][k] * lam[k] / ia for k in range(3)]
        return out + [(G[0][j] * lam[0] + G[1][j] * lam[1] + G[2][j] * lam[2]) / mp for j in (3, 4, 5)]

    def accelerations(self, q: Vec, qd: Vec, tau: Vec) -> Vec:
        f = self.forces(q, qd)
        for k in range(3):
            f[k] += tau[k]
        u = [f[k] / self._m[k] for k in range(6)]
        G = self._jacobian(q)
        cg = self._gamma(q, qd)
        rhs = [G[i][i] * u[i] + G[i][3] * u[3] + G[i][4] * u[4] + G[i][5] * u[5] + cg[i] for i in range(3)]
        c = self._minv_gt(G, self._multipliers(G, rhs))
        return [u[k] - c[k] for k in range(6)]

    def _correction(self, q: Vec, r: list[float]) -> list[float]:
        G = self._jacobian(q)
        return self._minv_gt(G, self._multipliers(G, r))

    def project(self, q: Vec, qd: Vec, tol: float = 1e-13) -> tuple[Vec, Vec]:
        scale = self._lb**2
        for _ in range(4):
            r = self.constraints(q)
            if sum(abs(v) for v in r) <= tol * scale:
                break
            c = self._correction(q, r)
            q = [q[k] - c[k] for k in range(6)]
        G = self._jacobian(q)
        c = self._correction(q, [sum(G[i][k] * qd[k] for k in range(6)) for i in range(3)])
        return q, [qd[k] - c[k] for k in range(6)]

    def energy(self, q: Vec, qd: Vec) -> float:
        kin = 0.5 * sum(self._m[k] * qd[k] * qd[k] for k in range(6))
        pot = -self._g_arm * sum(math.sin(q[k]) for k in range(3)) + self._g_p * q[5]
        return kin + pot

    def computed_torque(self, q: Vec, qd: Vec, v: Vec, damping: float = 1e-3) -> Vec:
        """``M_r v + n_r`` in the actuated coordinates, the pose block of ``G`` inverted with
        Tikhonov damping (finite at a parallel singularity)."""
        G = np.array(self._jacobian(q))
        gq, gp = G[:, :3], G[:, 3:]
        mu = damping * (4 * self._lb**2)
        gp_inv = np.linalg.solve(gp.T @ gp + mu * mu * np.eye(3), gp.T)
        S = np.vstack([np.eye(3), -gp_inv @ gq])
        a0 = np.concatenate([np.zeros(3), -gp_inv @ np.array(self._gamma(q, qd))])
        M = np.diag(self._m)
        f = np.array(self.forces(q, qd))
        tau = S.T @ M @ S @ np.asarray(v, dtype=float) + S.T @ (M @ a0 - f)
        return tau.tolist()

    def assemble(
        self, theta: tuple[float, ...], mode: int, theta_dot: tuple[float, ...] = (0.0, 0.0, 0.0)
    ) -> ModelState:
        """The state at joints ``theta`` in FK solution ``mode`` (0: the lower one, as in
        :func:`kinematics.delta.forward`) with actuated rates ``theta_dot``."""
        if mode not in (0, 1):
            raise FieldError("start.assembly_mode", "must be 0 or 1 (the Delta has two assembly modes)")
        f = K.forward(self.geometry, np.asarray(theta, dtype=float))
        if not bool(f.real[mode]) or int(f.multiplicity[mode]) != 1:
            raise FieldError("start.joints", "the robot cannot be assembled here, or sits on a singularity")
        q = [float(v) for v in theta] + [float(v) for v in f.pose[mode].real]
        G = np.array(self._jacobian(q))
        rates = np.asarray(theta_dot, dtype=float)
        p_dot = np.linalg.solve(G[:, 3:], -G[:, :3] @ rates)
        qq, vv = self.project(q, [*rates.tolist(), *p_dot.tolist()])
        return ModelState(q=tuple(qq), qd=tuple(vv))
