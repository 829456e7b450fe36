"""ZXZ Euler angles of the foot orientation (thesis 5.5.2), and postures at a pose."""

from __future__ import annotations

import numpy as np

from kinematics.hyrecro.common import (
    Geometry,
)
from kinematics.hyrecro.ik import Inverse, inverse, solve_intermediate, y1_range


def euler_zxz_matrix(angles: np.ndarray) -> np.ndarray:
    """Rotation ``(*batch, 3, 3)`` of Z1 X2 Z3 Euler angles ``(*batch, 3)`` (thesis 5.5.2):
    R = Rz(a) Rx(b) Rz(c) (intrinsic: about Z, then the new X, then the new Z)."""
    a, b, c = angles[..., 0], angles[..., 1], angles[..., 2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.stack(
        [
            ca * cc - sa * cb * sc,
            -ca * sc - sa * cb * cc,
            sa * sb,
            sa * cc + ca * cb * sc,
            -sa * sc + ca * cb * cc,
            -ca * sb,
            sb * sc,
            sb * cc,
            cb,
        ],
        axis=-1,
    ).reshape(*a.shape, 3, 3)


def euler_zxz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Z1 X2 Z3 angles ``(*batch, 3)`` of rotations ``(*batch, 3, 3)``, b in [0, pi]; at the
    gimbal lock (b = 0 or pi) c = 0 and a carries the whole rotation about Z."""
    b = np.arccos(np.clip(R[..., 2, 2], -1, 1))
    lock = np.hypot(R[..., 0, 2], R[..., 1, 2]) <= 1e-12
    a = np.where(lock, np.arctan2(R[..., 1, 0], R[..., 0, 0]), np.arctan2(R[..., 0, 2], -R[..., 1, 2]))
    c = np.where(lock, 0.0, np.arctan2(R[..., 2, 0], R[..., 2, 1]))
    return np.stack([a, b, c], axis=-1)


def posture_at(
    g: Geometry, T: np.ndarray, points: np.ndarray, sigma1: float, sigma2: float, where: float = 0.0
) -> Inverse:
    """Complete postures for R_f points ``(k, 2)`` (phi1B, yB) or ``(k, 3)`` (phi1B, phi2B,
    yB): y_1A, y_1B at ``lo + where (hi - lo)`` of their ranges (5.73)-(5.77); ``where = 0``
    is the simulator's choice of the minimum allowed values (5.5.2)."""
    pts = np.asarray(points, dtype=float)
    phi2 = pts[:, 1] if pts.shape[-1] == 3 else None
    Tb = np.broadcast_to(T, (pts.shape[0], 4, 4))
    it = solve_intermediate(g, Tb, pts[:, 0], pts[:, -1], sigma1, sigma2, phi2)
    loA, hiA = y1_range(g, np.real(it.phi1A), np.real(it.phi2A), np.real(it.yA))
    loB, hiB = y1_range(g, np.real(it.phi1B), np.real(it.phi2B), np.real(it.yB))
    return inverse(
        g,
        Tb,
        pts[:, 0],
        pts[:, -1],
        loA + where * (hiA - loA),
        loB + where * (hiB - loB),
        sigma1,
        sigma2,
        phi2,
    )
