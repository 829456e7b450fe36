"""Compiled inner loops of the barrier search (numba), each with a reference implementation
in plain numpy/scipy that ``tests/kinematics/test_barriers.py`` compares against.

- :func:`scaled_components`: the connected components of the box graph of Algorithm 6 (two
  samples adjacent when they differ by at most 1 along every scaled axis), by hashing the
  samples in unit cells over three axes and union-find; the same graph as the kd-tree
  ``query_pairs(1, p=inf)`` of :func:`kinematics.barriers.clustering.cluster_reference`.
- :func:`box_match`: Omega of Algorithm 7 (x of t_a matched with every y of t_b inside its
  box of per-axis half-sizes ``half[x]``), against t_b hashed in a grid over three axes.
- :func:`min_norm_rates`: (7.5)-(7.7), the minimum-norm dtheta/dt with the passive
  rates left free, by Gaussian elimination of [df/dtheta df/dpsi | -df/dt] (the numpy
  reference is the projector and pseudo-inverse of :func:`kinematics.barriers.matching.
  joint_rates_reference`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: relative pivot tolerance of the elimination in :func:`min_norm_rates`
PIVOT_TOL = 1e-10


@njit(cache=True)
def _find(parent: np.ndarray, i: int) -> int:
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def radix_argsort(keys: np.ndarray) -> np.ndarray:
    """Stable argsort of non-negative int64 ``keys`` (least significant digit first, 11 bits
    a pass): the order of ``np.argsort(keys, kind="stable")`` in O(N) per pass."""
    n = keys.shape[0]
    order = np.arange(n)
    if n == 0:
        return order
    top = keys.max()
    tmp = np.empty(n, dtype=np.int64)
    count = np.empty(2049, dtype=np.int64)
    shift = 0
    while shift == 0 or (top >> shift) > 0:
        count[:] = 0
        for i in range(n):
            count[((keys[order[i]] >> shift) & 2047) + 1] += 1
        for b in range(2048):
            count[b + 1] += count[b]
        for i in range(n):
            b = (keys[order[i]] >> shift) & 2047
            tmp[count[b]] = order[i]
            count[b] += 1
        order, tmp = tmp, order
        shift += 11
    return order


@njit(cache=True)
def _union_run(u: np.ndarray, parent: np.ndarray, p: int, start: int, stop: int) -> None:
    """Join the component of row p of ``u`` with those of the adjacent rows start .. stop - 1
    (the distance test is skipped for rows already in the component of p)."""
    rp = _find(parent, p)
    for q in range(start, stop):
        rq = _find(parent, q)
        if rq == rp:
            continue
        close = True
        for k in range(u.shape[1]):
            if abs(u[q, k] - u[p, k]) > 1.0 + 1e-12:
                close = False
                break
        if close:
            if rq < rp:
                parent[rp] = rq
                rp = rq
            else:
                parent[rq] = rp


@njit(cache=True)
def _one_root(parent: np.ndarray, start: int, stop: int) -> bool:
    """Rows start .. stop - 1 are all in one component."""
    r = _find(parent, start)
    for q in range(start + 1, stop):
        if _find(parent, q) != r:
            return False
    return True


@njit(cache=True)
def _any_close(u: np.ndarray, a0: int, a1: int, b0: int, b1: int) -> bool:
    """Some row of a0 .. a1 - 1 of ``u`` is adjacent to some row of b0 .. b1 - 1."""
    for p in range(a0, a1):
        for q in range(b0, b1):
            close = True
            for k in range(u.shape[1]):
                if abs(u[q, k] - u[p, k]) > 1.0 + 1e-12:
                    close = False
                    break
            if close:
                return True
    return False


@njit(cache=True)
def cell_keys(u: np.ndarray, hashed: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hash of the samples ``u (N, d)`` in cubic cells of side ``width`` over the three
    axes ``hashed`` (-1: no axis, a zero coordinate): the lowest cell ``lo (3,)``, the cells
    per axis ``dims (3,)`` and each sample's cell key ``(N,)``, numbered row by row from
    ``lo``."""
    n = u.shape[0]
    cells = np.zeros((n, 3), dtype=np.int64)
    for i in range(n):
        for k in range(3):
            if hashed[k] >= 0:
                cells[i, k] = int(np.floor(u[i, hashed[k]] / width))
    lo = np.empty(3, dtype=np.int64)
    dims = np.empty(3, dtype=np.int64)
    for k in range(3):
        lo[k] = cells[:, k].min()
        dims[k] = cells[:, k].max() - lo[k] + 1
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        keys[i] = ((cells[i, 0] - lo[0]) * dims[1] + (cells[i, 1] - lo[1])) * dims[2] + (cells[i, 2] - lo[2])
    return lo, dims, keys


@njit(cache=True)
def _components(u: np.ndarray, hashed: np.ndarray) -> tuple[int, np.ndarray]:
    """(count, labels) of the box graph of ``u (N, d)``, labels numbered in order of their
    first sample. The samples are hashed in cubic cells of side just above 1 over the three
    axes ``hashed`` (-1: no axis, a zero coordinate; two adjacent samples lie in the same or
    in neighbouring cells) and laid out cell by cell (radix sort of the cell keys); every
    pair of neighbouring cells is visited once (the cell itself and the 13 offsets whose
    first non-zero entry is +1), with union-find over the sorted positions."""
    n, d = u.shape
    dims, keys = cell_keys(u, hashed, 1.0 + 1e-9)[1:]
    order = radix_argsort(keys)
    us = np.empty((n, d))
    sk = np.empty(n, dtype=np.int64)
    for a in range(n):
        sk[a] = keys[order[a]]
        for k in range(d):
            us[a, k] = u[order[a], k]
    # open-addressing table: cell key -> first position in sorted order
    size = 1
    while size < 2 * n:
        size *= 2
    mask = size - 1
    t_keys = np.full(size, -1, dtype=np.int64)
    t_start = np.empty(size, dtype=np.int64)
    t_stop = np.empty(size, dtype=np.int64)
    for a in range(n):
        if a > 0 and sk[a] == sk[a - 1]:
            continue
        slot = (sk[a] * 2654435761) & mask
        while t_keys[slot] != -1:
            slot = (slot + 1) & mask
        t_keys[slot] = sk[a]
        t_start[slot] = a
        b = a + 1
        while b < n and sk[b] == sk[a]:
            b += 1
        t_stop[slot] = b
    parent = np.arange(n)
    a = 0
    while a < n:
        stop = a + 1
        while stop < n and sk[stop] == sk[a]:
            stop += 1
        for p in range(a, stop):
            _union_run(us, parent, p, p + 1, stop)
        single_a = _one_root(parent, a, stop)
        i = order[a]
        c0 = keys[i] // (dims[1] * dims[2])  # the cell of sample i, from its key
        c1 = (keys[i] // dims[2]) % dims[1]
        c2 = keys[i] % dims[2]
        for d0 in range(0, 2):
            for d1 in range(-1, 2):
                for d2 in range(-1, 2):
                    if d0 == 0 and (d1 < 0 or (d1 == 0 and d2 <= 0)):
                        continue
                    e0, e1, e2 = c0 + d0, c1 + d1, c2 + d2
                    if e0 >= dims[0] or e1 < 0 or e1 >= dims[1] or e2 < 0 or e2 >= dims[2]:
                        continue
                    key = (e0 * dims[1] + e1) * dims[2] + e2
                    slot = (key * 2654435761) & mask
                    while t_keys[slot] != -1 and t_keys[slot] != key:
                        slot = (slot + 1) & mask
                    if t_keys[slot] == -1:
                        continue
                    b0, b1 = t_start[slot], t_stop[slot]
                    if single_a and _one_root(parent, b0, b1):
                        # one component on each side: a single adjacent pair joins them
                        ra = _find(parent, a)
                        rb = _find(parent, b0)
                        if ra != rb and _any_close(us, a, stop, b0, b1):
                            parent[max(ra, rb)] = min(ra, rb)
                        continue
                    for p in range(a, stop):
                        _union_run(us, parent, p, b0, b1)
        a = stop
    # labels in the input order, numbered by first occurrence (line 5 of Algorithm 6)
    pos = np.empty(n, dtype=np.int64)
    for p in range(n):
        pos[order[p]] = p
    rank = np.full(n, -1, dtype=np.int64)
    labels = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        r = _find(parent, pos[i])
        if rank[r] < 0:
            rank[r] = count
            count += 1
        labels[i] = rank[r]
    return count, labels


@njit(cache=True)
def _widest_axes(u: np.ndarray) -> np.ndarray:
    """The (up to) three axes of ``u (N, d)`` of largest spread, ties to the lower axis
    (-1 for missing axes when d < 3)."""
    n, d = u.shape
    spread = np.empty(d)
    for k in range(d):
        lo = u[0, k]
        hi = u[0, k]
        for i in range(1, n):
            lo = min(lo, u[i, k])
            hi = max(hi, u[i, k])
        spread[k] = hi - lo
    hashed = np.full(3, -1, dtype=np.int64)
    taken = np.zeros(d, dtype=np.bool_)
    for h in range(min(3, d)):
        best = -1
        for k in range(d):
            if not taken[k] and (best < 0 or spread[k] > spread[best]):
                best = k
        taken[best] = True
        hashed[h] = best
    return hashed


@njit(cache=True)
def _scaled_components(theta: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    n, d = theta.shape
    u = np.empty((n, d))
    for i in range(n):
        for k in range(d):
            u[i, k] = theta[i, k] / scale[k]
    count, labels = _components(u, _widest_axes(u))
    return u, count, labels


def scaled_components(theta: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    """``u = theta / scale`` and the (count, labels) of the box graph of ``u (N, n)``, labels
    numbered in order of their first sample (line 5 of Algorithm 6). The cells are laid over
    the three axes of largest spread (fewest samples per cell)."""
    theta = np.ascontiguousarray(theta, dtype=float)
    if len(theta) == 0:
        return theta.copy(), 0, np.zeros(0, dtype=np.int64)
    u, count, labels = _scaled_components(theta, np.ascontiguousarray(scale, dtype=float))
    return u, int(count), labels


@njit(cache=True)
def match_box(
    x: np.ndarray,
    h: np.ndarray,
    la: int,
    axes: np.ndarray,
    grid: tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    hits: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> int:
    """One box of Algorithm 7: ``omega[la, labels_b[j]]`` is set for every sample y_j of t_b
    with |y_j - x| <= h along every axis, looked up in the cells of the hash of t_b that the
    box overlaps. ``axes (3,)``: the hashed axes, -1 for an absent one; ``grid``: ``(width,
    lo, dims, sorted_keys, order_b, u_b, labels_b)``, cells ``width`` wide from ``lo``,
    ``dims`` per axis, ``sorted_keys`` the cell keys of ``u_b[order_b]`` (:func:`cell_keys`);
    ``hits``: ``(omega, row_hit, col_hit)``. Marks the row and the columns hit and returns
    how many of them were hit for the first time."""
    width, lo, dims, sorted_keys, order_b, u_b, labels_b = grid
    omega, row_hit, col_hit = hits
    d = u_b.shape[1]
    n_b = sorted_keys.shape[0]
    c_lo = np.zeros(3, dtype=np.int64)
    c_hi = np.zeros(3, dtype=np.int64)
    for k in range(3):
        if axes[k] < 0:
            continue
        xk, hk = x[axes[k]], h[axes[k]]
        c_lo[k] = max(int(np.floor((xk - hk - 1e-12) / width)) - lo[k], 0)
        c_hi[k] = min(int(np.floor((xk + hk + 1e-12) / width)) - lo[k], dims[k] - 1)
        if c_hi[k] < c_lo[k]:
            return 0
    covered = 0
    for c0 in range(c_lo[0], c_hi[0] + 1):
        for c1 in range(c_lo[1], c_hi[1] + 1):
            for c2 in range(c_lo[2], c_hi[2] + 1):
                key = (c0 * dims[1] + c1) * dims[2] + c2
                jj = np.searchsorted(sorted_keys, key)
                while jj < n_b and sorted_keys[jj] == key:
                    j = order_b[jj]
                    lb = labels_b[j]
                    if not omega[la, lb]:
                        inside = True
                        k = 0
                        while inside and k < d:
                            inside = abs(u_b[j, k] - x[k]) <= h[k] + 1e-12
                            k += 1
                        if inside:
                            omega[la, lb] = True
                            if not row_hit[la]:
                                row_hit[la] = True
                                covered += 1
                            if not col_hit[lb]:
                                col_hit[lb] = True
                                covered += 1
                    jj += 1
    return covered


@njit(cache=True)
def _match(
    u_a: np.ndarray,
    half: np.ndarray,
    labels_a: np.ndarray,
    u_b: np.ndarray,
    labels_b: np.ndarray,
    keys: np.ndarray,
    lo: np.ndarray,
    dims: np.ndarray,
    width: float,
    order_a: np.ndarray,
    full: bool,
    omega: np.ndarray,
) -> None:
    """Algorithm 7 over the samples ``order_a`` of t_a (``u_b``, ``labels_b`` sorted by their
    cell ``keys``; the first three axes are the hashed ones)."""
    count_a, count_b = omega.shape
    row_hit = np.zeros(count_a, dtype=np.bool_)
    col_hit = np.zeros(count_b, dtype=np.bool_)
    axes = np.arange(3)
    grid = (width, lo, dims, keys, np.arange(keys.shape[0]), u_b, labels_b)
    hits = (omega, row_hit, col_hit)
    uncovered = count_a + count_b
    for ii in range(u_a.shape[0]):
        if not full and uncovered == 0:
            return
        i = order_a[ii]
        uncovered -= match_box(u_a[i], half[i], labels_a[i], axes, grid, hits)


def box_match(
    u_a: np.ndarray,
    half: np.ndarray,
    labels_a: np.ndarray,
    count_a: int,
    u_b: np.ndarray,
    labels_b: np.ndarray,
    count_b: int,
    axes: tuple[int, ...] = (0, 1, 2),
    full: bool = True,
) -> np.ndarray:
    """Omega ``(count_a, count_b)``: manifold labels_a[x] meets labels_b[y] when |y - x| <=
    half[x] along every axis (scaled samples ``u_a (N_a, n)``, ``u_b (N_b, n)``).

    The samples of t_b are hashed in a grid of cubic cells over up to three of their axes
    (``axes``; choose axes that are not functions of each other, e.g. not cos and sin of one
    angle), cells about twice the typical box half-size, so a box visits only the few cells
    it overlaps.

    With ``full=False`` the search stops as soon as every manifold of t_a meets one of t_b and
    every manifold of t_b is met (the samples of t_a are visited in a scrambled order so that
    all manifolds are reached early): Omega is then partial, but which manifolds vanish or are
    created (empty rows and columns) is the same as with the full search."""
    omega = np.zeros((count_a, count_b), dtype=np.bool_)
    if count_a == 0 or count_b == 0:
        return omega
    axes = tuple(axes)[:3]
    perm = list(axes) + [k for k in range(u_a.shape[1]) if k not in axes]
    pad = 3 - len(axes)
    u_a = np.concatenate(
        [u_a[:, perm[: len(axes)]], np.zeros((len(u_a), pad)), u_a[:, perm[len(axes) :]]], axis=1
    )
    u_b = np.concatenate(
        [u_b[:, perm[: len(axes)]], np.zeros((len(u_b), pad)), u_b[:, perm[len(axes) :]]], axis=1
    )
    half = np.concatenate(
        [half[:, perm[: len(axes)]], np.zeros((len(half), pad)), half[:, perm[len(axes) :]]], axis=1
    )
    width = max(1.0, 2.0 * float(np.percentile(half[:, :3].max(axis=1), 90)))
    cells = np.floor(u_b[:, :3] / width).astype(np.int64)
    lo = cells.min(axis=0)
    dims = cells.max(axis=0) - lo + 1
    rel = cells - lo
    keys = (rel[:, 0] * dims[1] + rel[:, 1]) * dims[2] + rel[:, 2]
    order = np.argsort(keys, kind="stable")
    _match(
        np.ascontiguousarray(u_a, dtype=float),
        np.ascontiguousarray(half, dtype=float),
        np.ascontiguousarray(labels_a, dtype=np.int64),
        np.ascontiguousarray(u_b[order], dtype=float),
        np.ascontiguousarray(labels_b[order], dtype=np.int64),
        np.ascontiguousarray(keys[order]),
        lo.astype(np.int64),
        dims.astype(np.int64),
        width,
        scrambled(len(u_a)),
        full,
        omega,
    )
    return omega


def scrambled(n: int) -> np.ndarray:
    """A fixed permutation of range(n) that spreads consecutive indices (a multiplicative
    stride coprime with n)."""
    stride = int(n * 0.6180339887) | 1
    while np.gcd(stride, n) != 1:
        stride += 2
    return (np.arange(n, dtype=np.int64) * stride) % max(n, 1)


@njit(cache=True)
def _solve_small(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """x = a^-1 b in place (``a``, ``b`` overwritten) for a small symmetric positive
    semi-definite ``a`` (Gaussian elimination with partial pivoting; a zero pivot drops that
    unknown)."""
    r = a.shape[0]
    m = b.shape[1]
    for j in range(r):
        best = j
        for i in range(j + 1, r):
            if abs(a[i, j]) > abs(a[best, j]):
                best = i
        if best != j:
            for k in range(r):
                tmp = a[j, k]
                a[j, k] = a[best, k]
                a[best, k] = tmp
            for k in range(m):
                tmp = b[j, k]
                b[j, k] = b[best, k]
                b[best, k] = tmp
        if abs(a[j, j]) <= 1e-300:
            continue
        for i in range(j + 1, r):
            f = a[i, j] / a[j, j]
            for k in range(j, r):
                a[i, k] -= f * a[j, k]
            for k in range(m):
                b[i, k] -= f * b[j, k]
    for j in range(r - 1, -1, -1):
        for k in range(m):
            x[j, k] = 0.0
        if abs(a[j, j]) <= 1e-300:
            continue
        for k in range(m):
            acc = b[j, k]
            for i in range(j + 1, r):
                acc -= a[j, i] * x[i, k]
            x[j, k] = acc / a[j, j]


@njit(cache=True)
def rate_one(
    f_theta: np.ndarray,
    f_psi: np.ndarray,
    f_t: np.ndarray,
    s: int,
    w: np.ndarray,
    pivot_col: np.ndarray,
    is_pivot: np.ndarray,
    null: np.ndarray,
    x: np.ndarray,
    gram_all: np.ndarray,
    rhs_all: np.ndarray,
    coef_all: np.ndarray,
    out: np.ndarray,
) -> None:
    """(7.7) for sample ``s`` into ``out (n, m)``; the other arrays are work space of the
    shapes :func:`rate_work` allocates."""
    _, n_eq, n = f_theta.shape
    p = f_psi.shape[2]
    m = f_t.shape[2]
    cols = n + p
    scale = 0.0
    for i in range(n_eq):
        for j in range(n):
            w[i, j] = f_theta[s, i, j]
            scale = max(scale, abs(w[i, j]))
        for j in range(p):
            w[i, n + j] = f_psi[s, i, j]
            scale = max(scale, abs(w[i, n + j]))
        for j in range(m):
            w[i, cols + j] = -f_t[s, i, j]
    tol = PIVOT_TOL * max(scale, 1e-300)
    # reduced row echelon form, partial pivoting column by column
    row = 0
    for j in range(cols):
        is_pivot[j] = False
        if row == n_eq:
            continue
        best = row
        for i in range(row + 1, n_eq):
            if abs(w[i, j]) > abs(w[best, j]):
                best = i
        if abs(w[best, j]) <= tol:
            continue
        if best != row:
            for k in range(cols + m):
                tmp = w[row, k]
                w[row, k] = w[best, k]
                w[best, k] = tmp
        piv = w[row, j]
        for k in range(cols + m):
            w[row, k] /= piv
        for i in range(n_eq):
            if i != row and w[i, j] != 0.0:
                f = w[i, j]
                for k in range(cols + m):
                    w[i, k] -= f * w[row, k]
        pivot_col[row] = j
        is_pivot[j] = True
        row += 1
    rank = row
    # particular solutions (free variables zero) and the null basis
    for j in range(cols):
        for c in range(m):
            x[j, c] = 0.0
    for i in range(rank):
        for c in range(m):
            x[pivot_col[i], c] = w[i, cols + c]
    r = 0
    for f in range(cols):
        if is_pivot[f]:
            continue
        for j in range(cols):
            null[r, j] = 0.0
        null[r, f] = 1.0
        for i in range(rank):
            null[r, pivot_col[i]] = -w[i, f]
        r += 1
    # minimum norm in theta: subtract the projection of x_theta on span(null_theta)
    if r > 0:
        gram = gram_all[:r, :r]
        rhs = rhs_all[:r]
        coef = coef_all[:r]
        for a in range(r):
            for b in range(r):
                acc = 0.0
                for j in range(n):
                    acc += null[a, j] * null[b, j]
                gram[a, b] = acc
            for c in range(m):
                acc = 0.0
                for j in range(n):
                    acc += null[a, j] * x[j, c]
                rhs[a, c] = acc
        _solve_small(gram, rhs, coef)
        for j in range(n):
            for c in range(m):
                acc = 0.0
                for a in range(r):
                    acc += null[a, j] * coef[a, c]
                out[j, c] = x[j, c] - acc
    else:
        for j in range(n):
            for c in range(m):
                out[j, c] = x[j, c]


@njit(cache=True)
def rate_work(
    n_eq: int, n: int, p: int, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Work space of :func:`rate_one`."""
    cols = n + p
    return (
        np.empty((n_eq, cols + m)),
        np.empty(n_eq, dtype=np.int64),
        np.empty(cols, dtype=np.bool_),
        np.empty((cols, cols)),
        np.empty((cols, m)),
        np.zeros((cols, cols)),
        np.zeros((cols, m)),
        np.zeros((cols, m)),
    )


@njit(cache=True)
def _rates(f_theta: np.ndarray, f_psi: np.ndarray, f_t: np.ndarray, out: np.ndarray) -> None:
    N, n_eq, n = f_theta.shape
    w, pivot_col, is_pivot, null, x, gram, rhs, coef = rate_work(n_eq, n, f_psi.shape[2], f_t.shape[2])
    for s in range(N):
        rate_one(f_theta, f_psi, f_t, s, w, pivot_col, is_pivot, null, x, gram, rhs, coef, out[s])


def min_norm_rates(f_theta: np.ndarray, f_psi: np.ndarray, f_t: np.ndarray) -> np.ndarray:
    """dtheta/dt ``(N, n, m)`` of (7.7) from the Jacobians of (7.5)."""
    N, _, n = f_theta.shape
    out = np.empty((N, n, f_t.shape[2]))
    if N:
        _rates(
            np.ascontiguousarray(f_theta, dtype=float),
            np.ascontiguousarray(f_psi, dtype=float),
            np.ascontiguousarray(f_t, dtype=float),
            out,
        )
    return out
