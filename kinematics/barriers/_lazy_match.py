"""Algorithm 7 with early exit and lazily computed boxes (numba).

The grid search (Algorithm 8) only needs to know whether some manifold vanishes or is created
between two neighbours (empty rows and columns of Omega). :func:`partial_omega` visits the
samples x of t_a in a scrambled order and stops as soon as every manifold of t_a has met one
of t_b and every manifold of t_b has been met (once every manifold of t_b is met, the samples
of manifolds of t_a already matched are skipped: they cannot change an empty row or column),
so the box L_m of x, i.e. its joint rates (7.7)
and half-sizes (7.5)-(7.7) with the guards of :func:`kinematics.barriers.matching.
match_boxes`, is only computed for the samples visited. The samples visited, and so the empty
rows and columns, are those of :func:`kinematics.barriers._kernels.box_match` with
``full=False`` (its reference): the cell size of the hash of t_b changes the work, not the
result.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from kinematics.barriers._kernels import cell_keys, match_box, radix_argsort, rate_one, rate_work

#: samples whose boxes set the hash cell size (90th percentile of their largest half-size)
WIDTH_SAMPLES = 64


@njit(cache=True)
def _half(
    f_theta: np.ndarray,
    f_psi: np.ndarray,
    f_t: np.ndarray,
    i: int,
    dt: np.ndarray,
    sigma_m: float,
    scale: np.ndarray,
    cap_half: np.ndarray,
    work: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
    ],
    rates: np.ndarray,
    out: np.ndarray,
) -> None:
    """Half-sizes of the box of sample ``i`` (scaled coordinates) into ``out (n,)``."""
    w, pivot_col, is_pivot, null, x, gram, rhs, coef = work
    rate_one(f_theta, f_psi, f_t, i, w, pivot_col, is_pivot, null, x, gram, rhs, coef, rates)
    n, m = rates.shape
    for j in range(n):
        d = 0.0
        for c in range(m):
            d += rates[j, c] * dt[c]
        h = max(sigma_m * abs(d) / scale[j], 1.0)
        out[j] = min(h, cap_half[j])


@njit(cache=True)
def _partial_omega(
    u_a: np.ndarray,
    labels_a: np.ndarray,
    count_a: int,
    f_theta: np.ndarray,
    f_psi: np.ndarray,
    f_t: np.ndarray,
    dt: np.ndarray,
    sigma_m: float,
    scale: np.ndarray,
    cap_half: np.ndarray,
    u_b: np.ndarray,
    labels_b: np.ndarray,
    count_b: int,
    axes: np.ndarray,
    order_a: np.ndarray,
) -> tuple[np.ndarray, bool]:
    n_a, d = u_a.shape
    omega = np.zeros((count_a, count_b), dtype=np.bool_)
    work = rate_work(f_theta.shape[1], f_theta.shape[2], f_psi.shape[2], f_t.shape[2])
    rates = np.empty((d, f_t.shape[2]))
    n_v = order_a.shape[0]
    half = np.empty((n_v, d))
    known = np.zeros(n_v, dtype=np.bool_)
    # hash cell size from the boxes of the first samples visited
    k_w = min(WIDTH_SAMPLES, n_v)
    big = np.empty(k_w)
    for ii in range(k_w):
        _half(f_theta, f_psi, f_t, ii, dt, sigma_m, scale, cap_half, work, rates, half[ii])
        known[ii] = True
        mx = 0.0
        for k in range(3):
            if axes[k] >= 0:
                mx = max(mx, half[ii, axes[k]])
        big[ii] = mx
    width = max(1.0, 2.0 * np.percentile(big, 90.0))
    # cells of t_b over the hashed axes (an absent axis is a zero coordinate)
    lo, dims, keys = cell_keys(u_b, axes, width)
    order_b = radix_argsort(keys)
    sorted_keys = keys[order_b]
    grid = (width, lo, dims, sorted_keys, order_b, u_b, labels_b)
    row_hit = np.zeros(count_a, dtype=np.bool_)
    col_hit = np.zeros(count_b, dtype=np.bool_)
    hits = (omega, row_hit, col_hit)
    uncovered = count_a + count_b
    cols_left = count_b
    for ii in range(n_v):
        if uncovered == 0:
            break
        i = order_a[ii]
        la = labels_a[i]
        if cols_left == 0 and row_hit[la]:
            # every manifold of t_b is met: a sample whose manifold is met already cannot
            # empty or fill a row or column, so its box is not needed
            continue
        if not known[ii]:
            _half(f_theta, f_psi, f_t, ii, dt, sigma_m, scale, cap_half, work, rates, half[ii])
            known[ii] = True
        newly = match_box(u_a[i], half[ii], la, axes, grid, hits)
        if newly:
            uncovered -= newly
            cols_left = count_b - int(col_hit.sum())
    return omega, uncovered == 0 or n_v == n_a


def partial_omega(
    u_a: np.ndarray,
    labels_a: np.ndarray,
    count_a: int,
    jacobians: tuple[np.ndarray, np.ndarray, np.ndarray],
    dt: np.ndarray,
    sigma_m: float,
    scale: np.ndarray,
    cap_half: np.ndarray,
    u_b: np.ndarray,
    labels_b: np.ndarray,
    count_b: int,
    axes: tuple[int, ...],
    order_a: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """Omega ``(count_a, count_b)``, partial as with ``full=False``, for the move ``dt`` from
    t_a (scaled samples ``u_a``, box scale and cap of the half-sizes ``cap_half (n,)``) to
    t_b, visiting the samples ``order_a`` of t_a in turn (a prefix of the scrambled order
    is allowed); ``jacobians`` (7.5) has one row per entry of ``order_a``, in that order;
    ``axes`` up to three hashed axes of the scaled coordinates.

    Also returns whether Omega is final: every manifold met (the search stopped early), or
    ``order_a`` held every sample of t_a. Otherwise the caller repeats the search with the
    whole order (same first visits, so the same result as one full search)."""
    if count_a == 0 or count_b == 0:
        return np.zeros((count_a, count_b), dtype=bool), True
    f_theta, f_psi, f_t = (np.ascontiguousarray(x, dtype=float) for x in jacobians)
    hashed = np.full(3, -1, dtype=np.int64)
    hashed[: min(3, len(axes))] = np.asarray(axes, dtype=np.int64)[:3]
    return _partial_omega(
        np.ascontiguousarray(u_a, dtype=float),
        np.ascontiguousarray(labels_a, dtype=np.int64),
        int(count_a),
        f_theta,
        f_psi,
        f_t,
        np.ascontiguousarray(dt, dtype=float),
        float(sigma_m),
        np.ascontiguousarray(scale, dtype=float),
        np.ascontiguousarray(cap_half, dtype=float),
        np.ascontiguousarray(u_b, dtype=float),
        np.ascontiguousarray(labels_b, dtype=np.int64),
        int(count_b),
        hashed,
        np.ascontiguousarray(order_a, dtype=np.int64),
    )
