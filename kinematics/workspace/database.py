"""The cell database (6.4.1, fig. 6.7c) and the batched evaluation of the map on it."""

from __future__ import annotations

import time

import numpy as np

from kinematics import _workspace_kernels as _kernels
from kinematics._checks import FieldError
from kinematics.workspace.result import WorkspaceResult
from kinematics.workspace.spaces import CHUNK_S, MAX_SLOTS, CellGrid, Problem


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


def _cut(per_sample: np.ndarray, need: int) -> int:
    """Number of leading samples holding at least ``need`` valid points (whole samples)."""
    return int(np.searchsorted(np.cumsum(per_sample), need) + 1)
