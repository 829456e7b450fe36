"""Gaussian Growth (6.3), Algorithm 3, batched. The serial pseudo-code (kept verbatim, slow, as
:func:`gaussian_growth_reference`) densifies one pending cell at a time. :func:`gaussian_growth`
runs the same rules on every pending cell at once, in rounds, so each round is one vectorised
map call. Where the batched version differs:

1. Order: all pending cells (or the first ``max_batch`` samples' worth, FIFO) are densified in
   the same round instead of one cell to completion; growth is breadth-first.
2. Each pending cell C gets ``Nc - count(C)`` attempts per round (the minimum that could fill
   it), doubled for every consecutive round in which none of C's attempts landed in C (up to
   ``max_boost`` times; the serial loop would keep trying C), all drawn with the sigma C had
   at the start of the round; the serial loop may shrink sigma between two of those attempts,
   and stops as soon as C is full, while the extra attempts of a round keep landing in (and
   growing) the neighbours of C.
3. The failure counter n_f is replayed after the round from the ordered outcomes of C's
   attempts (n_f = attempts since the last success in C, carrying over when none succeeded),
   and sigma is divided by omega once per n_f_max + 1 consecutive failures, as lines 8-11 do.
4. The "all neighbours filled" test (lines 6-7) runs once per round, before sampling.
5. Several samples of a round landing in the same cell are stored in sample order up to Nc;
   the rest are dropped (line 20), so a round can overshoot the attempts a cell needed.
6. Lines 12-15 are drawn by their law, not by trial (:func:`_gaussian_steps`): with
   P(q0) the probability that q0 + N(0, sigma_C^2) lies within the limits (a product of
   normal CDFs over the bounded coordinates, once per stored vector of C and round), the
   attempts of C pass line 15 independently with probability mean(P) over C's stored
   vectors (their positions drawn through geometric gaps, so failing attempts cost
   nothing); a passing attempt took q0 with probability P(q0) / sum(P), and its bounded
   coordinates are drawn from the normals truncated to the limits. The attempts that pass
   and their joint vectors have the same distribution as drawing q whole and rejecting it;
   a rejected attempt still counts as a sample and as a failure (n_f). Only the random
   stream differs (one counter-based stream per cell, so results do not depend on the
   thread count; a floor of 1e-12 on mean(P); truncated normals by an inverse CDF of
   relative error < 1.2e-9), plus the cost: ~90 % of the HyReCRo attempts of 6.5.1 fail at
   the limits. ``tests/kinematics/test_workspace_kernels.py`` compares this law with literal
   drawing and rejecting.
7. Safety nets the pseudo-code lacks: a time budget, a cancellation flag, and a cell whose
   sigma has shrunk below ``sigma_floor`` times its initial value is dropped (it can only be
   a cell whose stored points all sit where the map is discontinuous).

The test ``tests/kinematics/test_workspace.py`` shows both versions reach the same cells.
The per-round loops (lines 12-27) are compiled: :mod:`kinematics._workspace_kernels`.
"""

from __future__ import annotations

import time

import numpy as np

from kinematics import _workspace_kernels as _kernels
from kinematics._checks import check_int, check_number
from kinematics.workspace.classical import monte_carlo
from kinematics.workspace.database import _CellDatabase, _cut, _evaluate, _map, _Pace
from kinematics.workspace.result import WorkspaceResult, _neighbour_offsets
from kinematics.workspace.spaces import (
    GG_ROUND_S,
    CancelFn,
    CellGrid,
    GGParams,
    Problem,
    ProgressFn,
    SamplingSpace,
    Status,
    grid_from,
)


def seed_stage(
    problem: Problem,
    grid: CellGrid,
    params: GGParams,
    rng: np.random.Generator,
    *,
    deadline: float | None,
    cancel: CancelFn | None,
    progress: ProgressFn | None = None,
    pace: _Pace | None = None,
) -> tuple[_CellDatabase, int, int, bool]:
    """Stage 1 (6.4.1): classical MC until N_s valid points, stored in the database; batches
    sized by ``pace`` (a new one for ``deadline`` by default).

    Returns (database, samples, generated, cancelled)."""
    db = _CellDatabase(grid, params.Nc, problem.space.n)
    max_samples = params.max_seed_samples or 1000 * params.seeds
    pace = pace or _Pace(deadline)
    t0 = time.perf_counter()
    samples = generated = 0
    while generated < params.seeds and samples < max_samples:
        if cancel is not None and cancel():
            return db, samples, generated, True
        if deadline is not None and time.perf_counter() >= deadline:
            break
        k = min(max_samples - samples, max(4096, min(params.max_batch, 4 * params.seeds)))
        k = pace.limit(k)
        tc = time.perf_counter()
        q = problem.space.sample(rng, k, params.seed_beta)
        s, cells, p, qs, per = _evaluate(problem, q, grid)
        pace.record(k, time.perf_counter() - tc)
        nvalid = int(per.sum())
        if generated + nvalid > params.seeds:
            cut = _cut(per, params.seeds - generated)
            keep = s < cut
            s, cells, p, qs = s[keep], cells[keep], p[keep], qs[keep]
            nvalid = int(per[:cut].sum())
            k = cut
        samples += k
        generated += nvalid
        db.insert(cells, p, qs)
        if progress is not None:
            frac = 0.05 * min(1.0, generated / params.seeds)
            if deadline is not None:  # the share of the budget used so far
                frac = max(frac, (time.perf_counter() - t0) / max(deadline - t0, 1e-9))
            progress(min(frac, 0.999))
    return db, samples, generated, False


class _Neighbours:
    """Flat-index offsets of the 8/26 neighbours in a grid padded by one empty cell (for
    :func:`gaussian_growth_reference`)."""

    def __init__(self, grid: CellGrid) -> None:
        active = grid.active
        self.pshape = tuple(c + 2 if a else c for c, a in zip(grid.cells, active, strict=True))
        self.shift = np.array([1 if a else 0 for a in active])
        offs = np.array(_neighbour_offsets(active))
        strides = np.array([int(np.prod(self.pshape[i + 1 :])) for i in range(grid.d)])
        self.offsets = offs @ strides
        self.grid = grid

    def padded_index(self, flat: np.ndarray) -> np.ndarray:
        ijk = np.stack(np.unravel_index(flat, self.grid.cells), axis=-1) + self.shift
        return np.ravel_multi_index(tuple(ijk.T), self.pshape)

    def all_filled(self, occ_padded: np.ndarray, pidx: np.ndarray) -> np.ndarray:
        return occ_padded[pidx[:, None] + self.offsets[None, :]].all(axis=1)


def _gaussian_steps(
    db: _CellDatabase,
    rng: np.random.Generator,
    cur: np.ndarray,
    k: np.ndarray,
    sigma: np.ndarray,
    space: SamplingSpace,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lines 12-15 for ``k[r]`` attempts around cell ``cur[r]`` with sigma ``sigma[r] (n,)``:
    returns the joint vectors that pass the limit test (line 15), their positions among the
    attempts of their cell (ascending) and their rows (ascending).

    Drawn by their law rather than by trial. An attempt picks a stored vector q0 of its
    cell uniformly (line 12), and q0 + N(0, sigma^2) lies within the limits with probability
    P(q0) = prod_j [Phi((hi_j - q0_j) / sigma_j) - Phi((lo_j - q0_j) / sigma_j)] over the
    bounded coordinates. So the attempts of cell r pass independently with probability
    p_r = mean of P over its stored vectors: their positions are drawn as a Bernoulli(p_r)
    sequence through geometric gaps; a passing attempt picked q0 with probability
    proportional to P(q0), and draws every bounded coordinate from its normal truncated to
    the limits (inverse CDF), the periodic ones from the plain normal, then wrapped. This
    is exactly the law of drawing q whole and rejecting it at line 15; only the cost
    differs: ~85 % of HyReCRo attempts fail at the limits and now cost nothing. Compiled:
    :func:`kinematics._workspace_kernels.gaussian_steps` (one random stream per cell)."""
    seed = int(rng.integers(2**63))
    return _kernels.gaussian_steps(
        seed, cur, k, sigma, db.count, db.slots, db._q, space.lo, space.hi, space.periodic
    )


def gaussian_growth(
    problem: Problem,
    grid: CellGrid,
    params: GGParams | None = None,
    *,
    time_budget_s: float | None = None,
    max_points: int | None = None,
    seed: int | np.random.Generator = 0,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> WorkspaceResult:
    """GG (6.4): stage 1 seeds, then Algorithm 3 batched (differences in the module doc).

    Runs until no cell is pending, ``time_budget_s`` elapses (both stages), ``max_points``
    points are stored (checked once per round) or ``cancel()`` returns True; the partial
    database is returned in the last three cases (``status``).
    ``stats``: seed samples/points/seconds, rounds, cells dropped by the sigma floor.
    """
    params = params or GGParams()
    if time_budget_s is not None:
        check_number(time_budget_s, "time_budget_s", 0.0, 1e6, open_lo=True)
    if max_points is not None:
        check_int(max_points, "points", 1, 10**10)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    t0 = time.perf_counter()
    deadline = None if time_budget_s is None else t0 + time_budget_s
    pace = _Pace(deadline, slice_s=GG_ROUND_S)
    db, samples, generated, cancelled = seed_stage(
        problem, grid, params, rng, deadline=deadline, cancel=cancel, progress=progress, pace=pace
    )
    t_seed = time.perf_counter() - t0
    stats: dict[str, float] = {
        "seed_samples": samples,
        "seed_points": generated,
        "seed_seconds": t_seed,
    }
    if cancelled:
        return db.result(
            samples=samples, generated=generated, seconds=t_seed, method="gg",
            status="cancelled", stats=stats,
        )  # fmt: skip
    space, Nc = problem.space, params.Nc
    sigma_init = params.sigma_init_factor * space.span
    log_omega = np.log(params.omega)
    max_shrinks = np.ceil(-np.log(params.sigma_floor) / log_omega)
    offsets = np.array(_neighbour_offsets(grid.active), dtype=np.int64)  # (8 or 26, d)
    cells_arr = np.array(grid.cells, dtype=np.int64)
    filled = np.zeros(grid.size, dtype=np.int16)  # occupied neighbours (inside B) per cell
    nonempty = np.flatnonzero(db.count)
    _kernels.count_neighbours(filled, nonempty, cells_arr, offsets)
    shrinks = np.zeros(grid.size, dtype=np.int32)  # sigma_C = sigma_init / omega**shrinks
    nf = np.zeros(grid.size, dtype=np.int32)
    streak = np.zeros(grid.size, dtype=np.int64)  # rounds in a row without success in C
    pend = nonempty[db.count[nonempty] < Nc]  # FIFO list PC
    rounds = dropped = 0
    status: Status = "done"
    best = 0.05
    while pend.size:
        if cancel is not None and cancel():
            status = "cancelled"
            break
        if deadline is not None and time.perf_counter() >= deadline:
            status = "budget"
            break
        if max_points is not None and db.size >= max_points:
            status = "budget"
            break
        rounds += 1
        # Lines 6-7: drop cells whose neighbours all contain points (never on the faces of B).
        pend = pend[filled[pend] < offsets.shape[0]]
        if not pend.size:
            break
        need = (Nc - db.count[pend]) * np.minimum(np.left_shift(1, streak[pend]), params.max_boost)
        csum = np.cumsum(need)
        take = int(np.searchsorted(csum, pace.limit(params.max_batch), side="right")) or 1
        cur, rest = pend[:take], pend[take:]
        k = need[:take]
        # Lines 12-15 (limit rejection drawn by its law, see _gaussian_steps).
        tc = time.perf_counter()
        sigma = sigma_init * np.exp(-log_omega * shrinks[cur])[:, None]
        qi, pos, row = _gaussian_steps(db, rng, cur, k, sigma, space)
        samples += int(k.sum())
        pts, valid = _map(problem, qi, grid)  # lines 16-19
        # Lines 20-23 in sample order; cells receiving their first point join PC (21-22);
        # last[r]: the last attempt of row r that stored a point in its own cell (26-27).
        gen, newc, last = db.settle(pts, valid, qi, pos, row, cur, offsets, filled)
        pace.record(int(k.sum()), time.perf_counter() - tc)  # the whole round, per sample
        generated += gen
        # Replay n_f (lines 8-11, 26-27) from the ordered outcomes of each cell's attempts.
        fails = np.where(last >= 0, k - 1 - last, nf[cur] + k)
        streak[cur] = np.where(last >= 0, 0, np.minimum(streak[cur] + 1, 20))
        shrinks[cur] += (fails // (params.nf_max + 1)).astype(np.int32)
        nf[cur] = fails % (params.nf_max + 1)
        # Remove full cells (lines 24-25) and cells at the sigma floor; append new cells.
        keep = db.count[cur] < Nc
        floor = shrinks[cur] >= max_shrinks
        dropped += int(np.count_nonzero(keep & floor))
        cur = cur[keep & ~floor]
        rest = rest[db.count[rest] < Nc]
        pend = np.concatenate([rest, cur, newc[db.count[newc] < Nc]])
        if progress is not None:
            settled = int(np.count_nonzero(db.count)) - pend.size
            frac = 0.05 + 0.95 * settled / max(1, settled + pend.size)
            if deadline is not None:
                frac = max(frac, (time.perf_counter() - t0) / time_budget_s)  # type: ignore[operator]
            best = max(best, min(frac, 0.999))
            progress(best)
    stats.update({"rounds": rounds, "dropped_cells": dropped})
    return db.result(
        samples=samples,
        generated=generated,
        seconds=time.perf_counter() - t0,
        method="gg",
        status=status,
        stats=stats,
    )


def gaussian_growth_reference(
    problem: Problem,
    grid: CellGrid,
    params: GGParams | None = None,
    *,
    seed: int | np.random.Generator = 0,
    max_attempts: int = 10_000_000,
) -> WorkspaceResult:
    """Algorithm 3 exactly as printed, one attempt at a time (slow; for tests and reading).

    Stage 1 is :func:`seed_stage`. ``max_attempts`` bounds the total attempts.
    """
    params = params or GGParams()
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    t0 = time.perf_counter()
    db, samples, generated, _ = seed_stage(problem, grid, params, rng, deadline=None, cancel=None)
    space, Nc = problem.space, params.Nc
    sigma_init = params.sigma_init_factor * space.span
    nb = _Neighbours(grid)
    occ_p = np.zeros(int(np.prod(nb.pshape)), dtype=bool)
    occ_p[nb.padded_index(np.flatnonzero(db.count))] = True
    pc = [int(c) for c in np.flatnonzero(db.count) if db.count[c] < Nc]
    pending = set(pc)
    attempts = 0
    status: Status = "done"
    while pc and attempts < max_attempts:  # line 1
        C = pc.pop(0)  # line 2
        if C not in pending:
            continue
        sigma = sigma_init.copy()  # line 3
        n_f = 0  # line 4
        pC = nb.padded_index(np.array([C]))
        while db.count[C] < Nc and attempts < max_attempts:  # line 5
            if nb.all_filled(occ_p, pC)[0]:  # line 6
                break  # line 7
            if n_f > params.nf_max:  # line 8
                n_f = 0  # line 9
                sigma = sigma / params.omega  # line 10
            n_f += 1  # line 11
            q0 = db.pick(rng, np.array([C]))  # lines 12-13
            q = space.wrap(q0 + rng.standard_normal(q0.shape) * sigma)  # line 14
            attempts += 1
            samples += 1
            if not space.inside(q)[0]:  # line 15
                continue
            _, cells, p, qs, per = _evaluate(problem, q, grid)  # lines 16-19
            generated += int(per.sum())
            for j in range(cells.size):
                Cs = int(cells[j])
                if db.count[Cs] >= Nc:  # line 20
                    continue
                if db.count[Cs] == 0:  # lines 21-22
                    pc.append(Cs)
                    pending.add(Cs)
                    occ_p[nb.padded_index(np.array([Cs]))] = True
                db.insert(cells[j : j + 1], p[j : j + 1], qs[j : j + 1])  # line 23
                if db.count[Cs] >= Nc:  # lines 24-25
                    pending.discard(Cs)
                if Cs == C:  # lines 26-27
                    n_f = 0
        pending.discard(C)
    if pc and attempts >= max_attempts:
        status = "budget"
    return db.result(
        samples=samples,
        generated=generated,
        seconds=time.perf_counter() - t0,
        method="gg-serial",
        status=status,
    )


def warm_up() -> float:
    """Compile (or load from numba's on-disk cache) the engine's kernels on a tiny problem so
    that the first real job does not wait for the compiler (~15 s cold, ~0.5 s cached).
    Returns the seconds it took."""
    t0 = time.perf_counter()
    space = SamplingSpace([0.0, -np.pi], [1.0, np.pi], [False, True])

    def disc(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = q[:, :1] * np.stack([np.cos(q[:, 1]), np.sin(q[:, 1])], -1)
        return xy[:, None, :], np.ones((q.shape[0], 1), dtype=bool)

    grid = grid_from([-1.0, -1.0], [1.0, 1.0], [8, 8])
    gaussian_growth(Problem(space, disc, ("x", "y")), grid, GGParams(seeds=20, Nc=2), seed=0)
    monte_carlo(Problem(space, disc, ("x", "y")), grid, max_samples=100, seed=0)
    return time.perf_counter() - t0
