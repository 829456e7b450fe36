"""numba kernels of the 3RRR model (:mod:`kinematics.dynamics.threerrr`): the index-1 DAE
accelerations and the M-orthogonal constraint correction, as plain loops over the same
arrays as the numpy reference methods of :class:`~kinematics.dynamics.threerrr.
ThreeRRRModel` (a test compares them). A numpy evaluation costs ~40 small-array calls; the
kernels make a simulation step ~50x cheaper.

``p`` packs the constants: a (3), b (3), o (3, 2) flattened, c (3, 2) flattened, la, lc, lb
(3 each), mp (3), ga, gb (3 each), gp, b_motor, b_passive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _jacobian(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    G = np.zeros((6, 9))
    cphi, sphi = math.cos(q[8]), math.sin(q[8])
    for j in range(3):
        a, b = p[j], p[3 + j]
        cx, cy = p[12 + 2 * j], p[13 + 2 * j]
        rx, ry = cphi * cx - sphi * cy, sphi * cx + cphi * cy
        G[2 * j, j] = -a * math.sin(q[j])
        G[2 * j + 1, j] = a * math.cos(q[j])
        G[2 * j, 3 + j] = -b * math.sin(q[3 + j])
        G[2 * j + 1, 3 + j] = b * math.cos(q[3 + j])
        G[2 * j, 6] = -1.0
        G[2 * j + 1, 7] = -1.0
        G[2 * j, 8] = ry
        G[2 * j + 1, 8] = -rx
    return G


@njit(cache=True)
def _minv(p: np.ndarray, q: np.ndarray, x: np.ndarray) -> np.ndarray:
    """M^-1 x for ``x (9, k)``."""
    out = np.empty_like(x)
    for j in range(3):
        la, lc, lb = p[18 + j], p[21 + j], p[24 + j]
        cx = lc * math.cos(q[j] - q[3 + j])
        det = la * lb - cx * cx
        for k in range(x.shape[1]):
            out[j, k] = (lb * x[j, k] - cx * x[3 + j, k]) / det
            out[3 + j, k] = (la * x[3 + j, k] - cx * x[j, k]) / det
    for i in range(3):
        for k in range(x.shape[1]):
            out[6 + i, k] = x[6 + i, k] / p[27 + i]
    return out


@njit(cache=True)
def _gamma(p: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    out = np.empty(6)
    cphi, sphi = math.cos(q[8]), math.sin(q[8])
    w2 = qd[8] * qd[8]
    for j in range(3):
        a, b = p[j], p[3 + j]
        cx, cy = p[12 + 2 * j], p[13 + 2 * j]
        rx, ry = cphi * cx - sphi * cy, sphi * cx + cphi * cy
        wa, wb = qd[j] * qd[j], qd[3 + j] * qd[3 + j]
        out[2 * j] = -a * wa * math.cos(q[j]) - b * wb * math.cos(q[3 + j]) + rx * w2
        out[2 * j + 1] = -a * wa * math.sin(q[j]) - b * wb * math.sin(q[3 + j]) + ry * w2
    return out


@njit(cache=True)
def forces(p: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    f = np.empty(9)
    bm, bp = p[37], p[38]
    rot = 0.0
    for j in range(3):
        s = p[21 + j] * math.sin(q[j] - q[3 + j])
        ra, rp = qd[3 + j] - qd[j], qd[3 + j] - qd[8]
        f[j] = -s * qd[3 + j] ** 2 - p[30 + j] * math.cos(q[j]) - bm * qd[j] + bp * ra
        f[3 + j] = s * qd[j] ** 2 - p[33 + j] * math.cos(q[3 + j]) - bp * ra - bp * rp
        rot += rp
    f[6], f[7], f[8] = 0.0, -p[36], bp * rot
    return f


@njit(cache=True)
def accelerations(p: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    f = forces(p, q, qd)
    for j in range(3):
        f[j] += tau[j]
    G = _jacobian(p, q)
    Y = _minv(p, q, G.T.copy())
    u = _minv(p, q, f.reshape(9, 1))[:, 0].copy()
    lam = np.linalg.solve(G @ Y, G @ u + _gamma(p, q, qd))
    return u - Y @ lam


@njit(cache=True)
def correction(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """M^-1 G^T (G M^-1 G^T)^-1 r."""
    G = _jacobian(p, q)
    Y = _minv(p, q, G.T.copy())
    return Y @ np.linalg.solve(G @ Y, r)


@njit(cache=True)
def constraints(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    out = np.empty(6)
    cphi, sphi = math.cos(q[8]), math.sin(q[8])
    for j in range(3):
        cx, cy = p[12 + 2 * j], p[13 + 2 * j]
        rx, ry = cphi * cx - sphi * cy, sphi * cx + cphi * cy
        out[2 * j] = p[6 + 2 * j] + p[j] * math.cos(q[j]) + p[3 + j] * math.cos(q[3 + j]) - q[6] - rx
        out[2 * j + 1] = p[7 + 2 * j] + p[j] * math.sin(q[j]) + p[3 + j] * math.sin(q[3 + j]) - q[7] - ry
    return out


@njit(cache=True)
def project(p: np.ndarray, q: np.ndarray, qd: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    q = q.copy()
    for _ in range(4):
        r = constraints(p, q)
        if np.abs(r).sum() <= tol:
            break
        q = q - correction(p, q, r)
    G = _jacobian(p, q)
    return q, qd - correction(p, q, G @ qd)


@njit(cache=True)
def det_j(p: np.ndarray, q: np.ndarray) -> float:
    """det of the pose Jacobian, rows (u_j, cross(R(phi) c_j, u_j)) with u_j = B_j - A_j
    (as :func:`kinematics.threerpr.pose_jacobian`)."""
    m = np.empty((3, 3))
    cphi, sphi = math.cos(q[8]), math.sin(q[8])
    for j in range(3):
        cx, cy = p[12 + 2 * j], p[13 + 2 * j]
        rx, ry = cphi * cx - sphi * cy, sphi * cx + cphi * cy
        ux, uy = p[3 + j] * math.cos(q[3 + j]), p[3 + j] * math.sin(q[3 + j])
        m[j, 0], m[j, 1], m[j, 2] = ux, uy, rx * uy - ry * ux
    return (
        m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
        - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
    )
