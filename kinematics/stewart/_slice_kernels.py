"""Compiled joint-space singularity slice of the Stewart platform (numba, releases the GIL).

The same computation as the reference in :mod:`kinematics.stewart._slices` (a test compares
them), for real poses ``x (6,)`` = (x, y, z, alpha, beta, gamma) with R = Rx Ry Rz (7.9):

- :func:`slice_system`: G(x) = [rho_m(x) - rho0_m for the four fixed legs m, det J(x)] and
  its 5 x 6 Jacobian, the leg rows analytic (d rho / d pose), the det row by central
  differences of the twist Jacobian's determinant (zero at parallel singularities);
- :func:`trace`: pseudo-arclength continuation of the curve G = 0 from a point on it, in
  both directions, until it closes, leaves the joint box or uses ``max_points``.

A slider move of the Stewart lab tab re-traces this slice (about 2,400 continuation steps);
in Python that held the GIL for 1.1-1.5 s per slice and stalled the other tabs of its
process. Compiled with ``nogil=True`` it runs beside them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: central-difference step of the det row (as the reference)
DET_STEP = 1e-6


@njit(cache=True, nogil=True)
def _legs(
    a: np.ndarray, b: np.ndarray, x: np.ndarray, rho: np.ndarray, n: np.ndarray, rb: np.ndarray
) -> np.ndarray:
    """Leg lengths ``rho (6,)``, unit leg vectors ``n (6, 3)`` and rotated platform points
    ``rb (6, 3)`` = R b_j at pose ``x``, filled in place; returns R (eq. 7.9)."""
    ca, sa = np.cos(x[3]), np.sin(x[3])
    cb, sb = np.cos(x[4]), np.sin(x[4])
    cg, sg = np.cos(x[5]), np.sin(x[5])
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cb * cg, -cb * sg, sb
    R[1, 0], R[1, 1], R[1, 2] = sa * sb * cg + ca * sg, -sa * sb * sg + ca * cg, -sa * cb
    R[2, 0], R[2, 1], R[2, 2] = -ca * sb * cg + sa * sg, ca * sb * sg + sa * cg, ca * cb
    for j in range(6):
        s = 0.0
        for r in range(3):
            rb[j, r] = R[r, 0] * b[j, 0] + R[r, 1] * b[j, 1] + R[r, 2] * b[j, 2]
            n[j, r] = rb[j, r] + x[r] - a[j, r]
            s += n[j, r] * n[j, r]
        rho[j] = np.sqrt(s)
        for r in range(3):
            n[j, r] /= rho[j]
    return R


@njit(cache=True, nogil=True)
def _cross(u: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    out[0] = u[1] * v[2] - u[2] * v[1]
    out[1] = u[2] * v[0] - u[0] * v[2]
    out[2] = u[0] * v[1] - u[1] * v[0]


@njit(cache=True, nogil=True)
def det_twist(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> float:
    """det of the twist Jacobian [n_j, (R b_j) x n_j] at pose ``x`` (``det_jpose``)."""
    rho, n, rb = np.empty(6), np.empty((6, 3)), np.empty((6, 3))
    _legs(a, b, x, rho, n, rb)
    J = np.empty((6, 6))
    c = np.empty(3)
    for j in range(6):
        _cross(rb[j], n[j], c)
        for r in range(3):
            J[j, r] = n[j, r]
            J[j, 3 + r] = c[r]
    return np.linalg.det(J)


@njit(cache=True, nogil=True)
def slice_system(
    a: np.ndarray, b: np.ndarray, rho0: np.ndarray, fixed: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(G (5,), J (5, 6)) at pose ``x``: the fixed legs' length errors and det, with their
    derivatives (pose columns x, y, z, alpha, beta, gamma)."""
    rho, n, rb = np.empty(6), np.empty((6, 3)), np.empty((6, 3))
    R = _legs(a, b, x, rho, n, rb)
    # Euler axes in W: e_x, Rx e_y = (0, cos alpha, sin alpha), R e_z
    W = np.zeros((3, 3))
    W[0, 0] = 1.0
    W[1, 1], W[2, 1] = np.cos(x[3]), np.sin(x[3])
    W[0, 2], W[1, 2], W[2, 2] = R[0, 2], R[1, 2], R[2, 2]
    G = np.empty(5)
    J = np.empty((5, 6))
    c = np.empty(3)
    for m in range(4):
        j = fixed[m]
        G[m] = rho[j] - rho0[j]
        _cross(rb[j], n[j], c)
        for r in range(3):
            J[m, r] = n[j, r]
        for k in range(3):
            J[m, 3 + k] = c[0] * W[0, k] + c[1] * W[1, k] + c[2] * W[2, k]
    xs = x.copy()
    for i in range(6):
        xs[i] = x[i] + DET_STEP
        dp = det_twist(a, b, xs)
        xs[i] = x[i] - DET_STEP
        dm = det_twist(a, b, xs)
        xs[i] = x[i]
        J[4, i] = (dp - dm) / (2 * DET_STEP)
    G[4] = det_twist(a, b, x)
    return G, J


@njit(cache=True, nogil=True)
def _null_vector(J: np.ndarray) -> np.ndarray:
    """The last right singular vector of ``J (5, 6)``: the curve's tangent direction."""
    vh = np.linalg.svd(J)[2]
    return vh[vh.shape[0] - 1].copy()


@njit(cache=True, nogil=True)
def _branch(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    fixed: np.ndarray,
    axes: np.ndarray,
    x0: np.ndarray,
    direction: float,
    lo: float,
    hi: float,
    step: float,
    max_points: int,
) -> tuple[np.ndarray, bool]:
    """One direction of :func:`trace`: its points (x0 first) and whether the curve closed."""
    pts = np.empty((max_points // 2 + 1, 6))
    pts[0] = x0
    count = 1
    x = x0.copy()
    _, J = slice_system(a, b, rho0, fixed, x)
    t = _null_vector(J) * direction
    h = step
    A = np.empty((6, 6))
    rhs = np.empty(6)
    rho, n, rb = np.empty(6), np.empty((6, 3)), np.empty((6, 3))
    while count < max_points // 2 and h > step * 1e-3:
        xp = x + h * t
        y = xp.copy()
        conv = False
        for _ in range(8):
            G, J = slice_system(a, b, rho0, fixed, y)
            A[:5] = J
            A[5] = t
            rhs[:5] = G
            rhs[5] = np.dot(t, y - xp)
            if abs(np.linalg.det(A)) > 1e-300:
                dy = np.linalg.solve(A, rhs)
            else:
                dy = np.full(6, np.nan)
            y = y - dy
            if not np.all(np.isfinite(y)):
                break
            if np.linalg.norm(dy) < 1e-11:
                conv = True
                break
        if not conv or np.linalg.norm(y - x) > 2 * h:
            h *= 0.5
            continue
        tn = _null_vector(J)
        t = tn if np.dot(tn, t) > 0 else -tn
        x = y
        pts[count] = x
        count += 1
        h = min(h * 1.3, step)
        _legs(a, b, x, rho, n, rb)
        if rho[axes[0]] < lo or rho[axes[1]] < lo or rho[axes[0]] > hi or rho[axes[1]] > hi:
            break
        if count > 10 and np.linalg.norm(x - x0) < 0.8 * step:
            pts[count] = x0
            return pts[: count + 1].copy(), True
    return pts[:count].copy(), False


@njit(cache=True, nogil=True)
def trace(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    fixed: np.ndarray,
    axes: np.ndarray,
    x0: np.ndarray,
    lo: float,
    hi: float,
    step: float,
    max_points: int,
) -> np.ndarray:
    """Pseudo-arclength continuation of G = 0 through ``x0`` (on the curve): a closed loop
    (x0 repeated at its end), or the two branches joined at x0. Poses ``(k, 6)``."""
    fwd, closed = _branch(a, b, rho0, fixed, axes, x0, 1.0, lo, hi, step, max_points)
    if closed:
        return fwd
    back, _ = _branch(a, b, rho0, fixed, axes, x0, -1.0, lo, hi, step, max_points)
    out = np.empty((len(back) + len(fwd) - 1, 6))
    for i in range(len(back)):
        out[i] = back[len(back) - 1 - i]
    out[len(back) :] = fwd[1:]
    return out
