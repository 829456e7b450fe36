"""Moving the task point on one self-motion manifold until it vanishes (fig. 7.18)."""

from __future__ import annotations

import numpy as np

from kinematics.barriers import BarrierParams, TaskGrid, node_manifolds
from kinematics.barriers.examples import CircleWithBand
from kinematics.barriers.follow import follow_manifold, grid_line

BAND = CircleWithBand(1.0, 1.99)
GRID = TaskGrid((0.9,), (1.9,), (71,))
PARAMS = BarrierParams(n_s=401, sigma_m=1.5)


def _cap_label(t1: float) -> int:
    """The manifold of the node nearest t1 that lies above the band (theta_2 >= 1.99)."""
    g = node_manifolds(BAND, GRID.node(grid_line(GRID, np.array([t1]), np.array([t1]))[0]), PARAMS)
    assert g.count == 2
    above = [k for k in range(2) if g.clustered.samples.theta[g.clustered.labels == k, 1].min() >= 1.99]
    assert len(above) == 1
    return above[0]


def test_the_cap_manifold_is_blocked_at_barrier_b1():
    """Between B1 and B2 (sin t1 > 0.99) the cap of C above H exists; leaving the arc on it
    crosses B1 in its forbidden direction: the walk stops there, the other manifold goes on."""
    start, target = np.array([np.pi / 2]), np.array([1.0])
    cap = _cap_label(np.pi / 2)
    path = follow_manifold(BAND, GRID, PARAMS, start, cap, target)
    b1 = np.arcsin(0.99)
    assert path.blocked
    assert abs(path.stop[0] - b1) < GRID.step[0]
    assert path.points[-1, 0] > b1 and path.theta[1] >= 1.99
    free = follow_manifold(BAND, GRID, PARAMS, start, 1 - cap, target)
    assert not free.blocked and abs(free.points[-1, 0] - 1.0) < GRID.step[0]
    assert len(free.points) == len(grid_line(GRID, start, target))


def test_the_forbidden_direction_only_blocks_one_way():
    """Entering the arc across B1 (its allowed direction) is not blocked."""
    path = follow_manifold(BAND, GRID, PARAMS, np.array([1.0]), 0, np.array([np.pi / 2]))
    assert not path.blocked and abs(path.stop[0] - np.pi / 2) < GRID.step[0]
