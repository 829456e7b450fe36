"""Compiled GG kernels (kinematics._workspace_kernels): the law of lines 12-15, thread-count
independence, and the round bookkeeping of lines 16-27 against a plain Python replay."""

from __future__ import annotations

import numba
import numpy as np
from scipy import stats

from kinematics import _workspace_kernels as K

LO = np.array([0.0, -1.0, -np.pi])
HI = np.array([1.0, 2.0, np.pi])
PERIODIC = np.array([False, False, True])


def one_cell_database(q0s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A database with a single cell 0 holding the joint vectors ``q0s``."""
    count = np.array([len(q0s)], dtype=np.int32)
    slots = np.arange(len(q0s), dtype=np.int32)[None, :]
    return count, slots, np.ascontiguousarray(q0s, dtype=float)


def brute_force(rng: np.random.Generator, q0s: np.ndarray, sigma: np.ndarray, k: int) -> np.ndarray:
    """Lines 12-15 literally: q = q0 + N(0, sigma^2) with q0 picked uniformly, rejected when a
    bounded coordinate leaves its limits. Returns the passing vectors."""
    q = q0s[rng.integers(0, len(q0s), k)] + rng.standard_normal((k, 3)) * sigma
    ok = np.all((q[:, :2] >= LO[:2]) & (q[:, :2] <= HI[:2]), axis=1)
    q = q[ok]
    q[:, 2] = LO[2] + np.mod(q[:, 2] - LO[2], HI[2] - LO[2])
    return q


def test_gaussian_steps_have_the_law_of_drawing_and_rejecting() -> None:
    # Two stored vectors, one at a limit (half its draws fail there), one inside.
    q0s = np.array([[0.0, 0.5, 3.0], [0.6, 1.9, -1.0]])
    sigma = np.array([[0.3, 0.4, 0.5]])
    count, slots, store = one_cell_database(q0s)
    k = 400_000
    q, pos, row = K.gaussian_steps(
        7, np.array([0]), np.array([k]), sigma, count, slots, store, LO, HI, PERIODIC
    )
    ref = brute_force(np.random.default_rng(1), q0s, sigma[0], k)
    # pass probability: mean over q0 of prod Phi(...) (the exact value), vs brute force
    p_in = [
        np.prod(
            stats.norm.cdf((HI[:2] - a[:2]) / sigma[0, :2]) - stats.norm.cdf((LO[:2] - a[:2]) / sigma[0, :2])
        )
        for a in q0s
    ]
    exact = float(np.mean(p_in))
    se = np.sqrt(exact * (1 - exact) / k)
    assert abs(q.shape[0] / k - exact) < 5 * se
    assert abs(ref.shape[0] / k - exact) < 5 * se
    assert np.all(np.diff(pos) > 0) and pos[0] >= 0 and pos[-1] < k and np.all(row == 0)
    assert np.all((q[:, :2] >= LO[:2]) & (q[:, :2] <= HI[:2]))
    assert np.all((q[:, 2] >= LO[2]) & (q[:, 2] < HI[2]))
    # every coordinate has the brute-force distribution (two-sample Kolmogorov-Smirnov)
    for c in range(3):
        assert stats.ks_2samp(q[:, c], ref[:, c]).pvalue > 1e-3, c
    # and the pick of q0 follows P(q0) / sum P: the share of draws near the first vector
    near_first = np.mean(np.abs(q[:, 1] - 0.5) < np.abs(q[:, 1] - 1.9))
    assert abs(near_first - np.mean(np.abs(ref[:, 1] - 0.5) < np.abs(ref[:, 1] - 1.9))) < 0.01


def test_gaussian_steps_do_not_depend_on_the_thread_count() -> None:
    rng = np.random.default_rng(0)
    cells, cap = 500, 4
    count = rng.integers(1, cap + 1, cells).astype(np.int32)
    slots = np.arange(cells * cap, dtype=np.int32).reshape(cells, cap)
    store = LO + (HI - LO) * rng.random((cells * cap, 3))
    cur = rng.choice(cells, 300, replace=False)
    k = rng.integers(1, 200, cur.size)
    sigma = np.tile((HI - LO) / 6, (cur.size, 1)) * rng.uniform(0.1, 1, (cur.size, 1))
    before = numba.get_num_threads()
    try:
        outs = []
        for t in sorted({1, before}):
            numba.set_num_threads(t)
            outs.append(K.gaussian_steps(11, cur, k, sigma, count, slots, store, LO, HI, PERIODIC))
    finally:
        numba.set_num_threads(before)
    for a, b in zip(outs[0], outs[-1], strict=True):
        np.testing.assert_array_equal(a, b)
    q, pos, row = outs[0]
    assert np.all(np.diff(row) >= 0) and np.all(pos < k[row])
    # another seed gives other draws
    q2, _, _ = K.gaussian_steps(12, cur, k, sigma, count, slots, store, LO, HI, PERIODIC)
    assert q2.shape != q.shape or not np.array_equal(q2, q)


def python_settle(pts, valid, q, pos, row, cur, lo, hi, cells, cap, count):
    """Lines 16-27 one point at a time, in plain Python."""
    count = count.copy()
    stored, new, last, gen = [], [], np.full(cur.size, -1), 0
    for i in range(pts.shape[0]):
        for m in range(pts.shape[1]):
            p = pts[i, m]
            if not valid[i, m] or not np.all(np.isfinite(p)):
                continue
            gen += 1
            f = (p - lo) / (hi - lo) * cells
            if np.any(f < 0) or np.any(f > cells):
                continue
            c = int(np.ravel_multi_index(tuple(np.minimum(np.floor(f).astype(int), cells - 1)), tuple(cells)))
            if count[c] >= cap:
                continue
            if count[c] == 0:
                new.append(c)
            count[c] += 1
            stored.append((c, i))
            if c == cur[row[i]]:
                last[row[i]] = pos[i]
    return count, stored, new, last, gen


def test_settle_matches_a_plain_replay_and_counts_neighbours() -> None:
    rng = np.random.default_rng(5)
    lo, hi, cells = np.array([0.0, 0.0]), np.array([1.0, 1.0]), np.array([6, 5])
    cap, N, M = 3, 400, 2
    pts = rng.uniform(-0.1, 1.1, (N, M, 2))
    pts[rng.random((N, M)) < 0.05] = np.nan
    valid = rng.random((N, M)) < 0.8
    q = rng.random((N, 4))
    row = np.sort(rng.integers(0, 10, N))
    pos = np.zeros(N, dtype=np.int64)
    for r in range(10):
        sel = np.flatnonzero(row == r)
        pos[sel] = np.sort(rng.choice(1000, sel.size, replace=False))
    cur = rng.choice(30, 10, replace=False)
    count = np.zeros(30, dtype=np.int32)
    count[cur[:3]] = 1  # some source cells already hold a point
    slots = np.full((30, cap), -1, dtype=np.int32)
    slots[cur[:3], 0] = np.arange(3)
    store_pts, store_q, store_cell = (
        np.zeros((3 + N * M, 2)),
        np.zeros((3 + N * M, 4)),
        np.zeros(3 + N * M, np.int64),
    )
    offsets = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1) if a or b], dtype=np.int64)
    filled = np.zeros(30, dtype=np.int16)
    want_count, stored, want_new, want_last, want_gen = python_settle(
        pts, valid, q, pos, row, cur, lo, hi, cells, cap, count
    )
    size, gen, new, last = K.settle(
        pts,
        valid,
        q,
        pos,
        row,
        cur,
        lo,
        hi,
        cells,
        offsets,
        count,
        slots,
        store_pts,
        store_q,
        store_cell,
        3,
        filled,
    )
    np.testing.assert_array_equal(count, want_count)
    assert size == 3 + len(stored) and gen == want_gen
    assert new.tolist() == want_new and last.tolist() == want_last.tolist()
    for n, (c, i) in enumerate(stored):
        assert store_cell[3 + n] == c and np.array_equal(store_q[3 + n], q[i])
    # neighbour counts of the new cells: filled[c] = occupied 8-neighbours among the new cells
    occ = np.zeros(30, bool)
    occ[want_new] = True
    grid = occ.reshape(6, 5)
    pad = np.pad(grid, 1)
    want_filled = np.sum([np.roll(np.roll(pad, a, 0), b, 1) for a, b in offsets], axis=0)[1:-1, 1:-1]
    np.testing.assert_array_equal(filled.reshape(6, 5), want_filled)


def test_two_threads_may_launch_kernels_at_once() -> None:
    """Lab jobs run in threads: the threading layer must be thread-safe (OpenMP or TBB; numba's
    workqueue layer would abort the process here)."""
    import threading

    pts = np.random.default_rng(0).uniform(-1.2, 1.2, (50_000, 3))
    lo, hi, cells = np.full(3, -1.0), np.full(3, 1.0), np.array([20, 20, 20])
    want = K.locate(pts, lo, hi, cells)
    results: list[bool] = []

    def work() -> None:
        results.append(all(np.array_equal(K.locate(pts, lo, hi, cells), want) for _ in range(20)))

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [True, True, True]
    assert numba.threading_layer() in ("omp", "tbb")
    assert np.count_nonzero(want < 0) > 0 and np.all(want[np.all(np.abs(pts) < 1, axis=1)] >= 0)
