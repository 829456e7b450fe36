"""The workspace types: what is sampled (:class:`SamplingSpace`), the box B and its cells
(:class:`CellGrid`), the :class:`Problem` and the :class:`GGParams`; the limits of a run."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from kinematics import _workspace_kernels as _kernels
from kinematics._checks import FieldError, check_int, check_number
from kinematics.workspace.checks import check_beta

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
        kernel = _kernels.locate if pts.shape[0] >= _kernels.LOCATE_PARALLEL_MIN else _kernels.locate_serial
        return kernel(pts, self.lo, self.hi, np.array(self.cells, dtype=np.int64))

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
        check_int(self.seeds, "gg.seeds", 1, 10_000_000)
        if self.seed_beta is not None:
            check_beta(self.seed_beta, "gg.seed_beta")
        check_int(self.Nc, "gg.Nc", 1, 1000)
        check_int(self.nf_max, "gg.nf_max", 0, 1_000_000)
        check_number(self.omega, "gg.omega", 1.0, 100.0, open_lo=True)
        check_number(self.sigma_init_factor, "gg.sigma_init_factor", 0.0, 10.0, open_lo=True)
        check_int(self.max_batch, "gg.max_batch", 1, 50_000_000)
        check_int(self.max_boost, "gg.max_boost", 1, 1_000_000)
        if self.max_seed_samples is not None:
            check_int(self.max_seed_samples, "gg.max_seed_samples", 1, 10**12)
        check_number(self.sigma_floor, "gg.sigma_floor", 0.0, 1.0, open_lo=True)


def grid_from(lo: Sequence[float], hi: Sequence[float], cells: Sequence[int]) -> CellGrid:
    """A validated :class:`CellGrid` (FieldError naming ``box.*`` on bad input)."""
    try:
        return CellGrid(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float), tuple(cells))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, FieldError):
            raise
        raise FieldError("box", str(exc)) from None
