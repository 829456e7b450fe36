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

from dataclasses import dataclass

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
    rates: tuple[np.ndarray, np.ndarray],
    out: np.ndarray,
) -> None:
    """Half-sizes (7.5)-(7.7) of the box of the ``i``-th sample visited (scaled coordinates)
    into ``out (n,)``. ``rates = (all, known)``: the joint rates dtheta/dt (7.7) of the
    visits ``(N, n, m)``, computed here only where ``known`` is False (they depend on the
    sample alone, not on dt, so the pairs of a node share them)."""
    w, pivot_col, is_pivot, null, x, gram, rhs, coef = work
    rates_all, known = rates
    if not known[i]:
        rate_one(f_theta, f_psi, f_t, i, w, pivot_col, is_pivot, null, x, gram, rhs, coef, rates_all[i])
        known[i] = True
    r_i = rates_all[i]
    n, m = r_i.shape
    for j in range(n):
        d = 0.0
        for c in range(m):
            d += r_i[j, c] * dt[c]
        h = max(sigma_m * abs(d) / scale[j], 1.0)
        out[j] = min(h, cap_half[j])


#: margin of the bounding-box test of :func:`_far_from_unmet` (scaled coordinates, well above
#: the rounding of the box test of :func:`kinematics.barriers._kernels.match_box`)
FAR_MARGIN = 1e-9


@njit(cache=True)
def _manifold_bounds(u_b: np.ndarray, labels_b: np.ndarray, count_b: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis bounds ``lo, hi (count_b, n)`` of the samples of every manifold of t_b (the
    manifolds B(y, t_b) of Algorithm 7, scaled coordinates)."""
    n_b, d = u_b.shape
    lo = np.full((count_b, d), np.inf)
    hi = np.full((count_b, d), -np.inf)
    for j in range(n_b):
        lb = labels_b[j]
        for k in range(d):
            v = u_b[j, k]
            if v < lo[lb, k]:
                lo[lb, k] = v
            if v > hi[lb, k]:
                hi[lb, k] = v
    return lo, hi


@njit(cache=True)
def _far_from_unmet(
    x: np.ndarray, h: np.ndarray, bounds: tuple[np.ndarray, np.ndarray], col_hit: np.ndarray
) -> bool:
    """The box L_m of half-sizes ``h`` around ``x`` (line 5 of Algorithm 7, sizes (7.5)-(7.7))
    misses the bounds of every manifold of t_b not met yet (by more than :data:`FAR_MARGIN`
    along some axis), so it holds none of their samples (it can only hit manifolds already
    met, and cannot fill an empty column of Omega)."""
    lo, hi = bounds
    d = x.shape[0]
    for lb in range(col_hit.shape[0]):
        if col_hit[lb]:
            continue
        apart = False
        for k in range(d):
            reach = h[k] + FAR_MARGIN
            if x[k] + reach < lo[lb, k] or x[k] - reach > hi[lb, k]:
                apart = True
                break
        if not apart:
            return False
    return True


@njit(cache=True)
def _partial_omega(
    u_a: np.ndarray,
    labels_a: np.ndarray,
    f_theta: np.ndarray,
    f_psi: np.ndarray,
    f_t: np.ndarray,
    dt: np.ndarray,
    sigma_m: float,
    scale: np.ndarray,
    cap_half: np.ndarray,
    u_b: np.ndarray,
    labels_b: np.ndarray,
    axes: np.ndarray,
    order_a: np.ndarray,
    rates_all: np.ndarray,
    rates_known: np.ndarray,
    hits: tuple[np.ndarray, np.ndarray, np.ndarray],
    start: int,
) -> tuple[bool, int]:
    """Algorithm 7 with early exit from visit ``start`` on, into ``hits = (omega, row_hit,
    col_hit)`` (the state a previous call on a prefix of ``order_a`` left, or zeros):
    whether Omega is final, and the next visit."""
    n_a, d = u_a.shape
    omega, row_hit, col_hit = hits
    count_a, count_b = omega.shape
    work = rate_work(f_theta.shape[1], f_theta.shape[2], f_psi.shape[2], f_t.shape[2])
    rates = (rates_all, rates_known)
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
    uncovered = count_a + count_b - int(row_hit.sum()) - int(col_hit.sum())
    cols_left = count_b - int(col_hit.sum())
    bounds = (np.empty((0, d)), np.empty((0, d)))
    bounded = False
    ii = start
    while ii < n_v and uncovered > 0:
        i = order_a[ii]
        la = labels_a[i]
        ii += 1
        if row_hit[la]:
            # a sample whose manifold is met already cannot empty a row; it matters only
            # if its box may reach a manifold of t_b not met yet
            if cols_left == 0:
                continue
            if not bounded:
                bounds = _manifold_bounds(u_b, labels_b, count_b)
                bounded = True
            if _far_from_unmet(u_a[i], cap_half, bounds, col_hit):
                continue  # not even the largest box (the cap) reaches them
        if not known[ii - 1]:
            _half(f_theta, f_psi, f_t, ii - 1, dt, sigma_m, scale, cap_half, work, rates, half[ii - 1])
            known[ii - 1] = True
        if row_hit[la] and _far_from_unmet(u_a[i], half[ii - 1], bounds, col_hit):
            continue
        newly = match_box(u_a[i], half[ii - 1], la, axes, grid, hits)
        if newly:
            uncovered -= newly
            cols_left = count_b - int(col_hit.sum())
    return uncovered == 0 or n_v == n_a, ii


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
    rates: tuple[np.ndarray, np.ndarray] | None = None,
    resume: MatchState | None = None,
) -> tuple[np.ndarray, bool]:
    """Omega ``(count_a, count_b)``, partial as with ``full=False``, for the move ``dt`` from
    t_a (scaled samples ``u_a``, box scale and cap of the half-sizes ``cap_half (n,)``) to
    t_b, visiting the samples ``order_a`` of t_a in turn (a prefix of the scrambled order
    is allowed); ``jacobians`` (7.5) has one row per entry of ``order_a``, in that order;
    ``axes`` up to three hashed axes of the scaled coordinates.

    Also returns whether Omega is final: every manifold met (the search stopped early), or
    ``order_a`` held every sample of t_a. Otherwise the caller continues the search with the
    whole order: ``resume`` (a :class:`MatchState`, filled by the first call) carries on
    from the first sample not visited yet, so the two calls give the result of one full
    search without repeating the prefix.

    ``rates = (all (N_a, n, m), known (N_a,))``, indexed like ``order_a``, keeps the joint
    rates (7.7) of the samples visited between calls (the pairs of one t_a, and the second
    search after a first prefix): :func:`_half` fills them where ``known`` is False. None:
    fresh ones for this call."""
    if count_a == 0 or count_b == 0:
        return np.zeros((count_a, count_b), dtype=bool), True
    if rates is None:
        rates = rate_cache(len(u_a), u_a.shape[1], jacobians[2].shape[2])
    state = resume if resume is not None else MatchState()
    if state.hits is None:
        state.hits = (
            np.zeros((count_a, count_b), dtype=np.bool_),
            np.zeros(count_a, dtype=np.bool_),
            np.zeros(count_b, dtype=np.bool_),
        )
    f_theta, f_psi, f_t = (np.ascontiguousarray(x, dtype=float) for x in jacobians)
    hashed = np.full(3, -1, dtype=np.int64)
    hashed[: min(3, len(axes))] = np.asarray(axes, dtype=np.int64)[:3]
    final, state.start = _partial_omega(
        np.ascontiguousarray(u_a, dtype=float),
        np.ascontiguousarray(labels_a, dtype=np.int64),
        f_theta,
        f_psi,
        f_t,
        np.ascontiguousarray(dt, dtype=float),
        float(sigma_m),
        np.ascontiguousarray(scale, dtype=float),
        np.ascontiguousarray(cap_half, dtype=float),
        np.ascontiguousarray(u_b, dtype=float),
        np.ascontiguousarray(labels_b, dtype=np.int64),
        hashed,
        np.ascontiguousarray(order_a, dtype=np.int64),
        rates[0],
        rates[1],
        state.hits,
        state.start,
    )
    return state.hits[0], bool(final)


@dataclass
class MatchState:
    """Where a search of :func:`partial_omega` stopped: ``hits = (omega, row_hit, col_hit)``
    and the next visit ``start``."""

    hits: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    start: int = 0


def rate_cache(n_a: int, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Empty joint-rate store of :func:`partial_omega` for ``n_a`` samples."""
    return np.empty((n_a, n, m)), np.zeros(n_a, dtype=np.bool_)
