"""Classical Monte Carlo (6.1, 6.13): uniform or U-shaped beta samples of the joints, and
:func:`bounding_box`, a starting box B from a quick sample."""

from __future__ import annotations

import time

import numpy as np

from kinematics._checks import FieldError, check_int, check_number
from kinematics.workspace.checks import check_beta
from kinematics.workspace.database import _CellDatabase, _cut, _evaluate, _Pace
from kinematics.workspace.result import WorkspaceResult
from kinematics.workspace.spaces import CHUNK_S, CancelFn, CellGrid, Problem, ProgressFn, Status


def monte_carlo(
    problem: Problem,
    grid: CellGrid,
    *,
    beta: float | None = None,
    points: int | None = None,
    time_budget_s: float | None = None,
    capacity: int = 10,
    seed: int | np.random.Generator = 0,
    chunk: int = 200_000,
    max_samples: int | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> WorkspaceResult:
    """Classical Monte Carlo (Algorithm 2, 6.2-6.3): sample q by (6.1) with r uniform
    (``beta=None``) or beta(beta, beta) (6.13), map, keep valid points.

    Stops after ``points`` valid points (``generated``), or ``time_budget_s`` seconds, or
    ``max_samples`` samples, or cancellation, whichever comes first (at least one of the first
    three is required; with ``points`` alone, ``max_samples`` defaults to 1000 ``points`` so a
    map that never yields a valid point cannot hang). Every valid point counts as generated;
    the database stores up to ``capacity`` per cell (enough for cells reached and
    boundaries; the rest are only counted).
    """
    if points is None and time_budget_s is None and max_samples is None:
        raise FieldError("points", "give points, time_budget_s or max_samples")
    if beta is not None:
        check_beta(beta, "beta")
    if points is not None:
        check_int(points, "points", 1, 10**10)
    if time_budget_s is not None:
        check_number(time_budget_s, "time_budget_s", 0.0, 1e6, open_lo=True)
    check_int(capacity, "cell_capacity", 1, 1000)
    if time_budget_s is None and max_samples is None:
        max_samples = max(10**6, 1000 * int(points))  # type: ignore[arg-type]  # never hang
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    db = _CellDatabase(grid, capacity, problem.space.n)
    t0 = time.perf_counter()
    pace = _Pace(None if time_budget_s is None else t0 + time_budget_s, first=min(chunk, 4096))
    samples = generated = 0
    size = min(chunk, 4096)
    status: Status = "done"
    while True:
        if cancel is not None and cancel():
            status = "cancelled"
            break
        elapsed = time.perf_counter() - t0
        if time_budget_s is not None and elapsed >= time_budget_s:
            status = "budget" if points is not None else "done"
            break
        if points is not None and generated >= points:
            break
        if max_samples is not None and samples >= max_samples:
            status = "budget" if points is not None else "done"
            break
        k = size
        if points is not None and generated > 0:
            rate = generated / samples
            k = int(min(size, max(1024, 1.1 * (points - generated) / rate)))
        if max_samples is not None:
            k = min(k, max_samples - samples)
        k = pace.limit(k)
        tc = time.perf_counter()
        q = problem.space.sample(rng, k, beta)
        s, cells, p, qs, per = _evaluate(problem, q, grid)
        # adapt the chunk so one takes ~CHUNK_S (progress and cancellation stay responsive)
        dt = max(time.perf_counter() - tc, 1e-6)
        pace.record(k, dt)
        size = int(min(chunk, max(1024, min(4 * k, k * CHUNK_S / dt))))
        nvalid = int(per.sum())
        if points is not None and generated + nvalid > points:
            # Keep exactly `points` valid points: the first ones in sample order.
            cut = _cut(per, points - generated)
            keep = s < cut
            s, cells, p, qs = s[keep], cells[keep], p[keep], qs[keep]
            nvalid = int(per[:cut].sum())
            samples += cut
        else:
            samples += k
        generated += nvalid
        db.insert(cells, p, qs)
        if progress is not None:
            fr = [0.0]
            if points is not None:
                fr.append(generated / points)
            if time_budget_s is not None:
                fr.append((time.perf_counter() - t0) / time_budget_s)
            if max_samples is not None:
                fr.append(samples / max_samples)
            progress(min(1.0, max(fr)))
    method = "uniform" if beta is None else f"beta({beta:g})"
    return db.result(
        samples=samples,
        generated=generated,
        seconds=time.perf_counter() - t0,
        method=method,
        status=status,
    )


def bounding_box(
    problem: Problem, samples: int = 20_000, seed: int = 0, margin: float = 0.1, beta: float | None = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """A box around ``samples`` classical samples (beta-distributed by default, so the
    limits are represented), enlarged by ``margin`` of its size on every side: a starting B
    for a workspace whose extent is unknown. FieldError if no sample is valid."""
    check_int(samples, "samples", 1, 10_000_000)
    q = problem.space.sample(np.random.default_rng(seed), samples, beta)
    pts, valid = problem.map(q)
    valid = valid & np.all(np.isfinite(pts), axis=2)
    p = pts[valid]
    if p.shape[0] == 0:
        raise FieldError("box", f"no valid point among {samples} samples: give the box explicitly")
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = margin * np.maximum(hi - lo, 1e-6 * np.maximum(1.0, np.abs(hi)))
    return lo - pad, hi + pad
