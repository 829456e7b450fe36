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


#: Aberth-Ehrlich iterations from a cold start (the circle) and from the previous roots
ABERTH_ITERATIONS = 80
ABERTH_SEEDED = 16


@njit(cache=True, nogil=True)
def _horner(c: np.ndarray, z: complex) -> tuple[complex, complex, float]:
    """p(z), p'(z) and the rounding-error bound sum |c_k| |z|^k of ``c (n + 1,)`` (highest
    first) at ``z``."""
    p = c[0]
    dp = 0.0 + 0.0j
    bound = abs(c[0])
    az = abs(z)
    for k in range(1, c.shape[0]):
        dp = dp * z + p
        p = p * z + c[k]
        bound = bound * az + abs(c[k])
    return p, dp, bound


@njit(cache=True, nogil=True)
def _aberth(c: np.ndarray, z: np.ndarray, iterations: int) -> bool:
    """Aberth-Ehrlich iteration on the roots ``z (n,)`` of ``c (n + 1,)`` in place; True
    when every root stopped (|p(z_k)| within the rounding error of its evaluation) and all
    are finite."""
    n = z.shape[0]
    eps = 2.220446049250313e-16
    done = np.zeros(n, dtype=np.bool_)
    for _ in range(iterations):
        moving = 0
        for k in range(n):
            if done[k]:
                continue
            p, dp, bound = _horner(c, z[k])
            if abs(p) <= 4 * n * eps * bound:
                done[k] = True
                continue
            moving += 1
            s = 0.0 + 0.0j
            for j in range(n):
                if j != k:
                    s += 1.0 / (z[k] - z[j])
            den = dp - p * s  # p / den = N / (1 - N s), N = p / p'
            if den == 0:
                z[k] += 1e-8 * (1.0 + abs(z[k]))  # a stationary point: step off it
            else:
                z[k] -= p / den
        if moving == 0:
            break
    for k in range(n):
        if not (done[k] and np.isfinite(z[k].real) and np.isfinite(z[k].imag)):
            return False
    return True


@njit(cache=True, nogil=True)
def poly_roots(c: np.ndarray) -> np.ndarray:
    """All roots ``(B, n)`` of the polynomials ``c (B, n + 1)`` complex (highest first,
    c[:, 0] != 0) by the Aberth-Ehrlich simultaneous iteration (Bini 1996): each root moves
    by the Newton correction N = p / p' deflated by the others, N / (1 - N sum 1 / (z_k -
    z_j)), until |p(z_k)| is within the rounding error of its evaluation (a backward-stable
    stop, like the companion eigenvalues').

    A continuation along the batch: polynomial b starts from the roots of b - 1 (a lattice's
    neighbouring cell, a few iterations), pulled apart where two coincide; the first, and
    any that does not settle within :data:`ABERTH_SEEDED` iterations, starts from n points
    on the circle of radius |c_n / c_0|^(1 / n) (the geometric mean of the roots' moduli).
    The order of the roots is not that of :func:`numpy.linalg.eigvals`."""
    nb, n1 = c.shape
    n = n1 - 1
    out = np.empty((nb, n), dtype=np.complex128)
    z = np.empty(n, dtype=np.complex128)
    for b in range(nb):
        cb = c[b]
        ok = False
        if b > 0:
            for k in range(n):
                z[k] = out[b - 1, k]
            for k in range(n):
                for j in range(k):
                    if abs(z[k] - z[j]) <= 1e-7 * (1.0 + abs(z[k])):
                        z[k] += 1e-4 * (1.0 + abs(z[k])) * np.exp(1j * (0.7 + k))
            ok = _aberth(cb, z, ABERTH_SEEDED)
        if not ok:
            r = (abs(cb[n]) / abs(cb[0])) ** (1.0 / n) if abs(cb[n]) > 0 else 1.0
            if not (r > 0 and np.isfinite(r)):
                r = 1.0
            for k in range(n):
                z[k] = r * np.exp(1j * (2 * np.pi * k / n + 0.4))
            _aberth(cb, z, ABERTH_ITERATIONS)
        for k in range(n):
            out[b, k] = z[k]
    return out
