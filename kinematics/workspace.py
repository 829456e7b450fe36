"""Workspaces by sampling (thesis ch. 6): classical Monte Carlo and Gaussian Growth (GG).

Robot-agnostic and pure numpy: a workspace :class:`Problem` is a sampling space (the joint
coordinates q, or the independent ones q_ind of 6.5.2.2) plus a batch map
``q (N, n) -> (points (N, m, d), valid (N, m))`` giving, for each sample, its m candidate
task-space points (one per assembly mode; m = 1 for HyReCRo's H+ mode) and whether each one
satisfies every constraint (real FK, joint limits of dependent joints, no collision, narrow
orientation inequalities 6.16, ...). The map is built by ``robots/`` (``Robot.workspace_problem``);
nothing here knows a robot.

Cell database (6.4.1, fig. 6.7): a box B split into ``cells = (nx, ny[, nz])`` equal cells;
each cell stores up to ``Nc`` points and the joint vectors that produced them (first come,
first served). Axes with a single cell are not discretised (the planar slab of 6.5.2.1), so
neighbourhoods (fig. 6.1b) are the 8 (2 active axes) or 26 (3 active axes) surrounding cells.
Neighbours outside B count as empty, so the faces of B that cut the workspace show up as
boundary.

Sampling (6.1, 6.13): bounded coordinates ``q = q_min + (q_max - q_min) r`` with r uniform or
U-shaped beta(beta, beta); unbounded revolute coordinates (6.2.1.1) always uniform, and
wrapped into ``[q_min, q_max)`` after Gaussian steps.

Gaussian Growth, Algorithm 3, batched. The serial pseudo-code (kept verbatim, slow, as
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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import product
from typing import Literal

import numpy as np

from kinematics import _workspace_kernels as _kernels
from kinematics._checks import FieldError, check_int, check_number

#: ``q (N, n) -> (points (N, m, d), valid (N, m))``
WorkspaceMap = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
ProgressFn = Callable[[float], None]
CancelFn = Callable[[], bool]

#: Largest cell database (cells x Nc slots) accepted, to keep memory bounded (~0.4 GB).
MAX_SLOTS = 100_000_000
#: Largest number of cells in a box.
MAX_CELLS = 8_000_000
#: Target duration of one classical Monte Carlo chunk (seconds).
CHUNK_S = 0.25
#: Longest GG round (seconds) when no deadline is nearer (rounds have a fixed overhead).
GG_ROUND_S = 1.0

Status = Literal["done", "budget", "cancelled"]


# ----------------------------------------------------------------------------- spaces


@dataclass(frozen=True)
class SamplingSpace:
    """The coordinates sampled: limits ``lo``, ``hi`` ``(n,)`` and which ones are unbounded
    revolute joints (``periodic``; their limits are one turn, not true limits, 6.2.1.1)."""

    lo: np.ndarray
    hi: np.ndarray
    periodic: np.ndarray
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        lo = np.array(self.lo, dtype=float).reshape(-1)
        hi = np.array(self.hi, dtype=float).reshape(-1)
        per = np.zeros(lo.shape, bool) if self.periodic is None else np.array(self.periodic, bool)
        if lo.shape != hi.shape or per.shape != lo.shape or lo.size == 0:
            raise FieldError("space", "lo, hi and periodic must have the same length n >= 1")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise FieldError("space", "limits must be finite")
        if np.any(hi <= lo):
            raise FieldError("space", "every upper limit must exceed its lower limit")
        names = tuple(self.names) or tuple(f"q{i + 1}" for i in range(lo.size))
        if len(names) != lo.size:
            raise FieldError("space", "one name per coordinate")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "periodic", per)
        object.__setattr__(self, "names", names)

    @property
    def n(self) -> int:
        return int(self.lo.size)

    @property
    def span(self) -> np.ndarray:
        """Delta q_k = q_max - q_min (2 pi for a full turn), used for sigma_init (6.5.1)."""
        return self.hi - self.lo

    def sample(self, rng: np.random.Generator, count: int, beta: float | None = None) -> np.ndarray:
        """``(count, n)`` samples by (6.1): r uniform (``beta=None``) or beta(beta, beta) (6.13)
        for bounded coordinates; periodic ones always uniform."""
        r = rng.random((count, self.n))
        if beta is not None and beta != 1.0:
            bounded = ~self.periodic
            if np.any(bounded):
                r[:, bounded] = rng.beta(beta, beta, size=(count, int(bounded.sum())))
        return self.lo + self.span * r

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """A copy of ``q`` with periodic coordinates wrapped into ``[lo, hi)``."""
        return self._wrap(q.copy())

    def _wrap(self, q: np.ndarray) -> np.ndarray:
        """In place (engine-internal arrays only)."""
        for j in np.flatnonzero(self.periodic):
            q[:, j] = self.lo[j] + np.mod(q[:, j] - self.lo[j], self.span[j])
        return q

    def inside(self, q: np.ndarray) -> np.ndarray:
        """bool ``(N,)``: bounded coordinates within their limits (line 15 of Algorithm 3)."""
        ok = np.ones(q.shape[0], dtype=bool)
        for j in np.flatnonzero(~self.periodic):
            col = q[:, j]
            ok &= (col >= self.lo[j]) & (col <= self.hi[j])
        return ok


@dataclass(frozen=True)
class CellGrid:
    """Box B = [lo, hi] split into ``cells`` equal cells per axis (fig. 6.1a)."""

    lo: np.ndarray
    hi: np.ndarray
    cells: tuple[int, ...]

    def __post_init__(self) -> None:
        lo = np.array(self.lo, dtype=float).reshape(-1)
        hi = np.array(self.hi, dtype=float).reshape(-1)
        if lo.size not in (2, 3) or hi.shape != lo.shape:
            raise FieldError("box.max", "box.min and box.max must both have 2 or 3 entries")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise FieldError("box", "limits must be finite")
        if np.any(hi <= lo):
            raise FieldError("box.max", "every entry must exceed box.min")
        cells = tuple(self.cells)
        if len(cells) != lo.size:
            raise FieldError("box.cells", f"must have {lo.size} entries like box.min")
        for c in cells:
            if isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 1:
                raise FieldError("box.cells", "entries must be integers >= 1")
        cells = tuple(int(c) for c in cells)
        if int(np.prod(cells)) > MAX_CELLS:
            raise FieldError("box.cells", f"at most {MAX_CELLS} cells in total")
        if sum(c > 1 for c in cells) < 1:
            raise FieldError("box.cells", "at least one axis must have more than one cell")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "cells", cells)

    @property
    def d(self) -> int:
        return int(self.lo.size)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.cells

    @property
    def size(self) -> int:
        return int(np.prod(self.cells))

    @property
    def cell_size(self) -> np.ndarray:
        return (self.hi - self.lo) / np.array(self.cells)

    @property
    def active(self) -> np.ndarray:
        """Axes split into more than one cell (the others are not discretised)."""
        return np.array(self.cells) > 1

    def locate(self, points: np.ndarray) -> np.ndarray:
        """Flat cell index ``(N,)`` of points ``(N, d)``; -1 outside B (the max face is in)."""
        pts = np.ascontiguousarray(points, dtype=float)
        return _kernels.locate(pts, self.lo, self.hi, np.array(self.cells, dtype=np.int64))

    def centers(self, flat: np.ndarray) -> np.ndarray:
        """Centres ``(k, d)`` of cells with flat indices ``flat``."""
        ijk = np.stack(np.unravel_index(np.asarray(flat, dtype=np.int64), self.cells), axis=-1)
        return self.lo + (ijk + 0.5) * self.cell_size

    def layer(self, axis: int, value: float) -> int:
        """Index along ``axis`` of the layer of cells containing the plane ``x_axis = value``."""
        if not 0 <= axis < self.d:
            raise FieldError("slice.axis", f"must be in [0, {self.d - 1}]")
        if not self.lo[axis] <= value <= self.hi[axis]:
            raise FieldError("slice.value", f"must lie in [{self.lo[axis]}, {self.hi[axis]}]")
        k = int((value - self.lo[axis]) / self.cell_size[axis])
        return min(k, self.cells[axis] - 1)


@dataclass(frozen=True)
class Problem:
    """What to sample (``space``), how samples map to task-space points (``map``) and the
    names of the task-space axes (``axes``, length d = the box dimension).

    ``collides``: optional extra constraint ``(q (k, n), points (k, d)) -> bool (k,)``
    evaluated only on the points the map found valid (line 17 of Algorithm 3), for maps that
    do not check collisions themselves (a robot's map usually does, via ``Robot.collides``).
    """

    space: SamplingSpace
    map: WorkspaceMap
    axes: tuple[str, ...]
    collides: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None


@dataclass(frozen=True)
class GGParams:
    """Parameters of GG (6.4, defaults of the benchmark 6.5.1).

    seeds: N_s valid seed points of stage 1; seed_beta: beta of the seed sampling (None =
    uniform); Nc: points per cell; nf_max: consecutive failures before sigma /= omega;
    sigma_init_factor: sigma_init = factor * Delta q (1/6 in 6.5.1); max_batch: samples per
    round; max_boost: most attempts per round of a cell that keeps failing, in multiples of its
    need (``max_boost=1`` keeps the minimal count); max_seed_samples:
    stage 1 gives up after this many samples (None = 1000 N_s);
    sigma_floor: drop a cell whose sigma fell below this fraction of sigma_init.
    """

    seeds: int = 10_000
    seed_beta: float | None = 0.1
    Nc: int = 10
    nf_max: int = 10
    omega: float = 1.01
    sigma_init_factor: float = 1.0 / 6.0
    max_batch: int = 400_000
    max_boost: int = 64
    max_seed_samples: int | None = None
    sigma_floor: float = 1e-9

    def __post_init__(self) -> None:
        _check_int(self.seeds, "gg.seeds", 1, 10_000_000)
        if self.seed_beta is not None:
            check_beta(self.seed_beta, "gg.seed_beta")
        _check_int(self.Nc, "gg.Nc", 1, 1000)
        _check_int(self.nf_max, "gg.nf_max", 0, 1_000_000)
        _check_float(self.omega, "gg.omega", 1.0, 100.0, open_lo=True)
        _check_float(self.sigma_init_factor, "gg.sigma_init_factor", 0.0, 10.0, open_lo=True)
        _check_int(self.max_batch, "gg.max_batch", 1, 50_000_000)
        _check_int(self.max_boost, "gg.max_boost", 1, 1_000_000)
        if self.max_seed_samples is not None:
            _check_int(self.max_seed_samples, "gg.max_seed_samples", 1, 10**12)
        _check_float(self.sigma_floor, "gg.sigma_floor", 0.0, 1.0, open_lo=True)


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class WorkspaceResult:
    """A computed workspace: stored points ``(P, d)``, their joint vectors ``(P, n)`` and
    cells ``(P,)``; per-cell counts ``(cells,)``; ``samples`` joint vectors evaluated,
    ``generated`` valid task-space points produced (in or out of B, stored or not)."""

    grid: CellGrid
    points: np.ndarray
    joints: np.ndarray
    cell: np.ndarray
    counts: np.ndarray
    samples: int
    generated: int
    seconds: float
    method: str
    status: Status
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def occupied(self) -> np.ndarray:
        """bool grid shaped ``grid.cells``: reachable cells."""
        return (self.counts > 0).reshape(self.grid.cells)

    @property
    def boundary(self) -> np.ndarray:
        """bool grid: non-empty cells with an empty neighbour (6.2)."""
        return boundary_mask(self.occupied)

    @property
    def cells_reached(self) -> int:
        return int(np.count_nonzero(self.counts))

    @property
    def boundary_cells(self) -> int:
        return int(np.count_nonzero(self.boundary))

    def boundary_points(self) -> np.ndarray:
        """Centres ``(k, d)`` of the boundary cells (how fig. 6.8 draws the boundary)."""
        return self.grid.centers(np.flatnonzero(self.boundary.reshape(-1)))

    def slice(self, axis: int, value: float) -> np.ndarray:
        """Centres ``(k, d)`` of the boundary cells cut by the plane ``x_axis = value``
        (fig. 6.9): the boundary cells of the layer containing the plane."""
        k = self.grid.layer(axis, value)
        b = np.moveaxis(self.boundary, axis, 0)[k]
        ijk = np.argwhere(b)
        full = np.insert(ijk, axis, k, axis=1)
        return self.grid.lo + (full + 0.5) * self.grid.cell_size

    def sample_points(self, max_points: int, seed: int = 0) -> np.ndarray:
        """At most ``max_points`` of the stored points (a uniform random subset when there
        are more), e.g. to draw a capped cloud."""
        n = self.points.shape[0]
        if n <= max_points:
            return self.points
        idx = np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))
        return self.points[idx]

    def summary(self) -> dict[str, float | int | str]:
        return {
            "points": int(self.points.shape[0]),
            "generated": int(self.generated),
            "samples": int(self.samples),
            "cells_reached": self.cells_reached,
            "boundary_cells": self.boundary_cells,
            "seconds": float(self.seconds),
            "method": self.method,
            "stopped": self.status,
        }


def _neighbour_offsets(active: np.ndarray) -> list[tuple[int, ...]]:
    ranges = [(-1, 0, 1) if a else (0,) for a in active]
    return [o for o in product(*ranges) if any(o)]


def boundary_mask(occupied: np.ndarray) -> np.ndarray:
    """Non-empty cells with at least one empty neighbour (8 in 2D, 26 in 3D, over the axes
    with more than one cell; neighbours outside the grid count as empty). Shape kept."""
    occ = np.asarray(occupied, dtype=bool)
    active = np.array(occ.shape) > 1
    pad = [(1, 1) if a else (0, 0) for a in active]
    p = np.pad(occ, pad, constant_values=False)
    all_full = np.ones(occ.shape, dtype=bool)
    for off in _neighbour_offsets(active):
        sl = tuple(
            slice(1 + o, 1 + o + s) if a else slice(None)
            for o, s, a in zip(off, occ.shape, active, strict=True)
        )
        all_full &= p[sl]
    return occ & ~all_full


# ----------------------------------------------------------------------------- database


class _CellDatabase:
    """Cells of ``grid`` holding up to ``capacity`` points + joint vectors (fig. 6.7c).

    Storage is append-only: ``slots[c, j]`` indexes the ``j``-th point stored in cell c.
    """

    def __init__(self, grid: CellGrid, capacity: int, n: int) -> None:
        if grid.size * capacity > MAX_SLOTS:
            raise FieldError("box.cells", f"cells x points per cell must be <= {MAX_SLOTS} (memory bound)")
        self.grid = grid
        self.capacity = capacity
        self.count = np.zeros(grid.size, dtype=np.int32)
        self.slots = np.full((grid.size, capacity), -1, dtype=np.int32)
        self._pts = np.empty((1024, grid.d))
        self._q = np.empty((1024, n))
        self._cell = np.empty(1024, dtype=np.int64)
        self.size = 0

    def _reserve(self, extra: int) -> None:
        need = self.size + extra
        if need <= self._pts.shape[0]:
            return
        cap = max(need, 2 * self._pts.shape[0])
        for name in ("_pts", "_q", "_cell"):
            old = getattr(self, name)
            new = np.empty((cap, *old.shape[1:]), dtype=old.dtype)
            new[: self.size] = old[: self.size]
            setattr(self, name, new)

    def insert(self, cells: np.ndarray, pts: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Store points in order, each cell up to capacity; returns accepted mask ``(k,)``.
        ``cells`` must be valid flat indices (>= 0)."""
        self._reserve(cells.size)
        accepted, self.size = _kernels.insert(
            np.ascontiguousarray(cells, dtype=np.int64),
            np.ascontiguousarray(pts, dtype=float),
            np.ascontiguousarray(q, dtype=float),
            self.count, self.slots, self._pts, self._q, self._cell, self.size,
        )  # fmt: skip
        return accepted

    def settle(
        self, pts: np.ndarray, valid: np.ndarray, q: np.ndarray, pos: np.ndarray, row: np.ndarray,
        cur: np.ndarray, offsets: np.ndarray, filled: np.ndarray,
    ) -> tuple[int, np.ndarray, np.ndarray]:  # fmt: skip
        """One GG round's mapped samples, see :func:`kinematics._workspace_kernels.settle`:
        returns (valid points generated, new cells in order, last success per row)."""
        self._reserve(valid.size)
        g = self.grid
        self.size, generated, new, last = _kernels.settle(
            np.ascontiguousarray(pts, dtype=float), np.ascontiguousarray(valid, dtype=bool),
            q, pos, row, cur, g.lo, g.hi, np.array(g.cells, dtype=np.int64), offsets,
            self.count, self.slots, self._pts, self._q, self._cell, self.size, filled,
        )  # fmt: skip
        return int(generated), new, last

    def pick(self, rng: np.random.Generator, cells: np.ndarray) -> np.ndarray:
        """Joint vectors of one stored point picked at random in each of ``cells`` (line 12)."""
        j = (rng.random(cells.size) * self.count[cells]).astype(np.int64)
        return self._q[self.slots[cells, j]]

    def result(self, **kw: object) -> WorkspaceResult:
        n = self.size
        return WorkspaceResult(
            grid=self.grid,
            points=self._pts[:n].copy(),
            joints=self._q[:n].copy(),
            cell=self._cell[:n].copy(),
            counts=self.count.copy(),
            **kw,  # type: ignore[arg-type]
        )


def _map(problem: Problem, q: np.ndarray, grid: CellGrid) -> tuple[np.ndarray, np.ndarray]:
    """``problem.map`` with its shapes checked and ``problem.collides`` applied: points
    ``(N, m, d)`` and validity ``(N, m)`` (non-finite points may still be marked valid)."""
    pts, valid = problem.map(q)
    if pts.ndim != 3 or pts.shape[:2] != valid.shape or pts.shape[0] != q.shape[0]:
        raise ValueError(
            f"workspace map returned points {pts.shape} / valid {valid.shape} for {q.shape[0]} "
            "samples; expected (N, m, d) and (N, m)"
        )
    if pts.shape[2] != grid.d:
        raise FieldError("box.min", f"box has {grid.d} axes but the workspace has {pts.shape[2]}")
    if problem.collides is not None:
        valid = valid & np.all(np.isfinite(pts), axis=2)
        s, mode = np.nonzero(valid)
        if s.size:
            hit = np.asarray(problem.collides(q[s], pts[s, mode]), dtype=bool)
            valid[s[hit], mode[hit]] = False
    return pts, valid


def _evaluate(
    problem: Problem, q: np.ndarray, grid: CellGrid
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Map samples ``q (N, n)``: returns (sample index, cell, point, joints) of every valid
    point in B, in sample-then-mode order, and the valid points per sample ``(N,)`` (in or
    out of B)."""
    pts, valid = _map(problem, q, grid)
    valid = valid & np.all(np.isfinite(pts), axis=2)
    s, mode = np.nonzero(valid)
    p = pts[s, mode]
    cells = grid.locate(p)
    inb = cells >= 0
    return s[inb], cells[inb], p[inb], q[s[inb]], valid.sum(axis=1)


class _Pace:
    """Batch sizes from the measured cost of the map: one batch takes about ``slice_s``
    seconds and never more than the time left before ``deadline`` (so a run with a time
    budget ends within one small batch of it, however slow the map is: the Stewart IK with
    collision checks costs milliseconds per sample). The first batch is ``first`` samples."""

    def __init__(self, deadline: float | None, slice_s: float = CHUNK_S, first: int = 256) -> None:
        self.deadline = deadline
        self.slice_s = slice_s
        self.first = first
        self.per_sample: float | None = None  # seconds, the slowest batch seen recently

    def limit(self, wanted: int) -> int:
        """How many of ``wanted`` samples to evaluate now (at least 16). Without a deadline
        nothing is cut: the batches, and so the samples a seed draws, do not depend on timing."""
        if self.deadline is None:
            return wanted
        if self.per_sample is None:
            return max(1, min(wanted, self.first))
        n = self.slice_s / self.per_sample
        if self.deadline is not None:
            n = min(n, (self.deadline - time.perf_counter()) / self.per_sample)
        return max(1, min(wanted, max(16, int(n))))

    def record(self, samples: int, seconds: float) -> None:
        rate = max(seconds, 1e-9) / max(samples, 1)
        self.per_sample = rate if self.per_sample is None else max(rate, 0.5 * self.per_sample)


# ----------------------------------------------------------------------------- classical MC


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
        _check_int(points, "points", 1, 10**10)
    if time_budget_s is not None:
        _check_float(time_budget_s, "time_budget_s", 0.0, 1e6, open_lo=True)
    _check_int(capacity, "cell_capacity", 1, 1000)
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


def _cut(per_sample: np.ndarray, need: int) -> int:
    """Number of leading samples holding at least ``need`` valid points (whole samples)."""
    return int(np.searchsorted(np.cumsum(per_sample), need) + 1)


# ----------------------------------------------------------------------------- Gaussian growth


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
        _check_float(time_budget_s, "time_budget_s", 0.0, 1e6, open_lo=True)
    if max_points is not None:
        _check_int(max_points, "points", 1, 10**10)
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
    space = SamplingSpace(np.array([0.0, -np.pi]), np.array([1.0, np.pi]), np.array([False, True]))

    def disc(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xy = q[:, :1] * np.stack([np.cos(q[:, 1]), np.sin(q[:, 1])], -1)
        return xy[:, None, :], np.ones((q.shape[0], 1), dtype=bool)

    grid = grid_from([-1.0, -1.0], [1.0, 1.0], [8, 8])
    gaussian_growth(Problem(space, disc, ("x", "y")), grid, GGParams(seeds=20, Nc=2), seed=0)
    monte_carlo(Problem(space, disc, ("x", "y")), grid, max_samples=100, seed=0)
    return time.perf_counter() - t0


def bounding_box(
    problem: Problem, samples: int = 20_000, seed: int = 0, margin: float = 0.1, beta: float | None = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """A box around ``samples`` classical samples (beta-distributed by default, so the
    limits are represented), enlarged by ``margin`` of its size on every side: a starting B
    for a workspace whose extent is unknown. FieldError if no sample is valid."""
    _check_int(samples, "samples", 1, 10_000_000)
    q = problem.space.sample(np.random.default_rng(seed), samples, beta)
    pts, valid = problem.map(q)
    valid = valid & np.all(np.isfinite(pts), axis=2)
    p = pts[valid]
    if p.shape[0] == 0:
        raise FieldError("box", f"no valid point among {samples} samples: give the box explicitly")
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = margin * np.maximum(hi - lo, 1e-6 * np.maximum(1.0, np.abs(hi)))
    return lo - pad, hi + pad


# ----------------------------------------------------------------------------- checks


def check_beta(value: object, field_name: str) -> float:
    """beta of (6.13): a number in (0, 1]."""
    return _check_float(value, field_name, 0.0, 1.0, open_lo=True)


def _check_int(value: object, field_name: str, lo: int, hi: int) -> int:
    return check_int(value, field_name, lo, hi)


def _check_float(value: object, field_name: str, lo: float, hi: float, *, open_lo: bool) -> float:
    return check_number(value, field_name, lo, hi, open_lo=open_lo)


def grid_from(lo: Sequence[float], hi: Sequence[float], cells: Sequence[int]) -> CellGrid:
    """A validated :class:`CellGrid` (FieldError naming ``box.*`` on bad input)."""
    try:
        return CellGrid(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), tuple(cells))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, FieldError):
            raise
        raise FieldError("box", str(exc)) from None
