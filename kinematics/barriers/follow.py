"""Moving the task point along a path on one self-motion manifold (thesis 7.3.1, fig. 7.18).

The robot starts at a grid node on manifold ``k`` and the task point walks, node by node (8-
neighbour steps of the grid), along the straight segment of the grid towards a target. At
every step the manifold is matched with those of the next node (Algorithm 7, full Omega): it
goes on as the first manifold of Omega(k); when Omega(k) is empty the manifold vanishes (an
interior barrier crossed in its forbidden direction, or the workspace boundary) and the robot
is blocked on this side, at the midpoint of the step, as the HyReCRo of fig. 7.18 is blocked
at the boundary of its branch's workspace.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.barriers.grid import BarrierParams, TaskGrid, node_manifolds
from kinematics.barriers.matching import match
from kinematics.barriers.sampling import RedundantProblem


@dataclass(frozen=True)
class ManifoldPath:
    """The nodes reached ``points (K, m)`` (the first is the start), the manifold followed at
    each ``labels (K,)``, the joints ``theta (n,)`` of a sample of the last manifold (nearest
    its mean), and whether the walk was ``blocked`` before the target, at ``stop (m,)`` (the
    midpoint of the step where the manifold vanished; the last node when not blocked)."""

    points: np.ndarray
    labels: np.ndarray
    theta: np.ndarray
    blocked: bool
    stop: np.ndarray


def grid_line(grid: TaskGrid, start: np.ndarray, target: np.ndarray) -> list[tuple[int, ...]]:
    """Grid indices from the node nearest ``start`` to the node nearest ``target``, each an
    8-neighbour of the previous one."""
    lo, step = np.array(grid.lower), grid.step
    hi = np.array(grid.counts) - 1
    a = np.clip(np.round((np.asarray(start, float) - lo) / step), 0, hi).astype(int)
    b = np.clip(np.round((np.asarray(target, float) - lo) / step), 0, hi).astype(int)
    k = int(np.max(np.abs(b - a)))
    out: list[tuple[int, ...]] = []
    for i in range(k + 1):
        idx = tuple(int(v) for v in np.round(a + (b - a) * (i / max(k, 1))).astype(int))
        if not out or idx != out[-1]:
            out.append(idx)
    return out


def _representative(theta: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    th = theta[labels == k]
    return th[int(np.argmin(np.linalg.norm(th - th.mean(axis=0), axis=1)))]


def follow_manifold(
    problem: RedundantProblem,
    grid: TaskGrid,
    params: BarrierParams,
    start: np.ndarray,
    manifold: int,
    target: np.ndarray,
) -> ManifoldPath:
    """Walk from the node nearest ``start`` on its manifold ``manifold`` towards ``target``."""
    line = grid_line(grid, start, target)
    g = node_manifolds(problem, grid.node(line[0]), params)
    if not 0 <= manifold < g.count:
        raise ValueError(f"manifold: the start node has {g.count} manifolds")
    points = [grid.node(line[0])]
    labels = [int(manifold)]
    blocked = False
    stop = points[0]
    for idx in line[1:]:
        t_next = grid.node(idx)
        h = node_manifolds(problem, t_next, params)
        dt = t_next - points[-1]
        row = (
            match(g.clustered, h.clustered, g.rates, dt, problem, params.sigma_m, params.cap)[labels[-1]]
            if h.count
            else np.zeros(0, dtype=bool)
        )
        if not row.any():
            blocked = True
            stop = points[-1] + 0.5 * dt
            break
        points.append(t_next)
        labels.append(int(np.flatnonzero(row)[0]))
        stop = t_next
        g = h
    theta = _representative(g.clustered.samples.theta, g.clustered.labels, labels[-1])
    return ManifoldPath(np.array(points), np.array(labels), theta, blocked, np.asarray(stop, dtype=float))
