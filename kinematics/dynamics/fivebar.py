"""Rigid-body model of the planar 5R (thesis 4.4.7, fig. 4.14) as a constrained system.

Coordinates ``q = (theta1, theta2, phi1, phi2)``: the actuated angles of the proximal links
(as in :mod:`kinematics.fivebar`) and the absolute angles (rad, from +x) of the distal links
B1 -> P and B2 -> P. The loop closure B1 + l2 e(phi1) = B2 + l3 e(phi2) gives two
constraints ``Phi(q) = 0`` with Jacobian ``G = dPhi/dq`` (2 x 4); the motion obeys the
index-1 DAE

    M(q) q'' + G(q)^T lambda = f(q, q', tau),      G(q) q'' = -G'(q, q') q',

solved for ``q''`` and ``lambda`` through the 2 x 2 system ``G M^-1 G^T lambda = G M^-1 f +
G' q'``. ``G`` keeps full rank at the parallel singularities of the 5R (P, B1, B2 aligned:
only its passive 2 x 2 block degenerates), so the configuration space is a smooth surface
there: the model carries its momentum through the singularity, and the fold of that surface
over the joint plane turns a crossing into a reflection of ``(theta1, theta2)`` at the
singularity locus with a change of assembly mode (thesis 4.4.7 and its ref. [195]).

Bodies: each link is a rigid bar with its centre of mass at its middle, mass ``m_i`` and
centroidal inertia ``J_i`` (default the uniform rod's ``m_i l_i^2 / 12``); a point mass
``mP`` sits at P. ``M`` is block diagonal in ``(theta1, phi1)`` and ``(theta2, phi2)``.
Gravity ``g`` acts along -y of the robot's plane (a 5R mounted vertically; 0: horizontal).
Viscous friction ``b`` at the actuated joints and ``b_passive`` at the three passive joints
(on their relative angular velocities).

The assembly-mode label is the sign of ``det J = cross(P - B1, P - B2) = l2 l3 sin(phi2 -
phi1)`` (the pose-Jacobian determinant of :func:`kinematics.fivebar.det_parallel`): mode 0
(P to the left of B1 -> B2, as in :func:`kinematics.fivebar.forward`) where it is positive.

Everything is scalar ``float`` arithmetic on 4-vectors (lists): one simulation step calls
these functions a few times, and numpy's per-call overhead would dominate such tiny systems.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kinematics import FieldError, check_positive
from kinematics import fivebar as K
from kinematics.dynamics._fields import inertia_field, inertia_info

Vec = list[float]


@dataclass(frozen=True)
class FiveBarInertia:
    """Masses, inertias, gravity and friction of a 5R (lengths in the geometry's units u,
    masses in kg, times in s).

    ``J1..J4`` ``None`` means the uniform rod about its centre, ``m l^2 / 12``.
    """

    m1: float = inertia_field(1.0, "kg", "mass of the proximal link A1-B1")
    m2: float = inertia_field(1.0, "kg", "mass of the distal link B1-P")
    m3: float = inertia_field(1.0, "kg", "mass of the distal link B2-P")
    m4: float = inertia_field(1.0, "kg", "mass of the proximal link A2-B2")
    mP: float = inertia_field(0.0, "kg", "point mass (tool) at P")
    J1: float | None = inertia_field(None, "kg u^2", "centroidal inertia of A1-B1 (None: m1 l1^2/12)")
    J2: float | None = inertia_field(None, "kg u^2", "centroidal inertia of B1-P (None: m2 l2^2/12)")
    J3: float | None = inertia_field(None, "kg u^2", "centroidal inertia of B2-P (None: m3 l3^2/12)")
    J4: float | None = inertia_field(None, "kg u^2", "centroidal inertia of A2-B2 (None: m4 l4^2/12)")
    g: float = inertia_field(0.0, "u/s^2", "gravity along -y of the robot plane (0: off)")
    b: float = inertia_field(0.0, "kg u^2/s", "viscous friction at the actuated joints")
    b_passive: float = inertia_field(0.0, "kg u^2/s", "viscous friction at B1, B2 and P")

    def __post_init__(self) -> None:
        for name in ("m1", "m2", "m3", "m4"):
            check_positive(getattr(self, name), f"inertia.{name}")
        for name in ("mP", "g", "b", "b_passive"):
            check_positive(getattr(self, name), f"inertia.{name}", allow_zero=True)
        for name in ("J1", "J2", "J3", "J4"):
            if getattr(self, name) is not None:
                check_positive(getattr(self, name), f"inertia.{name}", allow_zero=True)

    @staticmethod
    def field_info() -> dict[str, dict[str, str]]:
        """Unit and meaning of every field (for the API and the lab)."""
        return inertia_info(FiveBarInertia)


@dataclass(frozen=True)
class ModelState:
    """A state of a model: its coordinates ``q`` (5R: theta1, theta2, phi1, phi2) and their
    time derivatives."""

    q: tuple[float, ...]
    qd: tuple[float, ...]


class FiveBarModel:
    """The constrained dynamics of one 5R design (geometry ``g = (l1, l2, l3, l4, d)`` of
    :mod:`kinematics.fivebar`) with the given inertia; immutable after construction."""

    n_actuated = 2

    def __init__(self, g: K.Geometry, inertia: FiveBarInertia) -> None:
        l1, l2, l3, l4, d = g
        self.geometry = g
        self.inertia = inertia
        i = inertia
        j1 = i.m1 * l1**2 / 12 if i.J1 is None else i.J1
        j2 = i.m2 * l2**2 / 12 if i.J2 is None else i.J2
        j3 = i.m3 * l3**2 / 12 if i.J3 is None else i.J3
        j4 = i.m4 * l4**2 / 12 if i.J4 is None else i.J4
        # leg 1 block in (theta1, phi1): [[a1, c1 cos(theta1 - phi1)], [., b1]]
        self._a1 = j1 + i.m1 * l1**2 / 4 + (i.m2 + i.mP) * l1**2
        self._c1 = (i.m2 / 2 + i.mP) * l1 * l2
        self._b1 = j2 + i.m2 * l2**2 / 4 + i.mP * l2**2
        # leg 2 block in (theta2, phi2)
        self._a2 = j4 + i.m4 * l4**2 / 4 + i.m3 * l4**2
        self._c2 = i.m3 * l3 * l4 / 2
        self._b2 = j3 + i.m3 * l3**2 / 4
        # gravity: V = ga1 sin theta1 + gp1 sin phi1 + ga2 sin theta2 + gp2 sin phi2
        self._ga1 = i.g * (i.m1 / 2 + i.m2 + i.mP) * l1
        self._gp1 = i.g * (i.m2 / 2 + i.mP) * l2
        self._ga2 = i.g * (i.m4 / 2 + i.m3) * l4
        self._gp2 = i.g * i.m3 / 2 * l3
        self._l = (l1, l2, l3, l4, d)

    # -- kinematics on the full coordinates --------------------------------------------

    def constraints(self, q: Vec) -> tuple[float, float]:
        """Phi(q): the loop-closure residual B1 + l2 e(phi1) - B2 - l3 e(phi2)."""
        l1, l2, l3, l4, d = self._l
        t1, t2, p1, p2 = q
        return (
            l1 * math.cos(t1) + l2 * math.cos(p1) - d - l4 * math.cos(t2) - l3 * math.cos(p2),
            l1 * math.sin(t1) + l2 * math.sin(p1) - l4 * math.sin(t2) - l3 * math.sin(p2),
        )

    def _jacobian(self, q: Vec) -> tuple[Vec, Vec]:
        l1, l2, l3, l4, _ = self._l
        t1, t2, p1, p2 = q
        gx = [-l1 * math.sin(t1), l4 * math.sin(t2), -l2 * math.sin(p1), l3 * math.sin(p2)]
        gy = [l1 * math.cos(t1), -l4 * math.cos(t2), l2 * math.cos(p1), -l3 * math.cos(p2)]
        return gx, gy

    def pose(self, q: Vec) -> tuple[float, float]:
        """P = B1 + l2 e(phi1)."""
        l1, l2, _, _, _ = self._l
        return l1 * math.cos(q[0]) + l2 * math.cos(q[2]), l1 * math.sin(q[0]) + l2 * math.sin(q[2])

    def det_j(self, q: Vec) -> float:
        """cross(P - B1, P - B2) = l2 l3 sin(phi2 - phi1): zero at a parallel singularity."""
        return self._l[1] * self._l[2] * math.sin(q[3] - q[2])

    def mode(self, q: Vec) -> int:
        """Assembly mode label: 0 where det J > 0 (P left of B1 -> B2), else 1."""
        return 0 if self.det_j(q) > 0 else 1

    # -- dynamics ----------------------------------------------------------------------

    def _mass_inverse(self, q: Vec) -> tuple[float, float, float, float, float, float]:
        """The two 2 x 2 blocks of M^-1: (i11, i1x, i1p) for leg 1, (i22, i2x, i2p)."""
        m1x = self._c1 * math.cos(q[0] - q[2])
        m2x = self._c2 * math.cos(q[1] - q[3])
        det1 = self._a1 * self._b1 - m1x * m1x
        det2 = self._a2 * self._b2 - m2x * m2x
        return self._b1 / det1, -m1x / det1, self._a1 / det1, self._b2 / det2, -m2x / det2, self._a2 / det2

    @staticmethod
    def _apply(minv: tuple[float, ...], v: Vec) -> Vec:
        i11, i1x, i1p, i22, i2x, i2p = minv
        return [
            i11 * v[0] + i1x * v[2],
            i22 * v[1] + i2x * v[3],
            i1x * v[0] + i1p * v[2],
            i2x * v[1] + i2p * v[3],
        ]

    def forces(self, q: Vec, qd: Vec) -> Vec:
        """f(q, q') without the actuator torques: minus the velocity-quadratic and gravity
        terms, plus the viscous friction, in the coordinates ``q``."""
        t1, t2, p1, p2 = q
        w1, w2, v1, v2 = qd
        s1 = self._c1 * math.sin(t1 - p1)
        s2 = self._c2 * math.sin(t2 - p2)
        b, bp = self.inertia.b, self.inertia.b_passive
        r1, r2, rp = v1 - w1, v2 - w2, v1 - v2  # relative rates at B1, B2 and P
        return [
            -s1 * v1 * v1 - self._ga1 * math.cos(t1) - b * w1 + bp * r1,
            -s2 * v2 * v2 - self._ga2 * math.cos(t2) - b * w2 + bp * r2,
            s1 * w1 * w1 - self._gp1 * math.cos(p1) - bp * (r1 + rp),
            s2 * w2 * w2 - self._gp2 * math.cos(p2) - bp * (r2 - rp),
        ]

    def _gamma(self, q: Vec, qd: Vec) -> tuple[float, float]:
        """G'(q, q') q': the velocity part of the constraint acceleration."""
        l1, l2, l3, l4, _ = self._l
        t1, t2, p1, p2 = q
        w1, w2, v1, v2 = qd
        a, b, c, e = l1 * w1 * w1, l4 * w2 * w2, l2 * v1 * v1, l3 * v2 * v2
        return (
            -a * math.cos(t1) + b * math.cos(t2) - c * math.cos(p1) + e * math.cos(p2),
            -a * math.sin(t1) + b * math.sin(t2) - c * math.sin(p1) + e * math.sin(p2),
        )

    def _metric(self, q: Vec) -> tuple[Vec, Vec, Vec, Vec, float, float, float]:
        """G's rows gx, gy, the columns yx, yy of M^-1 G^T and G M^-1 G^T = [[axx, axy],
        [axy, ayy]] (dot products unrolled: this runs four times per step)."""
        minv = self._mass_inverse(q)
        gx, gy = self._jacobian(q)
        yx, yy = self._apply(minv, gx), self._apply(minv, gy)
        axx = gx[0] * yx[0] + gx[1] * yx[1] + gx[2] * yx[2] + gx[3] * yx[3]
        axy = gx[0] * yy[0] + gx[1] * yy[1] + gx[2] * yy[2] + gx[3] * yy[3]
        ayy = gy[0] * yy[0] + gy[1] * yy[1] + gy[2] * yy[2] + gy[3] * yy[3]
        return gx, gy, yx, yy, axx, axy, ayy

    def accelerations(self, q: Vec, qd: Vec, tau: Vec) -> Vec:
        """q'' of the index-1 DAE for actuator torques ``tau = (tau1, tau2)``."""
        f = self.forces(q, qd)
        f[0] += tau[0]
        f[1] += tau[1]
        gx, gy, yx, yy, axx, axy, ayy = self._metric(q)
        u = self._apply(self._mass_inverse(q), f)
        cx, cy = self._gamma(q, qd)
        rx = gx[0] * u[0] + gx[1] * u[1] + gx[2] * u[2] + gx[3] * u[3] + cx
        ry = gy[0] * u[0] + gy[1] * u[1] + gy[2] * u[2] + gy[3] * u[3] + cy
        det = axx * ayy - axy * axy
        lx = (ayy * rx - axy * ry) / det
        ly = (axx * ry - axy * rx) / det
        return [u[k] - yx[k] * lx - yy[k] * ly for k in range(4)]

    def _correction(self, q: Vec, r: tuple[float, float]) -> Vec:
        """M^-1 G^T (G M^-1 G^T)^-1 r: the M-orthogonal correction removing residual ``r``."""
        _, _, yx, yy, axx, axy, ayy = self._metric(q)
        det = axx * ayy - axy * axy
        lx = (ayy * r[0] - axy * r[1]) / det
        ly = (axx * r[1] - axy * r[0]) / det
        return [yx[k] * lx + yy[k] * ly for k in range(4)]

    def project(self, q: Vec, qd: Vec, tol: float = 1e-13) -> tuple[Vec, Vec]:
        """Coordinate projection onto Phi = 0 (Newton steps in the metric M) and of the
        velocity onto G q' = 0 (the M-orthogonal projection: it never adds kinetic energy)."""
        scale = max(self._l)
        for _ in range(4):
            r = self.constraints(q)
            if abs(r[0]) + abs(r[1]) <= tol * scale:
                break
            c = self._correction(q, r)
            q = [q[k] - c[k] for k in range(4)]
        gx, gy = self._jacobian(q)
        rv = (
            gx[0] * qd[0] + gx[1] * qd[1] + gx[2] * qd[2] + gx[3] * qd[3],
            gy[0] * qd[0] + gy[1] * qd[1] + gy[2] * qd[2] + gy[3] * qd[3],
        )
        c = self._correction(q, rv)
        return q, [qd[k] - c[k] for k in range(4)]

    def energy(self, q: Vec, qd: Vec) -> float:
        """Kinetic plus gravitational energy T + V."""
        t1, t2, p1, p2 = q
        w1, w2, v1, v2 = qd
        m1x = self._c1 * math.cos(t1 - p1)
        m2x = self._c2 * math.cos(t2 - p2)
        kin = 0.5 * (
            self._a1 * w1 * w1
            + 2 * m1x * w1 * v1
            + self._b1 * v1 * v1
            + self._a2 * w2 * w2
            + 2 * m2x * w2 * v2
            + self._b2 * v2 * v2
        )
        pot = (
            self._ga1 * math.sin(t1)
            + self._gp1 * math.sin(p1)
            + self._ga2 * math.sin(t2)
            + self._gp2 * math.sin(p2)
        )
        return kin + pot

    # -- reduced (actuated-coordinate) model, for computed torque ------------------------

    def reduced(
        self, q: Vec, qd: Vec, damping: float = 1e-3
    ) -> tuple[tuple[float, float, float], tuple[float, float]]:
        """The dynamics in the actuated coordinates, ``tau = M_r theta'' + n_r``:
        ``M_r = S^T M S`` (symmetric, returned as (m11, m12, m22)) and ``n_r = S^T (M a0 -
        f)``, with ``q' = S theta'`` (``S = [I; -G_phi^-1 G_theta]``) and ``a0`` the
        acceleration at ``theta'' = 0``. ``G_phi`` is singular at a parallel singularity
        (``det G_phi = -det J``): its inverse is damped there (``1/det`` becomes ``det /
        (det^2 + (damping l2 l3)^2)``), so ``M_r`` grows large but stays finite."""
        _, l2, l3, _, _ = self._l
        gx, gy = self._jacobian(q)
        dg = gx[2] * gy[3] - gx[3] * gy[2]
        mu = damping * l2 * l3
        inv = dg / (dg * dg + mu * mu)

        # G_phi^-1 = inv * [[gy3, -gx3], [-gy2, gx2]]
        def solve_phi(bx: float, by: float) -> tuple[float, float]:
            return inv * (gy[3] * bx - gx[3] * by), inv * (-gy[2] * bx + gx[2] * by)

        k1 = solve_phi(-gx[0], -gy[0])  # d phi / d theta1
        k2 = solve_phi(-gx[1], -gy[1])  # d phi / d theta2
        s_cols = ([1.0, 0.0, k1[0], k1[1]], [0.0, 1.0, k2[0], k2[1]])
        m1x = self._c1 * math.cos(q[0] - q[2])
        m2x = self._c2 * math.cos(q[1] - q[3])

        def mass(v: Vec) -> Vec:
            return [
                self._a1 * v[0] + m1x * v[2],
                self._a2 * v[1] + m2x * v[3],
                m1x * v[0] + self._b1 * v[2],
                m2x * v[1] + self._b2 * v[3],
            ]

        ms = [mass(c) for c in s_cols]
        mr = [[sum(a * b for a, b in zip(s_cols[i], ms[j], strict=True)) for j in range(2)] for i in range(2)]
        cx, cy = self._gamma(q, qd)
        a0 = solve_phi(-cx, -cy)
        ma0 = mass([0.0, 0.0, a0[0], a0[1]])
        f = self.forces(q, qd)
        w = [ma0[k] - f[k] for k in range(4)]
        nr = tuple(sum(a * b for a, b in zip(s_cols[i], w, strict=True)) for i in range(2))
        return (mr[0][0], mr[0][1], mr[1][1]), (nr[0], nr[1])

    def computed_torque(self, q: Vec, qd: Vec, v: Vec) -> Vec:
        """``M_r v + n_r``: the torque giving the actuated joints the acceleration ``v``."""
        (m11, m12, m22), nr = self.reduced(q, qd)
        return [m11 * v[0] + m12 * v[1] + nr[0], m12 * v[0] + m22 * v[1] + nr[1]]

    # -- initial states ----------------------------------------------------------------

    def assemble(
        self, theta: tuple[float, ...], mode: int, theta_dot: tuple[float, ...] = (0.0, 0.0)
    ) -> ModelState:
        """The state at actuated joints ``theta`` in assembly mode ``mode`` (0 or 1, as in
        :func:`kinematics.fivebar.forward`) with actuated rates ``theta_dot``.

        Raises FieldError (``start.joints``) where the robot cannot be assembled or sits on
        a parallel singularity, where the passive rates are undetermined."""
        import numpy as np

        if mode not in (0, 1):
            raise FieldError("start.assembly_mode", "must be 0 or 1 (the 5R has two assembly modes)")
        q = np.array(theta, dtype=float)
        f = K.forward(self.geometry, q)
        if bool(f.degenerate) or not bool(f.real[mode]):
            raise FieldError("start.joints", "the robot cannot be assembled at these joints")
        if int(f.multiplicity[mode]) > 1:
            raise FieldError("start.joints", "on a parallel singularity (both assembly modes coincide)")
        p = f.pose[mode].real
        b1, b2 = K.elbows(self.geometry, q)
        phi1 = math.atan2(p[1] - b1[1], p[0] - b1[0])
        phi2 = math.atan2(p[1] - b2[1], p[0] - b2[0])
        qq = [float(theta[0]), float(theta[1]), phi1, phi2]
        gx, gy = self._jacobian(qq)
        dg = gx[2] * gy[3] - gx[3] * gy[2]
        bx = -(gx[0] * theta_dot[0] + gx[1] * theta_dot[1])
        by = -(gy[0] * theta_dot[0] + gy[1] * theta_dot[1])
        v1 = (gy[3] * bx - gx[3] * by) / dg
        v2 = (-gy[2] * bx + gx[2] * by) / dg
        qd = [float(theta_dot[0]), float(theta_dot[1]), v1, v2]
        qq, qd = self.project(qq, qd)
        return ModelState(q=(qq[0], qq[1], qq[2], qq[3]), qd=(qd[0], qd[1], qd[2], qd[3]))
