"""Compiled inner loops of the workspace engine (:mod:`kinematics.workspace`), with numba.

Why compiled: the GG benchmark of thesis 6.5.1 makes ~2e8 attempts and stores ~4e6 points in
~650 rounds; in numpy every attempt costs a dozen temporaries (truncated-normal draws by
inverse CDF, stable sorts to insert in order, fancy-indexed gathers), ~0.1 us each, which
alone took longer than the 20 s target. Here the same steps are plain loops:

* :func:`gaussian_steps`: lines 12-15 of Algorithm 3 for a round of pending cells, drawn by
  their law (see ``kinematics.workspace.growth._gaussian_steps``), in parallel over cells. Every
  cell draws from its own counter-based stream (splitmix64 of (round seed, cell row, stream)),
  so the result does not depend on the number of threads or on how prange splits the rows.
* :func:`settle`: lines 16-27 for a round's mapped samples, serial in sample order (the order
  is the rule: first come, first served, up to Nc per cell): cell location, storage, new
  cells and their neighbour counts (lines 6-7), the last success of each source cell.
* :func:`locate`, :func:`insert`, :func:`count_neighbours`: the same pieces for classical
  Monte Carlo and stage 1.

Pure functions of arrays (no robot, no GUI); numba compiles them on first use and caches the
machine code next to this file (``cache=True``). The thread-safe threading layer (OpenMP's
libgomp or TBB) is selected in :mod:`kinematics`, so two threads may run kernels at once.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import njit, prange

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
#: Rows (cells) per chunk of the parallel loops over cells.
CHUNK_ROWS = 64
_TWO53 = 1.0 / 9007199254740992.0
_SQRT1_2 = 0.7071067811865476


@njit(cache=True, inline="always")
def _mix(z: np.uint64) -> np.uint64:
    """splitmix64 finaliser (Steele, Lea & Flood 2014)."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def _uniform(state: np.uint64) -> tuple[float, np.uint64]:
    """A uniform in (0, 1) (never 0, so its log is finite) and the next state."""
    state = state + _GOLDEN
    return ((_mix(state) >> _S11) + 0.5) * _TWO53, state


@njit(cache=True, inline="always")
def _stream(seed: np.uint64, row: int, which: int) -> np.uint64:
    return _mix(seed ^ _mix(np.uint64(2 * row + which) * _GOLDEN + _GOLDEN))


@njit(cache=True, inline="always")
def _normal_pair(state: np.uint64) -> tuple[float, float, np.uint64]:
    """Two independent standard normals (Marsaglia's polar method) and the next state."""
    while True:
        u, state = _uniform(state)
        v, state = _uniform(state)
        u = 2.0 * u - 1.0
        v = 2.0 * v - 1.0
        w = u * u + v * v
        if 0.0 < w < 1.0:
            f = math.sqrt(-2.0 * math.log(w) / w)
            return u * f, v * f, state


@njit(cache=True, inline="always")
def _ndtr(x: float) -> float:
    return 0.5 * math.erfc(-x * _SQRT1_2)


_A = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
      -3.066479806614716e01, 2.506628277459239e00)  # fmt: skip
_B = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
      -1.328068155288572e01)  # fmt: skip
_C = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
      4.374664141464968e00, 2.938163982698783e00)  # fmt: skip
_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)


@njit(cache=True, inline="always")
def _ndtri(p: float) -> float:
    """Inverse of the standard normal CDF for p in (0, 1), Acklam's rational approximation
    (relative error < 1.15e-9: draws off by < 1e-8 sigma, far below the kinematics' rounding)."""
    if p < 0.02425:
        q = math.sqrt(-2.0 * math.log(p))
        return (((((_C[0] * q + _C[1]) * q + _C[2]) * q + _C[3]) * q + _C[4]) * q + _C[5]) / (
            (((_D[0] * q + _D[1]) * q + _D[2]) * q + _D[3]) * q + 1.0
        )
    if p > 1.0 - 0.02425:
        q = math.sqrt(-2.0 * math.log1p(-p))
        return -(((((_C[0] * q + _C[1]) * q + _C[2]) * q + _C[3]) * q + _C[4]) * q + _C[5]) / (
            (((_D[0] * q + _D[1]) * q + _D[2]) * q + _D[3]) * q + 1.0
        )
    q = p - 0.5
    t = q * q
    return (
        (((((_A[0] * t + _A[1]) * t + _A[2]) * t + _A[3]) * t + _A[4]) * t + _A[5])
        * q
        / (((((_B[0] * t + _B[1]) * t + _B[2]) * t + _B[3]) * t + _B[4]) * t + 1.0)
    )


@njit(cache=True, inline="always")
def _gap(p: float, state: np.uint64) -> tuple[int, np.uint64]:
    """Geometric(p) on {1, 2, ...} (trials up to the next success), capped at 2**62."""
    u, state = _uniform(state)
    if p >= 1.0:
        return 1, state
    g = 1.0 + math.floor(math.log(u) / math.log1p(-p))
    return (int(g) if g < 4.6e18 else 1 << 62), state


@njit(cache=True, parallel=True)
def _pass_probabilities(cur, cnt, first, sigma, slots, qstore, lo, hi, bounded, P, FA, FB):
    """P(q0) of every stored vector of every row (into ``P``), the row sums and the row means
    p_r (floored at 1e-12); ``FA``/``FB`` (pairs, n): the normal CDF at the lower/upper limit
    of each bounded coordinate."""
    p_cell = np.empty(cur.size)
    p_sum = np.empty(cur.size)
    for r in prange(cur.size):
        mass = 0.0
        for j in range(cnt[r]):
            i0 = slots[cur[r], j]
            pr = 1.0
            for c in bounded:
                s = sigma[r, c]
                fa = _ndtr((lo[c] - qstore[i0, c]) / s)
                fb = _ndtr((hi[c] - qstore[i0, c]) / s)
                FA[first[r] + j, c] = fa
                FB[first[r] + j, c] = fb
                pr *= fb - fa
            P[first[r] + j] = pr
            mass += pr
        p_sum[r] = mass
        p_cell[r] = min(max(mass / cnt[r], 1e-12), 1.0)
    return p_cell, p_sum


@njit(cache=True, inline="always")
def _next_pass(p: float, k: int, pos: int, state: np.uint64) -> tuple[int, np.uint64]:
    """Position of the next passing attempt after ``pos`` among ``k`` Bernoulli(p) attempts,
    or -1 when none is left."""
    g, state = _gap(p, state)
    return (pos + g if g < k - pos else -1), state


@njit(cache=True, parallel=True)
def _count_passes(seed, k, p_cell):
    n = np.zeros(k.size, dtype=np.int64)
    for r in prange(k.size):
        st = _stream(seed, r, 0)
        pos, st = _next_pass(p_cell[r], k[r], -1, st)
        while pos >= 0:
            n[r] += 1
            pos, st = _next_pass(p_cell[r], k[r], pos, st)
    return n


@njit(cache=True, parallel=True)
def _draw_passes(
    seed, cur, k, p_cell, p_sum, cnt, first, start, sigma, slots, qstore, lo, hi, periodic, P, FA, FB,
    out_q, out_pos, out_row,
):  # fmt: skip
    """The passing attempts of every row: position in the row, joint vector, row. Bounded
    coordinates from the normal truncated to the limits by inverse CDF, periodic ones from
    the plain normal, wrapped."""
    n = qstore.shape[1]
    for r in prange(k.size):
        st = _stream(seed, r, 0)  # the same gaps as _count_passes
        sq = _stream(seed, r, 1)
        spare, have = 0.0, False
        i = start[r]
        pos, st = _next_pass(p_cell[r], k[r], -1, st)
        while pos >= 0:
            # q0 with probability P(q0) / sum P (line 12 given line 15 passed).
            u, sq = _uniform(sq)
            u *= p_sum[r]
            pick = cnt[r] - 1
            acc = 0.0
            for j in range(cnt[r]):
                acc += P[first[r] + j]
                if u < acc:
                    pick = j
                    break
            i0 = slots[cur[r], pick]
            f = first[r] + pick
            for c in range(n):
                x0, sc = qstore[i0, c], sigma[r, c]
                if periodic[c]:
                    if have:
                        z, have = spare, False
                    else:
                        z, spare, sq = _normal_pair(sq)
                        have = True
                    span = hi[c] - lo[c]
                    x = x0 + sc * z - lo[c]
                    x -= span * math.floor(x / span)
                    out_q[i, c] = lo[c] + (x if x < span else 0.0)
                else:
                    u, sq = _uniform(sq)
                    x = x0 + sc * _ndtri(FA[f, c] + u * (FB[f, c] - FA[f, c]))
                    out_q[i, c] = min(max(x, lo[c]), hi[c])  # rounding only
            out_pos[i] = pos
            out_row[i] = r
            i += 1
            pos, st = _next_pass(p_cell[r], k[r], pos, st)


def gaussian_steps(
    seed: int,
    cur: np.ndarray,
    k: np.ndarray,
    sigma: np.ndarray,
    count: np.ndarray,
    slots: np.ndarray,
    qstore: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    periodic: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lines 12-15 for ``k[r]`` attempts around cell ``cur[r]`` (rows of ``sigma (rows, n)``):
    the joint vectors ``(m, n)`` that pass the limit test, their positions among the attempts
    of their row (ascending within a row) and their rows (ascending). ``count``/``slots``/``qstore``: the cell
    database (``qstore[slots[c, j]]`` is the j-th vector stored in cell c)."""
    cur = np.ascontiguousarray(cur, dtype=np.int64)
    k = np.ascontiguousarray(k, dtype=np.int64)
    cnt = count[cur].astype(np.int64)
    first = np.cumsum(cnt) - cnt
    bounded = np.flatnonzero(~periodic).astype(np.int64)
    P = np.empty(int(cnt.sum()))
    FA = np.empty((P.size, qstore.shape[1]))
    FB = np.empty_like(FA)
    useed = np.uint64(seed)
    with numba.parallel_chunksize(CHUNK_ROWS):  # rows differ widely in work: small chunks
        p_cell, p_sum = _pass_probabilities(cur, cnt, first, sigma, slots, qstore, lo, hi, bounded, P, FA, FB)
        npass = _count_passes(useed, k, p_cell)
    start = np.cumsum(npass) - npass
    m = int(npass.sum())
    q = np.empty((m, qstore.shape[1]))
    pos = np.empty(m, dtype=np.int64)
    row = np.empty(m, dtype=np.int64)
    with numba.parallel_chunksize(CHUNK_ROWS):
        _draw_passes(
            useed, cur, k, p_cell, p_sum, cnt, first, start, sigma, slots, qstore, lo, hi, periodic, P, FA,
            FB, q, pos, row,
        )  # fmt: skip
    return q, pos, row


@njit(cache=True, inline="always")
def _store(pt, qi, c, count, slots, store_pts, store_q, store_cell, size) -> int:
    """Append point ``pt`` with joints ``qi`` to cell c (which has room); the new size."""
    store_pts[size] = pt
    store_q[size] = qi
    store_cell[size] = c
    slots[c, count[c]] = size
    count[c] += 1
    return size + 1


@njit(cache=True, inline="always")
def _locate_one(pt, lo, hi, cells) -> int:
    flat = 0
    for a in range(cells.size):
        f = (pt[a] - lo[a]) / (hi[a] - lo[a]) * cells[a]
        if not (f >= 0.0 and f <= cells[a]):  # also False for NaN
            return -1
        flat = flat * cells[a] + min(int(math.floor(f)), cells[a] - 1)
    return flat


@njit(cache=True, parallel=True)
def locate(points, lo, hi, cells):
    """Flat (C-order) cell index ``(N,)`` of points ``(N, d)``; -1 outside the box (the max
    face is in), like ``CellGrid.locate``."""
    out = np.empty(points.shape[0], dtype=np.int64)
    for i in prange(points.shape[0]):
        out[i] = _locate_one(points[i], lo, hi, cells)
    return out


#: below this many points :func:`locate_serial` is used: a parallel launch costs more than the
#: loop (each launch wakes every OpenMP thread; on a loaded 2-core machine, ~8 ms a call for one
#: point, which made the one-sample-at-a-time ``gaussian_growth_reference`` take minutes)
LOCATE_PARALLEL_MIN = 4096


@njit(cache=True)
def locate_serial(points, lo, hi, cells):
    """:func:`locate` in one thread (for few points)."""
    out = np.empty(points.shape[0], dtype=np.int64)
    for i in range(points.shape[0]):
        out[i] = _locate_one(points[i], lo, hi, cells)
    return out


@njit(cache=True, inline="always")
def _add_neighbours(filled, c, cells, offsets) -> None:
    """filled[c'] += 1 for every neighbour c' of cell c inside the grid."""
    d = cells.size
    ijk = np.empty(d, dtype=np.int64)
    rest = c
    for a in range(d - 1, -1, -1):
        ijk[a] = rest % cells[a]
        rest //= cells[a]
    for o in range(offsets.shape[0]):
        flat = 0
        for a in range(d):
            j = ijk[a] + offsets[o, a]
            if j < 0 or j >= cells[a]:
                flat = -1
                break
            flat = flat * cells[a] + j
        if flat >= 0:
            filled[flat] += 1


@njit(cache=True)
def count_neighbours(filled, new_cells, cells, offsets) -> None:
    """Add newly occupied cells to the per-cell count of occupied neighbours (in place).
    Neighbours outside the grid are never counted, so a cell on the faces of B never has all
    ``offsets.shape[0]`` neighbours filled (they count as empty, as in the boundary of 6.2)."""
    for c in new_cells:
        _add_neighbours(filled, c, cells, offsets)


@njit(cache=True)
def settle(
    pts, valid, q, pos, row, cur, lo, hi, cells, offsets, count, slots, store_pts, store_q, store_cell,
    size, filled,
):  # fmt: skip
    """Lines 16-27 of Algorithm 3 for one round, in sample-then-mode order: every valid, finite
    point ``pts[i, m]`` inside B is stored in its cell if the cell holds fewer than Nc points
    (``slots.shape[1]``), with the joints ``q[i]``; a cell receiving its first point is
    returned as new and its neighbours' ``filled`` counts grow. ``pos[i]``/``row[i]``: attempt
    position and row (source cell ``cur[row]``) of sample i (ascending within a row).

    Returns (new database size, valid points generated in or out of B, new cells in order,
    position of the last attempt of each row that stored a point in its own cell or -1)."""
    N, M, d = pts.shape
    cap = slots.shape[1]
    last = np.full(cur.size, -1, dtype=np.int64)
    new = np.empty(N * M, dtype=np.int64)
    nnew = 0
    generated = 0
    for i in range(N):
        for m in range(M):
            if not valid[i, m]:
                continue
            finite = True
            for a in range(d):
                finite &= math.isfinite(pts[i, m, a])
            if not finite:
                continue
            generated += 1
            c = _locate_one(pts[i, m], lo, hi, cells)
            if c < 0 or count[c] >= cap:
                continue
            if count[c] == 0:
                new[nnew] = c
                nnew += 1
                _add_neighbours(filled, c, cells, offsets)
            size = _store(pts[i, m], q[i], c, count, slots, store_pts, store_q, store_cell, size)
            if c == cur[row[i]]:
                last[row[i]] = pos[i]
    return size, generated, new[:nnew].copy(), last


@njit(cache=True)
def insert(cells, pts, q, count, slots, store_pts, store_q, store_cell, size):
    """Store points in order, each cell up to its capacity (``slots.shape[1]``): writes the
    database arrays in place and returns (accepted mask, new size). The stores must have room
    for ``size + cells.size`` rows; ``cells`` must be >= 0."""
    cap = slots.shape[1]
    accepted = np.zeros(cells.size, dtype=np.bool_)
    for i in range(cells.size):
        c = cells[i]
        if count[c] >= cap:
            continue
        size = _store(pts[i], q[i], c, count, slots, store_pts, store_q, store_cell, size)
        accepted[i] = True
    return accepted, size
