"""Compiled Newton polish of the three-circle FK (numba), the loop of
:func:`kinematics.threerpr._newton_reference` over every solution of every batch element.

Same inputs and outputs as the reference (a test compares them): the circle equations
|X + R(phi) q_j - a_j|^2 - rho_j^2 (complex, no conjugation) in the unknowns (X, phi), a
Newton step solved by Gaussian elimination with partial pivoting, taken only where the
Jacobian is regular and only if it lowers the residual norm.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _residuals(a: np.ndarray, rho: np.ndarray, q: np.ndarray, p: np.ndarray, f: np.ndarray) -> float:
    """Circle equations at pose ``p (3,)`` into ``f (3,)``; returns their Euclidean norm."""
    c, s = np.cos(p[2]), np.sin(p[2])
    norm2 = 0.0
    for j in range(3):
        ux = p[0] + c * q[j, 0] - s * q[j, 1] - a[j, 0]
        uy = p[1] + s * q[j, 0] + c * q[j, 1] - a[j, 1]
        f[j] = ux * ux + uy * uy - rho[j] * rho[j]
        norm2 += f[j].real ** 2 + f[j].imag ** 2
    return np.sqrt(norm2)


@njit(cache=True)
def newton_polish(a: np.ndarray, rho: np.ndarray, q: np.ndarray, pose: np.ndarray, steps: int) -> np.ndarray:
    """Polished copy of ``pose (B, m, 3)`` complex; ``a (B, 3, 2)`` base points relative to
    A_1, ``rho (B, 3)``, ``q (3, 2)`` platform points relative to q_1."""
    out = pose.copy()
    nb, m = pose.shape[0], pose.shape[1]
    f = np.empty(3, dtype=np.complex128)
    fn = np.empty(3, dtype=np.complex128)
    jac = np.empty((3, 4), dtype=np.complex128)
    cand = np.empty(3, dtype=np.complex128)
    for b in range(nb):
        for k in range(m):
            p = out[b, k]
            for _ in range(steps):
                c, s = np.cos(p[2]), np.sin(p[2])
                big = 1.0
                norm2 = 0.0
                for j in range(3):
                    rqx = c * q[j, 0] - s * q[j, 1]
                    rqy = s * q[j, 0] + c * q[j, 1]
                    ux = p[0] + rqx - a[b, j, 0]
                    uy = p[1] + rqy - a[b, j, 1]
                    f[j] = ux * ux + uy * uy - rho[b, j] * rho[b, j]
                    norm2 += f[j].real ** 2 + f[j].imag ** 2
                    jac[j, 0] = 2 * ux
                    jac[j, 1] = 2 * uy
                    jac[j, 2] = 2 * (-ux * rqy + uy * rqx)
                    jac[j, 3] = f[j]
                    for i in range(3):
                        big = max(big, abs(jac[j, i]))
                det = (
                    jac[0, 0] * (jac[1, 1] * jac[2, 2] - jac[1, 2] * jac[2, 1])
                    - jac[0, 1] * (jac[1, 0] * jac[2, 2] - jac[1, 2] * jac[2, 0])
                    + jac[0, 2] * (jac[1, 0] * jac[2, 1] - jac[1, 1] * jac[2, 0])
                )
                if not abs(det) > 1e-14 * big**3:
                    continue  # the reference keeps the pose (its step is zero)
                # Gaussian elimination with partial pivoting on [J | f]
                for col in range(3):
                    piv = col
                    for r in range(col + 1, 3):
                        if abs(jac[r, col]) > abs(jac[piv, col]):
                            piv = r
                    if piv != col:
                        for cc in range(4):
                            t = jac[col, cc]
                            jac[col, cc] = jac[piv, cc]
                            jac[piv, cc] = t
                    for r in range(col + 1, 3):
                        w = jac[r, col] / jac[col, col]
                        for cc in range(col, 4):
                            jac[r, cc] -= w * jac[col, cc]
                for r in range(2, -1, -1):
                    acc = jac[r, 3]
                    for cc in range(r + 1, 3):
                        acc -= jac[r, cc] * cand[cc]
                    cand[r] = acc / jac[r, r]
                for i in range(3):
                    cand[i] = p[i] - cand[i]
                if _residuals(a[b], rho[b], q, cand, fn) < np.sqrt(norm2):
                    for i in range(3):
                        p[i] = cand[i]
    return out
