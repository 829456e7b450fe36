"""Path planning in the actuated-joint space of a parallel robot (thesis 4.4.6, figs. 4.12-4.13).

The joint space is sampled on a lattice (2 or 3 axes; revolute joints without limits wrap
around). Each lattice cell carries every FK solution of its joints, so a graph node is a
pair (cell, solution). Two nodes of neighbouring cells (8-connected in 2D, 26-connected in
3D) are joined when their solutions continue each other (mutual, unambiguous nearest
neighbours among all solutions, complex ones included, in the tracking features of thesis
3.2.1), both are *valid* (real, |det J_pose| above the
clearance, inside the limits, free of collisions) and det J_pose has the same sign at both:
a path in this graph never leaves the assemblable region and never crosses a parallel
singularity. Around a cusp the graph has monodromy (thesis 3.2, 3.4.2): a loop that encircles
one can return to the same joints in another solution, a nonsingular change of assembly
mode.

:func:`astar` runs A* on that graph (Euclidean joint-space cost, admissible Euclidean
heuristic to the nearest goal) in a numba kernel; :func:`straight_line` is the "naive"
planner of fig. 4.13-left. Pure arrays in and out: the FK, det J and validity of every
cell are computed by the caller (``robots/``) with the robot's batched FK.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from kinematics.cancel import Cancelled, stop_flag


@dataclass(frozen=True)
class Lattice:
    """A regular grid of the joint box ``[lo, hi]`` with ``shape[i]`` samples on axis i.

    A ``periodic`` axis spans one turn: its samples are ``lo + k (hi - lo) / n`` (the end is
    the start) and neighbours wrap around; other axes include both ends. Cells are numbered
    in C order (last axis fastest).
    """

    lo: np.ndarray
    hi: np.ndarray
    shape: tuple[int, ...]
    periodic: np.ndarray

    def __post_init__(self) -> None:
        d = len(self.shape)
        if not (self.lo.shape == self.hi.shape == self.periodic.shape == (d,)):
            raise ValueError("lo, hi and periodic must have one entry per axis")
        if d not in (2, 3) or min(self.shape) < 2 or np.any(self.hi <= self.lo):
            raise ValueError("a lattice has 2 or 3 axes of at least 2 samples over lo < hi")

    @property
    def step(self) -> np.ndarray:
        """Sample spacing per axis ``(d,)``."""
        n = np.array(self.shape, dtype=float)
        return (self.hi - self.lo) / np.where(self.periodic, n, n - 1)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def axes(self) -> list[np.ndarray]:
        """Sample values of each axis."""
        return [self.lo[i] + self.step[i] * np.arange(n) for i, n in enumerate(self.shape)]

    def points(self) -> np.ndarray:
        """Joints of every cell ``(size, d)`` in cell order."""
        mesh = np.meshgrid(*self.axes(), indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=-1)

    def nearest(self, q: np.ndarray) -> int:
        """Index of the cell nearest to joints ``q (d,)`` (wrapped on periodic axes, clipped
        on the others)."""
        k = np.rint((np.asarray(q, dtype=float) - self.lo) / self.step).astype(np.int64)
        n = np.array(self.shape, dtype=np.int64)
        k = np.where(self.periodic, np.mod(k, n), np.clip(k, 0, n - 1))
        return int(np.ravel_multi_index(tuple(k), self.shape))

    def nearest_many(self, q: np.ndarray) -> np.ndarray:
        """:meth:`nearest` of every row of ``q (k, d)``: cell indices ``(k,)``."""
        k = np.rint((np.asarray(q, dtype=float) - self.lo) / self.step).astype(np.int64)
        n = np.array(self.shape, dtype=np.int64)
        k = np.where(self.periodic, np.mod(k, n), np.clip(k, 0, n - 1))
        return np.ravel_multi_index(tuple(k.T), self.shape).astype(np.int64)


def wrap_near(q: np.ndarray, ref: np.ndarray, periodic: np.ndarray, period: np.ndarray) -> np.ndarray:
    """``q (d,)`` moved by whole periods on the periodic axes to lie within half a period of
    ``ref (d,)`` (continuous joint paths across the +-pi seam)."""
    shift = np.where(periodic, np.round((q - ref) / period) * period, 0.0)
    return q - shift


def offsets(d: int) -> np.ndarray:
    """Neighbour offsets of the 3^d - 1 connectivity ``(K, d)`` (8 in 2D, 26 in 3D)."""
    return np.array([o for o in itertools.product((-1, 0, 1), repeat=d) if any(o)], dtype=np.int64)


@dataclass(frozen=True)
class Search:
    """Result of :func:`astar`: ``nodes`` the node path (``cell * m + solution``) from a start
    to a goal (empty when none was found), ``expanded`` the number of nodes expanded."""

    nodes: np.ndarray
    expanded: int

    @property
    def found(self) -> bool:
        return self.nodes.size > 0


#: a continuation must be at most this fraction of the distance to the second-nearest
#: solution (squared: 0.5^2); nearer pairs are ambiguous (close to a singularity or a cusp)
AMBIGUITY = 0.25


@njit(cache=True)
def _nearest(feat: np.ndarray, cell: int, x: np.ndarray) -> int:
    """Index of the solution of ``cell`` (complex ones included: a solution that turns
    complex must not hand over to another real one) nearest to features ``x``; -1 if the
    second nearest is not clearly farther (:data:`AMBIGUITY`)."""
    best, second, arg = np.inf, np.inf, -1
    for j in range(feat.shape[1]):
        s = 0.0
        for k in range(feat.shape[2]):
            t = feat[cell, j, k] - x[k]
            s += t * t
        if s < best:
            best, second, arg = s, best, j
        elif s < second:
            second = s
    if best > AMBIGUITY * second:
        return -1
    return arg


@njit(cache=True, nogil=True)
def _strides(shape: np.ndarray) -> np.ndarray:
    """Cell-number strides of a C-order lattice of ``shape (d,)``."""
    d = shape.shape[0]
    strides = np.ones(d, dtype=np.int64)
    for i in range(d - 2, -1, -1):
        strides[i] = strides[i + 1] * shape[i + 1]
    return strides


@njit(cache=True, nogil=True)
def _unravel(cell: int, strides: np.ndarray, coords: np.ndarray) -> None:
    """The lattice coordinates of ``cell`` into ``coords``."""
    rem = cell
    for i in range(strides.shape[0]):
        coords[i] = rem // strides[i]
        rem -= coords[i] * strides[i]


@njit(cache=True, nogil=True)
def _neighbour(
    coords: np.ndarray,
    off: np.ndarray,
    shape: np.ndarray,
    periodic: np.ndarray,
    strides: np.ndarray,
    nxt: np.ndarray,
) -> int:
    """The cell at lattice ``coords + off`` (wrapped on periodic axes; its coordinates into
    ``nxt``), or -1 outside the lattice."""
    cell2 = 0
    for i in range(coords.shape[0]):
        c = coords[i] + off[i]
        if periodic[i]:
            c = (c + shape[i]) % shape[i]
        elif c < 0 or c >= shape[i]:
            return -1
        nxt[i] = c
        cell2 += c * strides[i]
    return cell2


@njit(cache=True, nogil=True)
def _continuation(
    feat: np.ndarray, valid: np.ndarray, sign: np.ndarray, cell: int, sol: int, cell2: int
) -> int:
    """The solution of the neighbouring ``cell2`` that continues solution ``sol`` of ``cell``
    (mutual, unambiguous nearest neighbours), valid and with the same det J_pose sign; -1
    when there is none: the graph's edge test."""
    j = _nearest(feat, cell2, feat[cell, sol])
    if j < 0 or not valid[cell2, j] or sign[cell2, j] != sign[cell, sol]:
        return -1
    if _nearest(feat, cell, feat[cell2, j]) != sol:
        return -1
    return j


@njit(cache=True, nogil=True)
def _successors(
    node: int,
    m: int,
    shape: np.ndarray,
    periodic: np.ndarray,
    strides: np.ndarray,
    offs: np.ndarray,
    feat: np.ndarray,
    valid: np.ndarray,
    sign: np.ndarray,
    coords: np.ndarray,
    nxt: np.ndarray,
    out: np.ndarray,
) -> int:
    """The graph's edges from ``node``: rows (successor node, offset index) into ``out``;
    returns how many."""
    cell, sol = node // m, node % m
    _unravel(cell, strides, coords)
    count = 0
    for o in range(offs.shape[0]):
        cell2 = _neighbour(coords, offs[o], shape, periodic, strides, nxt)
        if cell2 < 0:
            continue
        j = _continuation(feat, valid, sign, cell, sol, cell2)
        if j >= 0:
            out[count, 0] = cell2 * m + j
            out[count, 1] = o
            count += 1
    return count


@njit(cache=True, nogil=True)
def _reachable_kernel(
    shape: np.ndarray,
    periodic: np.ndarray,
    offs: np.ndarray,
    feat: np.ndarray,
    valid: np.ndarray,
    sign: np.ndarray,
    starts: np.ndarray,
) -> np.ndarray:
    n_cells, m = valid.shape
    d = shape.shape[0]
    strides = _strides(shape)
    seen = np.zeros(n_cells * m, dtype=np.bool_)
    stack = np.empty(n_cells * m, dtype=np.int64)
    top = 0
    for s in starts:
        if valid[s // m, s % m] and not seen[s]:
            seen[s] = True
            stack[top] = s
            top += 1
    coords = np.empty(d, dtype=np.int64)
    nxt = np.empty(d, dtype=np.int64)
    out = np.empty((offs.shape[0], 2), dtype=np.int64)
    while top > 0:
        top -= 1
        node = stack[top]
        count = _successors(int(node), m, shape, periodic, strides, offs, feat, valid, sign, coords, nxt, out)
        for e in range(count):
            if not seen[out[e, 0]]:
                seen[out[e, 0]] = True
                stack[top] = out[e, 0]
                top += 1
    return seen


def reachable(
    lattice: Lattice, starts: np.ndarray, feat: np.ndarray, valid: np.ndarray, sign: np.ndarray
) -> np.ndarray:
    """The nodes connected to any of ``starts`` (node ids) in :func:`astar`'s graph (``feat``
    and ``sign`` as there, ``valid`` includes being real), as a bool mask ``(N, m)``: every
    (cell, solution) an A* search from there can reach (one assembly mode's region, without
    crossing a parallel singularity)."""
    n, m = valid.shape
    seen = _reachable_kernel(
        np.array(lattice.shape, dtype=np.int64),
        lattice.periodic.astype(np.bool_),
        offsets(len(lattice.shape)),
        np.ascontiguousarray(feat, dtype=float),
        np.ascontiguousarray(valid, dtype=np.bool_),
        np.ascontiguousarray(sign, dtype=np.int8),
        np.asarray(starts, dtype=np.int64),
    )
    return seen.reshape(n, m)


#: node expansions of the A* kernel between two looks at its stop flag
STOP_EVERY = 4096


@njit(cache=True, nogil=True)
def _astar_kernel(
    shape: np.ndarray,
    periodic: np.ndarray,
    step: np.ndarray,
    offs: np.ndarray,
    feat: np.ndarray,
    valid: np.ndarray,
    sign: np.ndarray,
    starts: np.ndarray,
    goal_mask: np.ndarray,
    goal_coords: np.ndarray,
    stop: np.ndarray,
) -> tuple[np.ndarray, int]:
    n_cells, m = valid.shape
    d = shape.shape[0]
    strides = _strides(shape)
    g_cost = np.full(n_cells * m, np.inf)
    parent = np.full(n_cells * m, -1, dtype=np.int64)
    closed = np.zeros(n_cells * m, dtype=np.bool_)
    coords = np.empty(d, dtype=np.int64)
    nxt = np.empty(d, dtype=np.int64)
    out = np.empty((offs.shape[0], 2), dtype=np.int64)
    heap = [(0.0, np.int64(0))]
    heap.pop()

    def heuristic(c: np.ndarray) -> float:
        best = np.inf
        for gi in range(goal_coords.shape[0]):
            s = 0.0
            for i in range(d):
                t = abs(c[i] - goal_coords[gi, i])
                if periodic[i]:
                    t = min(t, shape[i] - t)
                s += (t * step[i]) ** 2
            best = min(best, s)
        return np.sqrt(best)

    for s in starts:
        if valid[s // m, s % m] and g_cost[s] > 0.0:
            g_cost[s] = 0.0
            _unravel(s // m, strides, coords)
            heapq.heappush(heap, (heuristic(coords), np.int64(s)))
    expanded = 0
    found = np.int64(-1)
    while len(heap) > 0:
        if expanded % STOP_EVERY == 0 and stop[0]:
            return np.empty(0, dtype=np.int64), -1
        _, node = heapq.heappop(heap)
        if closed[node]:
            continue
        closed[node] = True
        expanded += 1
        if goal_mask[node]:
            found = node
            break
        count = _successors(int(node), m, shape, periodic, strides, offs, feat, valid, sign, coords, nxt, out)
        for e in range(count):
            node2, o = out[e, 0], out[e, 1]
            _unravel(int(node2) // m, strides, nxt)
            if closed[node2]:
                continue
            cost = 0.0
            for i in range(d):
                cost += (offs[o, i] * step[i]) ** 2
            g2 = g_cost[node] + np.sqrt(cost)
            if g2 < g_cost[node2]:
                g_cost[node2] = g2
                parent[node2] = node
                heapq.heappush(heap, (g2 + heuristic(nxt), node2))
    if found < 0:
        return np.empty(0, dtype=np.int64), expanded
    count = 1
    k = found
    while parent[k] >= 0:
        k = parent[k]
        count += 1
    path = np.empty(count, dtype=np.int64)
    k = found
    for i in range(count - 1, -1, -1):
        path[i] = k
        k = parent[k]
    return path, expanded


def astar(
    lattice: Lattice,
    feat: np.ndarray,
    real: np.ndarray,
    valid: np.ndarray,
    sign: np.ndarray,
    starts: np.ndarray,
    goals: np.ndarray,
) -> Search:
    """A* over the (cell, solution) graph of ``lattice``.

    ``feat (N, m, f)``: tracking features of every solution of every cell (N = lattice size);
    ``real``, ``valid`` bool ``(N, m)``; ``sign`` int8 ``(N, m)`` (sign of det J_pose);
    ``starts``, ``goals``: node ids ``cell * m + solution``. Returns the cheapest node path
    from any start to any goal under the joint-space Euclidean length.
    """
    n, m = real.shape
    if feat.shape[:2] != (n, m) or valid.shape != (n, m) or sign.shape != (n, m) or n != lattice.size:
        raise ValueError("feat, real, valid and sign must be (lattice size, solutions, ...)")
    goal_mask = np.zeros(n * m, dtype=np.bool_)
    goal_mask[np.asarray(goals, dtype=np.int64)] = True
    goal_cells = np.unique(np.asarray(goals, dtype=np.int64) // m)
    goal_coords = np.stack(np.unravel_index(goal_cells, lattice.shape), axis=-1).astype(np.int64)
    with stop_flag() as stop:
        nodes, expanded = _astar_kernel(
            np.array(lattice.shape, dtype=np.int64),
            lattice.periodic.astype(np.bool_),
            lattice.step.astype(float),
            offsets(len(lattice.shape)),
            np.ascontiguousarray(feat, dtype=float),
            np.ascontiguousarray(valid & real, dtype=np.bool_),
            np.ascontiguousarray(sign, dtype=np.int8),
            np.asarray(starts, dtype=np.int64),
            goal_mask,
            goal_coords,
            stop,
        )
    if expanded < 0:
        raise Cancelled("the caller cancelled the search")
    return Search(nodes=nodes, expanded=int(expanded))


def astar_reference(
    lattice: Lattice,
    feat: np.ndarray,
    real: np.ndarray,
    valid: np.ndarray,
    sign: np.ndarray,
    starts: np.ndarray,
    goals: np.ndarray,
) -> float:
    """Length of the shortest path of :func:`astar`'s graph by plain Dijkstra in Python
    (the reference a test compares the kernel's optimum with; inf when there is none)."""
    n, m = real.shape
    offs = offsets(len(lattice.shape))
    shape = np.array(lattice.shape)
    goal_set = set(int(g) for g in goals)

    def nearest(cell: int, x: np.ndarray) -> int:
        d = np.sum((feat[cell] - x) ** 2, axis=-1)
        first, second = np.sort(d)[:2] if len(d) > 1 else (d[0], np.inf)
        return -1 if first > AMBIGUITY * second else int(np.argmin(d))

    dist = {int(s): 0.0 for s in starts if valid[s // m, s % m]}
    heap = [(0.0, s) for s in dist]
    done: set[int] = set()
    while heap:
        c0, node = heapq.heappop(heap)
        if node in done:
            continue
        done.add(node)
        if node in goal_set:
            return c0
        cell, sol = divmod(node, m)
        here = np.array(np.unravel_index(cell, lattice.shape))
        for o in offs:
            there = here + o
            there = np.where(lattice.periodic, np.mod(there, shape), there)
            if np.any((there < 0) | (there >= shape)):
                continue
            cell2 = int(np.ravel_multi_index(tuple(there), lattice.shape))
            j = nearest(cell2, feat[cell, sol])
            if j < 0 or not valid[cell2, j] or sign[cell2, j] != sign[cell, sol]:
                continue
            if nearest(cell, feat[cell2, j]) != sol:
                continue
            c = c0 + float(np.linalg.norm(o * lattice.step))
            node2 = cell2 * m + j
            if c < dist.get(node2, np.inf):
                dist[node2] = c
                heapq.heappush(heap, (c, node2))
    return float("inf")


def straight_line(q0: np.ndarray, q1: np.ndarray, max_step: float) -> np.ndarray:
    """Joints ``(k, d)`` from ``q0`` to ``q1`` on a straight segment, at most ``max_step``
    apart (both ends included): the naive planner of fig. 4.13-left."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    k = max(2, int(np.ceil(np.linalg.norm(q1 - q0) / max_step)) + 1)
    t = np.linspace(0.0, 1.0, k)[:, None]
    return q0 + t * (q1 - q0)


def densify(path: np.ndarray, max_step: float) -> np.ndarray:
    """The polyline ``path (k, d)`` resampled so that consecutive points are at most
    ``max_step`` apart (every vertex kept)."""
    pieces = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        pieces.append(straight_line(a, b, max_step)[1:])
    return np.concatenate(pieces, axis=0)


def densify_indexed(path: np.ndarray, max_step: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`densify` and the index ``(k,)`` of every vertex of ``path (k, d)`` in the
    resampled polyline."""
    pieces = [path[:1]]
    index = [0]
    for a, b in zip(path[:-1], path[1:], strict=True):
        pieces.append(straight_line(a, b, max_step)[1:])
        index.append(index[-1] + len(pieces[-1]))
    return np.concatenate(pieces, axis=0), np.array(index, dtype=np.int64)


def shortcut(count: int, segment_ok: Callable[[int, int], bool]) -> list[int]:
    """Greedy string-pulling of a polyline of ``count`` vertices: from each kept vertex i,
    the farthest later vertex j (found by bisection) whose straight segment i -> j
    ``segment_ok(i, j)`` accepts becomes the next kept vertex. ``segment_ok(i, i + 1)`` is
    assumed true (the original edges); returns the kept vertex indices, first and last
    included. The chord to the last vertex is tried first. Feasibility is not monotone in
    j: bisection finds a feasible chord, not always the farthest, at about log2(count)
    checks per kept vertex."""
    if count < 2:
        return list(range(count))
    kept = [0]
    i = 0
    while i < count - 1:
        best, lo, hi = i + 1, i + 2, count - 1
        if hi > best and segment_ok(i, hi):  # the straight shot to the end
            best, lo = hi, hi + 1
        while lo <= hi:
            mid = (lo + hi) // 2
            if segment_ok(i, mid):
                best, lo = mid, mid + 1
            else:
                hi = mid - 1
        kept.append(best)
        i = best
    return kept


def arc_length_samples(path: np.ndarray, count: int) -> np.ndarray:
    """Indices ``(count,)`` of the vertices of ``path (k, d)`` nearest (from above) to
    ``count`` points evenly spaced in length along it, first and last vertex included (an
    animation at constant joint speed); ``[0]`` for a path of no length."""
    if len(path) < 2:
        return np.zeros(1, dtype=np.int64)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=-1))])
    if s[-1] <= 0:
        return np.zeros(1, dtype=np.int64)
    at = np.linspace(0.0, s[-1], max(int(count), 2))
    return np.clip(np.searchsorted(s, at * (1 - 1e-12)), 0, len(path) - 1).astype(np.int64)


def path_length(path: np.ndarray) -> float:
    """Joint-space length of the polyline ``path (k, d)``."""
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=-1)))


def winding_number(loop: np.ndarray, point: np.ndarray) -> int:
    """Times the closed polyline ``loop (k, 2)`` (last point joined to the first) turns
    around ``point (2,)``, counter-clockwise positive."""
    v = np.asarray(loop, dtype=float) - np.asarray(point, dtype=float)
    a = np.arctan2(v[:, 1], v[:, 0])
    da = np.diff(np.concatenate([a, a[:1]]))
    da = (da + np.pi) % (2 * np.pi) - np.pi
    return int(np.rint(da.sum() / (2 * np.pi)))
