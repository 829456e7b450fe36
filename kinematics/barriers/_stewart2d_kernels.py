"""Compiled Algorithm 5 for the Stewart platform with 2D self-motion manifolds (thesis 7.3.2).

With R = R_x(alpha) R_y(beta) R_z(gamma), d_j = p - a_j and q_j = R_x(alpha)^T d_j, equation
(7.11)/(7.12) of leg j is

    A_j(beta) cos gamma + B_j(beta) sin gamma + K_j(beta) - theta_j^2 = 0,
    A_j = 2 (b_jx u_j + q_jy b_jy),  B_j = 2 (q_jy b_jx - b_jy u_j),  u_j = q_jx cos beta - q_jz sin beta,
    K_j = |b_j|^2 + |d_j|^2 + 2 b_jz (q_jx sin beta + q_jz cos beta).

For the two swept legs j1, j2 (C_i = K_i - theta_i^2) the pair is linear in (cos gamma,
sin gamma): cos gamma = (B1 C2 - B2 C1) / D, sin gamma = (C1 A2 - C2 A1) / D, D = A1 B2 - A2 B1,
and cos^2 + sin^2 = 1 eliminates gamma:

    F(beta) = (A2^2 + B2^2) C1^2 + (A1^2 + B1^2) C2^2 - 2 (A1 A2 + B1 B2) C1 C2 - D^2 = 0,

a trigonometric polynomial of degree 4 in beta, i.e. the univariate polynomial of degree 8 in
tan(beta / 2) of the thesis's resultant. Its real roots are bracketed by the sign changes of F
on ``N_BETA`` equally spaced beta in [-pi, pi) and refined by safeguarded secant steps
(Illinois); two roots closer than the bracket step (a tangency, at the fold of a manifold's
projection on the swept plane) are missed, the samples there coming from the other 14 planes.
The four other leg lengths follow from (7.10).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: beta brackets over one turn
N_BETA = 72
#: secant iterations and tolerance on beta
ITERATIONS = 40
BETA_TOL = 1e-14
LIMIT_TOL = 1e-12


@njit(cache=True)
def _forms(
    q: np.ndarray, b: np.ndarray, dd: np.ndarray, j: int, cb: float, sb: float
) -> tuple[float, float, float]:
    """A_j, B_j, K_j at beta (cos ``cb``, sin ``sb``)."""
    u = q[j, 0] * cb - q[j, 2] * sb
    a_j = 2.0 * (b[j, 0] * u + q[j, 1] * b[j, 1])
    b_j = 2.0 * (q[j, 1] * b[j, 0] - b[j, 1] * u)
    k_j = dd[j] + 2.0 * b[j, 2] * (q[j, 0] * sb + q[j, 2] * cb)
    return a_j, b_j, k_j


@njit(cache=True)
def _f_of(a1: float, b1: float, k1: float, a2: float, b2: float, k2: float, s1: float, s2: float) -> float:
    """F of the forms A_j, B_j, K_j of the two swept legs, theta_j1^2 = ``s1``,
    theta_j2^2 = ``s2``."""
    c1, c2 = k1 - s1, k2 - s2
    d = a1 * b2 - a2 * b1
    return (
        (a2 * a2 + b2 * b2) * c1 * c1
        + (a1 * a1 + b1 * b1) * c2 * c2
        - 2.0 * (a1 * a2 + b1 * b2) * c1 * c2
        - d * d
    )


@njit(cache=True)
def _f(
    q: np.ndarray, b: np.ndarray, dd: np.ndarray, j1: int, j2: int, s1: float, s2: float, beta: float
) -> float:
    """F(beta) for theta_j1^2 = ``s1``, theta_j2^2 = ``s2``."""
    cb, sb = np.cos(beta), np.sin(beta)
    a1, b1, k1 = _forms(q, b, dd, j1, cb, sb)
    a2, b2, k2 = _forms(q, b, dd, j2, cb, sb)
    return _f_of(a1, b1, k1, a2, b2, k2, s1, s2)


@njit(cache=True)
def _root(
    q: np.ndarray,
    b: np.ndarray,
    dd: np.ndarray,
    j1: int,
    j2: int,
    s1: float,
    s2: float,
    x0: float,
    f0: float,
    x1: float,
    f1: float,
) -> float:
    """The root of F in the bracket [x0, x1] (Illinois false position)."""
    side = 0
    for _ in range(ITERATIONS):
        x = x1 - f1 * (x1 - x0) / (f1 - f0) if f1 != f0 else 0.5 * (x0 + x1)
        if not (min(x0, x1) <= x <= max(x0, x1)):
            x = 0.5 * (x0 + x1)
        fx = _f(q, b, dd, j1, j2, s1, s2, x)
        if fx == 0.0 or abs(x1 - x0) < BETA_TOL:
            return x
        if (fx > 0) == (f1 > 0):
            x1, f1 = x, fx
            if side == -1:
                f0 *= 0.5
            side = -1
        else:
            x0, f0 = x, fx
            if side == 1:
                f1 *= 0.5
            side = 1
    return x1 if abs(f1) < abs(f0) else x0


@njit(cache=True)
def stewart2d_sweep(
    a: np.ndarray,
    b: np.ndarray,
    rx: np.ndarray,
    p: np.ndarray,
    values: np.ndarray,
    lower: float,
    upper: float,
) -> tuple[np.ndarray, np.ndarray]:
    """M(t) sampled on the 15 coordinate planes (theta_j1, theta_j2) of Algorithm 5 (r = 2):
    ``theta (N, 6)`` and ``psi (N, 2)`` = (beta, gamma); ``rx`` = R_x(alpha), ``p`` =
    (x, y, z), ``values (N_s,)`` the swept lengths of every leg."""
    n_s = values.shape[0]
    q = np.empty((6, 3))
    dd = np.empty(6)
    for j in range(6):
        d0, d1, d2 = p[0] - a[j, 0], p[1] - a[j, 1], p[2] - a[j, 2]
        for i in range(3):
            q[j, i] = rx[0, i] * d0 + rx[1, i] * d1 + rx[2, i] * d2
        dd[j] = b[j, 0] ** 2 + b[j, 1] ** 2 + b[j, 2] ** 2 + d0 * d0 + d1 * d1 + d2 * d2
    grid = np.empty(N_BETA + 1)
    for i in range(N_BETA + 1):
        grid[i] = -np.pi + 2.0 * np.pi * i / N_BETA
    fa = np.empty((6, N_BETA + 1))
    fb = np.empty((6, N_BETA + 1))
    fk = np.empty((6, N_BETA + 1))
    for j in range(6):
        for i in range(N_BETA + 1):
            fa[j, i], fb[j, i], fk[j, i] = _forms(q, b, dd, j, np.cos(grid[i]), np.sin(grid[i]))
    cap = 1024
    theta = np.empty((cap, 6))
    psi = np.empty((cap, 2))
    count = 0
    sq = values**2  # ascending: the lengths are positive
    neg_lo = np.empty(N_BETA + 1, dtype=np.int64)
    neg_hi = np.empty(N_BETA + 1, dtype=np.int64)
    spans = np.empty((2, 2), dtype=np.int64)
    for j1 in range(6):
        for j2 in range(j1 + 1, 6):
            for i1 in range(n_s):
                s1 = sq[i1]
                # at each beta of the grid F is quadratic in w = K_j2 - s2: F <= 0 for w in
                # [w_lo, w_hi], i.e. for the swept indices neg_lo .. neg_hi - 1
                for e in range(N_BETA + 1):
                    a1, b1, k1 = fa[j1, e], fb[j1, e], fk[j1, e]
                    a2, b2, k2 = fa[j2, e], fb[j2, e], fk[j2, e]
                    c1 = k1 - s1
                    pp = a2 * a2 + b2 * b2
                    qq = a1 * a1 + b1 * b1
                    rr = a1 * a2 + b1 * b2
                    d = a1 * b2 - a2 * b1
                    neg_lo[e] = 0
                    neg_hi[e] = 0
                    if qq <= 0.0:
                        neg_hi[e] = n_s  # degenerate: every index is checked below
                        continue
                    disc = (rr * c1) ** 2 - qq * (pp * c1 * c1 - d * d)
                    if disc < 0.0:
                        continue
                    root = np.sqrt(disc)
                    w_lo = (rr * c1 - root) / qq
                    w_hi = (rr * c1 + root) / qq
                    neg_lo[e] = np.searchsorted(sq, k2 - w_hi, side="left")
                    neg_hi[e] = np.searchsorted(sq, k2 - w_lo, side="right")
                for i in range(N_BETA):
                    # swept indices where F may change sign over bracket i: the symmetric
                    # difference of the two index ranges (a superset; F decides below)
                    l0, h0, l1, h1 = neg_lo[i], neg_hi[i], neg_lo[i + 1], neg_hi[i + 1]
                    if h0 <= l0:
                        l0, h0 = 0, 0
                    if h1 <= l1:
                        l1, h1 = 0, 0
                    if l0 == l1 and h0 == h1:
                        continue
                    if h0 == l0 or h1 == l1 or max(l0, l1) > min(h0, h1):
                        spans[0, 0], spans[0, 1], spans[1, 0], spans[1, 1] = l0, h0, l1, h1
                    else:
                        spans[0, 0], spans[0, 1] = min(l0, l1), max(l0, l1)
                        spans[1, 0], spans[1, 1] = min(h0, h1), max(h0, h1)
                    for span in range(2):
                        for i2 in range(spans[span, 0], spans[span, 1]):
                            s2 = sq[i2]
                            # F at the bracket ends from the tabulated forms (the same
                            # values as _f at grid[i], grid[i + 1])
                            f0 = _f_of(
                                fa[j1, i], fb[j1, i], fk[j1, i], fa[j2, i], fb[j2, i], fk[j2, i], s1, s2
                            )
                            f1 = _f_of(
                                fa[j1, i + 1],
                                fb[j1, i + 1],
                                fk[j1, i + 1],
                                fa[j2, i + 1],
                                fb[j2, i + 1],
                                fk[j2, i + 1],
                                s1,
                                s2,
                            )
                            if not ((f0 > 0) != (f1 > 0)):
                                continue
                            beta = _root(q, b, dd, j1, j2, s1, s2, grid[i], f0, grid[i + 1], f1)
                            cb, sb = np.cos(beta), np.sin(beta)
                            a1, b1, k1 = _forms(q, b, dd, j1, cb, sb)
                            a2, b2, k2 = _forms(q, b, dd, j2, cb, sb)
                            c1, c2 = k1 - s1, k2 - s2
                            d = a1 * b2 - a2 * b1
                            if d == 0.0:
                                continue
                            cg = (b1 * c2 - b2 * c1) / d
                            sg = (c1 * a2 - c2 * a1) / d
                            norm = np.hypot(cg, sg)
                            if abs(norm - 1.0) > 1e-6:
                                continue
                            cg, sg = cg / norm, sg / norm
                            gamma = np.arctan2(sg, cg)
                            if count == cap:
                                theta = _grow(theta)
                                psi = _grow(psi)
                                cap = theta.shape[0]
                            ok = True
                            for j in range(6):
                                if j == j1:
                                    theta[count, j] = values[i1]
                                    continue
                                if j == j2:
                                    theta[count, j] = values[i2]
                                    continue
                                r = _leg_length(rx, a, b, p, j, cb, sb, cg, sg)
                                if r < lower - LIMIT_TOL or r > upper + LIMIT_TOL:
                                    ok = False
                                    break
                                theta[count, j] = r
                            if ok:
                                psi[count, 0] = beta
                                psi[count, 1] = gamma
                                count += 1
    return theta[:count].copy(), psi[:count].copy()


@njit(cache=True)
def _grow(x: np.ndarray) -> np.ndarray:
    out = np.empty((2 * x.shape[0], x.shape[1]))
    out[: x.shape[0]] = x
    return out


@njit(cache=True)
def _leg_length(
    rx: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    p: np.ndarray,
    j: int,
    cb: float,
    sb: float,
    cg: float,
    sg: float,
) -> float:
    """|R_x R_y(beta) R_z(gamma) b_j + p - a_j| (7.10)."""
    v0 = cg * b[j, 0] - sg * b[j, 1]
    v1 = sg * b[j, 0] + cg * b[j, 1]
    v2 = b[j, 2]
    w0 = cb * v0 + sb * v2
    w1 = v1
    w2 = -sb * v0 + cb * v2
    acc = 0.0
    for i in range(3):
        li = rx[i, 0] * w0 + rx[i, 1] * w1 + rx[i, 2] * w2 + p[i] - a[j, i]
        acc += li * li
    return np.sqrt(acc)


@njit(cache=True)
def stewart2d_jacobians(
    a: np.ndarray, b: np.ndarray, rx: np.ndarray, p: np.ndarray, theta: np.ndarray, psi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """df/dtheta ``(N, 6, 6)``, df/d(beta, gamma) ``(N, 6, 2)``, df/d(y, z) ``(N, 6, 2)`` of
    f_j = |R b_j + p - a_j|^2 - theta_j^2."""
    n = theta.shape[0]
    f_theta = np.zeros((n, 6, 6))
    f_psi = np.empty((n, 6, 2))
    f_t = np.empty((n, 6, 2))
    for s in range(n):
        cb, sb = np.cos(psi[s, 0]), np.sin(psi[s, 0])
        cg, sg = np.cos(psi[s, 1]), np.sin(psi[s, 1])
        for j in range(6):
            v0 = cg * b[j, 0] - sg * b[j, 1]
            v1 = sg * b[j, 0] + cg * b[j, 1]
            v2 = b[j, 2]
            # R_y v and its derivatives in beta and (through v) in gamma
            w = (cb * v0 + sb * v2, v1, -sb * v0 + cb * v2)
            wb = (-sb * v0 + cb * v2, 0.0, -cb * v0 - sb * v2)
            g0 = -sg * b[j, 0] - cg * b[j, 1]
            g1 = cg * b[j, 0] - sg * b[j, 1]
            wg = (cb * g0, g1, -sb * g0)
            db = 0.0
            dg = 0.0
            for i in range(3):
                li = rx[i, 0] * w[0] + rx[i, 1] * w[1] + rx[i, 2] * w[2] + p[i] - a[j, i]
                db += li * (rx[i, 0] * wb[0] + rx[i, 1] * wb[1] + rx[i, 2] * wb[2])
                dg += li * (rx[i, 0] * wg[0] + rx[i, 1] * wg[1] + rx[i, 2] * wg[2])
                if i > 0:
                    f_t[s, j, i - 1] = 2.0 * li
            f_psi[s, j, 0] = 2.0 * db
            f_psi[s, j, 1] = 2.0 * dg
            f_theta[s, j, j] = -2.0 * theta[s, j]
    return f_theta, f_psi, f_t
