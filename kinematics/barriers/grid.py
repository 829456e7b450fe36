"""Boundaries and interior barriers over a grid of task points (thesis 7.2.4, Algorithm 8).

The box T is discretised into ``counts[i]`` points per task axis (lines 2-5). At every node g
the manifolds are sampled (Algorithm 5) and clustered (Algorithm 6) (lines 6-8); every
unordered pair {g, h} of 8-neighbours (3^m - 1 neighbours in m dimensions) is visited once
(lines 12-16): if exactly one of M(g), M(h) is empty, a boundary point (g + h) / 2 is added to
B (lines 17-18); if both are non-empty the manifolds are matched (Algorithm 7) and an interior
barrier point is added to B_I where manifolds vanish or are created (lines 19-22).

Forbidden directions (7.3.1, fig. 7.9): a manifold vanishing from g to h forbids the motion
g -> h; one created from g to h forbids h -> g; a boundary forbids leaving the workspace.
A pair where manifolds both vanish and are created gives a bidirectional barrier (two
points, opposite directions).

The grid is processed in strips of consecutive indices along the first task axis (the
partition of fig. 7.9); a strip also samples the first row of the next strip (a halo) so
that the pairs across strips are matched once, by the lower strip. Only two rows of node
data are held at a time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from itertools import product

import numpy as np

from kinematics.barriers._kernels import min_norm_rates, scaled_components, scrambled
from kinematics.barriers._lazy_match import MatchState, partial_omega, rate_cache
from kinematics.barriers.clustering import SIGMA_C, Clustered, cluster, cluster_reference
from kinematics.barriers.matching import (
    MATCH_CAP,
    SIGMA_M,
    created,
    joint_rates_reference,
    match_reference,
    vanished,
)
from kinematics.barriers.sampling import (
    ManifoldSamples,
    RedundantProblem,
    sample_manifolds,
    sample_manifolds_reference,
    sweep_counts,
)

ProgressFn = Callable[[float], None]
CancelFn = Callable[[], bool]


class Cancelled(RuntimeError):
    """The cancel callback asked to stop."""


@dataclass(frozen=True)
class TaskGrid:
    """The grid G of Algorithm 8 (lines 2-5): ``counts[i]`` points from ``lower[i]`` to
    ``upper[i]`` along each task axis."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    counts: tuple[int, ...]

    def __post_init__(self) -> None:
        if not (len(self.lower) == len(self.upper) == len(self.counts) >= 1):
            raise ValueError("grid: lower, upper and counts need one entry per task axis")
        for i, (lo, hi, c) in enumerate(zip(self.lower, self.upper, self.counts, strict=True)):
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise ValueError(f"grid.upper[{i}]: must be finite and above lower")
            if int(c) < 2:
                raise ValueError(f"grid.counts[{i}]: at least 2 points per axis")

    @property
    def m(self) -> int:
        return len(self.counts)

    @property
    def step(self) -> np.ndarray:
        """Delta t_i of line 3."""
        return (np.array(self.upper) - np.array(self.lower)) / (np.array(self.counts) - 1.0)

    def axis(self, i: int) -> np.ndarray:
        return np.linspace(self.lower[i], self.upper[i], self.counts[i])

    def node(self, index: tuple[int, ...]) -> np.ndarray:
        return np.array(self.lower) + self.step * np.array(index, dtype=float)


@dataclass(frozen=True)
class BarrierParams:
    """Parameters of 7.3 (table 7.1): N_s^j (one for every axis), sigma_c, sigma_m, and the
    cap of the matching box (:mod:`kinematics.barriers.matching`). ``reference`` runs the
    plain numpy/scipy versions of every step instead of the compiled ones (the tests compare
    both: same N(g), same barrier points)."""

    n_s: int = 200
    sigma_c: float = SIGMA_C
    sigma_m: float = SIGMA_M
    cap: float = MATCH_CAP
    reference: bool = False


@dataclass(frozen=True)
class BarrierPoints:
    """Points of B and B_I: ``point (K, m)`` the midpoints (g + h) / 2, ``direction (K, m)``
    the forbidden motion h - g (a grid step), ``interior (K,)`` True for B_I, False for B."""

    point: np.ndarray
    direction: np.ndarray
    interior: np.ndarray

    @staticmethod
    def concat(parts: list[BarrierPoints], m: int) -> BarrierPoints:
        if not parts:
            return BarrierPoints(np.zeros((0, m)), np.zeros((0, m)), np.zeros(0, dtype=bool))
        return BarrierPoints(
            np.concatenate([p.point for p in parts]).reshape(-1, m),
            np.concatenate([p.direction for p in parts]).reshape(-1, m),
            np.concatenate([p.interior for p in parts]).astype(bool),
        )


@dataclass(frozen=True)
class StripResult:
    """Rows ``start .. start + len(counts) - 1`` (first task axis) of a grid: ``counts`` N(g)
    per node (0 outside the workspace) and the barrier points of the pairs whose lower node
    lies in these rows."""

    start: int
    counts: np.ndarray
    barriers: BarrierPoints


@dataclass(frozen=True)
class BarrierResult:
    """Algorithm 8 over a grid: N(g) per node ``counts (*grid.counts)`` (the workspace is
    counts > 0), B and B_I as :class:`BarrierPoints`, and ``done (grid.counts[0],)`` the rows
    computed (all True unless the run was cancelled: a partial result)."""

    grid: TaskGrid
    counts: np.ndarray
    barriers: BarrierPoints
    done: np.ndarray

    @property
    def boundary(self) -> BarrierPoints:
        return _select(self.barriers, ~self.barriers.interior)

    @property
    def interior(self) -> BarrierPoints:
        return _select(self.barriers, self.barriers.interior)


def _select(b: BarrierPoints, mask: np.ndarray) -> BarrierPoints:
    return BarrierPoints(b.point[mask], b.direction[mask], b.interior[mask])


#: the defaults of :class:`BarrierParams`
DEFAULT_PARAMS = BarrierParams()


def pair_offsets(m: int) -> list[tuple[int, ...]]:
    """One offset h - g per unordered pair of neighbours: the non-zero vectors of
    {-1, 0, 1}^m whose first non-zero entry is +1 (4 in the plane, 13 in space)."""
    out = []
    for o in product((-1, 0, 1), repeat=m):
        nz = [v for v in o if v]
        if nz and nz[0] == 1:
            out.append(o)
    return out


#: samples of t_a whose Jacobians are computed for a first, usually sufficient, matching try
FIRST_VISITS = 256


@dataclass(frozen=True)
class NodeManifolds:
    """The manifolds at one node: clustered samples of ``problem``; the Jacobians (7.5) and
    joint rates (7.7) of the samples are computed when asked for."""

    problem: RedundantProblem
    clustered: Clustered
    reference: bool = False

    @property
    def count(self) -> int:
        return self.clustered.count

    def jacobians(self, rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(7.5) at the samples ``rows`` (all when None)."""
        s = self.clustered.samples
        theta, psi = (s.theta, s.psi) if rows is None else (s.theta[rows], s.psi[rows])
        jac = self.problem.jacobians
        if self.reference:
            jac = getattr(self.problem, "jacobians_reference", jac)
        return jac(theta, psi, s.t)

    @cached_property
    def rates(self) -> np.ndarray:
        """dtheta/dt ``(N, n, m)`` of every sample (7.7)."""
        if self.reference:
            s = self.clustered.samples
            return joint_rates_reference(self.problem, s.theta, s.psi, s.t)
        return min_norm_rates(*self.jacobians())

    @cached_property
    def order(self) -> np.ndarray:
        """The scrambled visiting order of the samples in the matching."""
        return scrambled(len(self.clustered.scaled))

    @cached_property
    def first_jacobians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(7.5) at the first :data:`FIRST_VISITS` samples of :attr:`order` (shared by the
        pairs of this node)."""
        return self.jacobians(self.order[:FIRST_VISITS])

    @cached_property
    def all_jacobians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(7.5) at every sample, in the order of :attr:`order` (for the pairs of this node
        whose first try with :attr:`first_jacobians` did not decide)."""
        return self.jacobians(self.order)

    @cached_property
    def rate_store(self) -> tuple[np.ndarray, np.ndarray]:
        """The joint rates (7.7) of the samples visited by the matching so far, in the order
        of :attr:`order`, and which are known: the four pairs of this node (and both tries
        of a pair) share them (:func:`kinematics.barriers._lazy_match.partial_omega`)."""
        s = self.clustered.samples
        return rate_cache(len(s.theta), s.theta.shape[1], len(s.t))

    def release_matching(self) -> None:
        """Drop the Jacobians and joint rates of the matching once every pair with this node
        as t_a is compared (the strip holds two rows of nodes)."""
        for name in ("first_jacobians", "all_jacobians", "rate_store"):
            self.__dict__.pop(name, None)


def node_manifolds(problem: RedundantProblem, t: np.ndarray, params: BarrierParams) -> NodeManifolds:
    """Lines 7-8 of Algorithm 8 at one task point."""
    if params.reference:
        samples = sample_manifolds_reference(problem, t, params.n_s)
        c = cluster_reference(samples, params.sigma_c)
    else:
        samples = sample_manifolds(problem, t, params.n_s)
        c = cluster(samples, params.sigma_c)
    return NodeManifolds(problem, c, params.reference)


def compare(
    problem: RedundantProblem, g: NodeManifolds, h: NodeManifolds, dt: np.ndarray, params: BarrierParams
) -> tuple[bool, bool, bool]:
    """Lines 17-22 for the pair (g, h = g + dt): (boundary, vanish g->h, create g->h)."""
    if (g.count == 0) != (h.count == 0):
        return True, False, False
    if g.count == 0:
        return False, False, False
    a, b = g.clustered, h.clustered
    if params.reference:
        omega = match_reference(a, b, g.rates, dt, problem, params.sigma_m, params.cap)
        return False, vanished(omega), created(omega)
    if not params.sigma_m >= 1.0:
        raise ValueError("sigma_m: the matching factor must be >= 1")
    cap_half = np.maximum(params.cap * (problem.upper - problem.lower) / a.scale, 1.0)
    axes = getattr(problem, "bucket_axes", tuple(range(min(3, problem.n))))
    return False, *_match_pair(g, h, dt, params, cap_half, axes)


def _match_pair(
    g: NodeManifolds,
    h: NodeManifolds,
    dt: np.ndarray,
    params: BarrierParams,
    cap_half: np.ndarray,
    axes: tuple[int, ...],
) -> tuple[bool, bool]:
    """(vanish, create) of the compiled Algorithm 7 for two non-empty nodes, with the cap
    of the box half-sizes ``cap_half`` and the hashed ``axes`` (the same for every pair of
    a grid)."""
    a, b = g.clustered, h.clustered
    # a first try on the first visits (their Jacobians shared by the pairs of g), then the
    # rest of the search where it left off; straight to the whole order once g has needed it
    whole = "all_jacobians" in g.__dict__ or len(g.order) <= FIRST_VISITS
    state = MatchState()
    for first in (False,) if whole else (True, False):
        jac = g.first_jacobians if first else g.all_jacobians
        visits = g.order[:FIRST_VISITS] if first else g.order
        omega, final = partial_omega(
            a.scaled,
            a.labels,
            a.count,
            jac,
            dt,
            params.sigma_m,
            a.scale,
            cap_half,
            b.scaled,
            b.labels,
            b.count,
            axes,
            visits,
            g.rate_store,
            state,
        )
        if final:
            break
    return vanished(omega), created(omega)


def _node_sampler(problem: RedundantProblem, params: BarrierParams) -> Callable[[np.ndarray], NodeManifolds]:
    """:func:`node_manifolds` at task points of one grid: with the compiled sweep (every axis
    swept over the same values), the swept values, Delta theta and the clustering scale are
    computed once for all nodes (the same arrays :func:`kinematics.barriers.sampling.
    sample_manifolds` and :func:`kinematics.barriers.clustering.cluster` compute per node)."""
    counts = sweep_counts(problem, params.n_s)
    lower, upper = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
    uniform = bool(np.all(counts == counts[0]) and np.all(lower == lower[0]) and np.all(upper == upper[0]))
    sweep = getattr(problem, "sweep", None)
    if params.reference or not (uniform and callable(sweep)) or not params.sigma_c >= 1.0:
        return lambda t: node_manifolds(problem, t, params)
    step = (upper - lower) / (counts - 1.0)
    values = np.linspace(lower[0], upper[0], int(counts[0]))
    scale = params.sigma_c * np.asarray(step, dtype=float)
    filtered = not getattr(problem, "sweep_admissible", False)

    def at(t: np.ndarray) -> NodeManifolds:
        theta, psi = sweep(t, values)
        if len(theta) and filtered:
            ok = problem.admissible(theta, psi, t)
            if not ok.all():
                theta, psi = theta[ok], psi[ok]
        samples = ManifoldSamples(t=t, theta=theta, psi=psi, step=step)
        u, count, labels = scaled_components(theta, scale)
        return NodeManifolds(problem, Clustered(samples, scale, u, count, labels))

    return at


def _match_constants(
    problem: RedundantProblem, params: BarrierParams
) -> tuple[np.ndarray | None, tuple[int, ...]]:
    """The cap of the box half-sizes and the hashed axes of :func:`compare` for the grid
    (None: the reference path, or parameters :func:`compare` refuses)."""
    axes = getattr(problem, "bucket_axes", tuple(range(min(3, problem.n))))
    if params.reference or not params.sigma_m >= 1.0 or not params.sigma_c >= 1.0:
        return None, axes
    step = (np.asarray(problem.upper, float) - np.asarray(problem.lower, float)) / (
        sweep_counts(problem, params.n_s) - 1.0
    )
    scale = params.sigma_c * np.asarray(step, dtype=float)
    return np.maximum(params.cap * (problem.upper - problem.lower) / scale, 1.0), axes


def find_barriers_strip(
    problem: RedundantProblem,
    grid: TaskGrid,
    params: BarrierParams,
    start: int,
    stop: int,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> StripResult:
    """Algorithm 8 on rows ``start .. stop - 1`` of the first task axis (plus the halo row
    ``stop`` for the pairs that cross it)."""
    n0 = grid.counts[0]
    if not 0 <= start < stop <= n0:
        raise ValueError(f"strip: need 0 <= start < stop <= {n0}")
    rest = grid.counts[1:]
    step = grid.step
    lower = np.array(grid.lower)
    # h - g per unordered pair, as a grid step (the same arrays as grid.node would give)
    offsets = [(o, step * np.array(o, dtype=float)) for o in pair_offsets(grid.m)]
    counts = np.zeros((stop - start, *rest), dtype=np.int64)
    pts: list[np.ndarray] = []
    dirs: list[np.ndarray] = []
    inner: list[bool] = []
    at = _node_sampler(problem, params)
    cap_half, axes = _match_constants(problem, params)

    def row(i: int) -> dict[tuple[int, ...], NodeManifolds]:
        return {
            idx: at(lower + step * np.array((i, *idx), dtype=float)) for idx in product(*map(range, rest))
        }

    current = row(start)
    for i in range(start, stop):
        if cancel is not None and cancel():
            raise Cancelled("cancelled")
        nxt = row(i + 1) if i + 1 < n0 else {}
        for idx, g in current.items():
            counts[(i - start, *idx)] = g.count
            for o, dt in offsets:
                j = tuple(a + b for a, b in zip(idx, o[1:], strict=True))
                h = (current if o[0] == 0 else nxt).get(j)
                if h is None:
                    continue
                if (g.count == 0) != (h.count == 0):
                    boundary, vanish, create = True, False, False
                elif g.count == 0:
                    continue
                elif cap_half is None:
                    boundary, vanish, create = compare(problem, g, h, dt, params)
                else:
                    boundary = False
                    vanish, create = _match_pair(g, h, dt, params, cap_half, axes)
                if not (boundary or vanish or create):
                    continue
                mid = lower + step * np.array((i, *idx), dtype=float) + 0.5 * dt
                if boundary:
                    pts.append(mid)
                    dirs.append(dt if g.count else -dt)
                    inner.append(False)
                if vanish:
                    pts.append(mid)
                    dirs.append(dt)
                    inner.append(True)
                if create:
                    pts.append(mid)
                    dirs.append(-dt)
                    inner.append(True)
            g.release_matching()
        current = nxt
        if progress is not None:
            progress((i + 1 - start) / (stop - start))
    m = grid.m
    barriers = BarrierPoints(
        np.array(pts, dtype=float).reshape(-1, m),
        np.array(dirs, dtype=float).reshape(-1, m),
        np.array(inner, dtype=bool),
    )
    return StripResult(start, counts, barriers)


def strips(n0: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` strips of nearly equal size covering rows 0 .. n0 - 1."""
    parts = max(1, min(int(parts), n0))
    edges = np.linspace(0, n0, parts + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]


def assemble(grid: TaskGrid, results: list[StripResult]) -> BarrierResult:
    """One :class:`BarrierResult` from the strips computed so far (missing rows: done False,
    count 0)."""
    counts = np.zeros(grid.counts, dtype=np.int64)
    done = np.zeros(grid.counts[0], dtype=bool)
    for r in results:
        counts[r.start : r.start + len(r.counts)] = r.counts
        done[r.start : r.start + len(r.counts)] = True
    return BarrierResult(grid, counts, BarrierPoints.concat([r.barriers for r in results], grid.m), done)


def find_barriers(
    problem: RedundantProblem,
    grid: TaskGrid,
    params: BarrierParams = DEFAULT_PARAMS,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> BarrierResult:
    """Algorithm 8 over the whole grid in this process."""
    result = find_barriers_strip(problem, grid, params, 0, grid.counts[0], progress, cancel)
    return assemble(grid, [result])
