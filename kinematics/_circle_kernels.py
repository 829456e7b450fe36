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
    (converged) when every root stopped (|p(z_k)| within the rounding error of its
    evaluation) and all are finite, False when some root had not stopped after
    ``iterations``. (A small correction is no stop: two iterates near one root move little,
    the deflation term 1 / (z_k - z_j) being large, while another root is missed.)"""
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
    return _vieta_sum_ok(c, z)


#: relative tolerance of the check sum z_k = -c_1 / c_0 (Vieta) on converged roots
VIETA_TOL = 1e-7


@njit(cache=True, nogil=True)
def _vieta_sum_ok(c: np.ndarray, z: np.ndarray) -> bool:
    """Whether the roots ``z`` sum to -c_1 / c_0 within :data:`VIETA_TOL` of the sum of
    their moduli: every root stopped, but one found twice and another missed fails this
    (a double root's two approximations, each ~sqrt(eps) off, still sum accurately)."""
    acc = c[1] / c[0]
    mag = abs(acc)
    for k in range(z.shape[0]):
        acc += z[k]
        mag += abs(z[k])
    return abs(acc) <= VIETA_TOL * mag


@njit(cache=True, nogil=True)
def aberth_roots(
    c: np.ndarray, iterations: int = ABERTH_ITERATIONS, seeded: int = ABERTH_SEEDED
) -> tuple[np.ndarray, np.ndarray]:
    """All roots ``(B, n)`` of the polynomials ``c (B, n + 1)`` complex (highest first,
    c[:, 0] != 0) by the Aberth-Ehrlich simultaneous iteration (Bini 1996), and
    ``converged (B,)``: each root moves by the Newton correction N = p / p' deflated by the
    others, N / (1 - N sum 1 / (z_k - z_j)), until |p(z_k)| is within the rounding error of
    its evaluation (a backward-stable stop, like the companion eigenvalues', :func:`_aberth`);
    ``converged[b]`` is False where some root of polynomial b had not stopped within the
    iterations, or the roots fail the Vieta check of their sum (:func:`_vieta_sum_ok`): its
    roots are then the last iterates, not to be used (:func:`poly_roots` replaces them).

    A continuation along the batch: polynomial b starts from the roots of b - 1 (a lattice's
    neighbouring cell, a few iterations), pulled apart where two coincide; the first, and
    any that does not settle within ``seeded`` iterations, starts from n points on the
    circle of radius |c_n / c_0|^(1 / n) (the geometric mean of the roots' moduli) for
    ``iterations``. The order of the roots is not that of :func:`numpy.linalg.eigvals`."""
    nb, n1 = c.shape
    n = n1 - 1
    out = np.empty((nb, n), dtype=np.complex128)
    converged = np.zeros(nb, dtype=np.bool_)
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
            ok = _aberth(cb, z, seeded)
        if not ok:
            r = (abs(cb[n]) / abs(cb[0])) ** (1.0 / n) if abs(cb[n]) > 0 else 1.0
            if not (r > 0 and np.isfinite(r)):
                r = 1.0
            for k in range(n):
                z[k] = r * np.exp(1j * (2 * np.pi * k / n + 0.4))
            ok = _aberth(cb, z, iterations)
        converged[b] = ok
        for k in range(n):
            out[b, k] = z[k]
    return out, converged


def companion_roots(c: np.ndarray) -> np.ndarray:
    """Roots ``(*batch, n)`` of the polynomials ``c (*batch, n + 1)`` (highest first,
    c[..., 0] != 0) as the eigenvalues of their companion matrices, the matrix
    :func:`numpy.roots` builds (batched :func:`numpy.linalg.eigvals`). Their order is the
    ordered FK's solution order (:func:`kinematics.threerpr.circle_fk`): do not change it."""
    n = c.shape[-1] - 1
    comp = np.zeros((*c.shape[:-1], n, n), dtype=complex)
    comp[..., 0, :] = -c[..., 1:] / c[..., :1]
    comp[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.asarray(np.linalg.eigvals(comp))


def poly_roots(c: np.ndarray, iterations: int = ABERTH_ITERATIONS, seeded: int = ABERTH_SEEDED) -> np.ndarray:
    """All roots ``(B, n)`` of the polynomials ``c (B, n + 1)`` complex (highest first,
    c[:, 0] != 0): the compiled Aberth-Ehrlich continuation (:func:`aberth_roots`), and for
    the polynomials where it did not converge the companion eigenvalues
    (:func:`companion_roots`, what :func:`numpy.roots` computes), so no root is an
    unconverged iterate. A polynomial with a non-finite coefficient has no roots to find:
    NaN (the eigenvalue solver refuses it). The order of the roots differs between the two
    paths and from :func:`numpy.linalg.eigvals`'s."""
    c = np.ascontiguousarray(c, dtype=np.complex128)
    z, converged = aberth_roots(c, iterations, seeded)
    bad = ~converged
    if bad.any():
        finite = np.isfinite(c).all(axis=-1)
        redo = bad & finite
        if redo.any():
            z[redo] = companion_roots(c[redo])
        z[bad & ~finite] = np.nan
    return z
