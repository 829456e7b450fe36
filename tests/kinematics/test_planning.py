"""The lattice A* of kinematics.planning: optimal against a plain Dijkstra, respects validity,
det sign and solution continuity, wraps periodic axes; helpers (segments, winding numbers)."""

import numpy as np
import pytest

from kinematics import planning as P


def _toy(n: int = 24, periodic: bool = False):
    """One solution per cell whose features are the joints (always a continuation), with a
    wall of invalid cells at x = 0 except a gap near y = 0.8."""
    lat = P.Lattice(np.array([-1.0, -1.0]), np.array([1.0, 1.0]), (n, n), np.array([periodic, False]))
    q = lat.points()
    feat = np.concatenate([q, np.zeros((len(q), 1))], axis=-1)[:, None, :]
    real = np.ones((len(q), 1), dtype=bool)
    wall = (np.abs(q[:, 0]) < 0.05) & (q[:, 1] < 0.7)
    valid = ~wall[:, None]
    sign = np.ones((len(q), 1), dtype=np.int8)
    return lat, q, feat, real, valid, sign


def test_astar_matches_dijkstra_and_goes_through_the_gap():
    lat, q, feat, real, valid, sign = _toy()
    start = lat.nearest(np.array([-0.9, -0.9]))
    goal = lat.nearest(np.array([0.9, -0.9]))
    res = P.astar(lat, feat, real, valid, sign, np.array([start]), np.array([goal]))
    assert res.found and res.nodes[0] == start and res.nodes[-1] == goal
    path = q[res.nodes]
    assert valid[res.nodes, 0].all()
    assert path[:, 1].max() >= 0.7  # it had to climb to the gap
    steps = np.abs(np.diff(np.array(np.unravel_index(res.nodes, lat.shape)).T, axis=0))
    assert steps.max() == 1  # 8-connected moves only
    assert P.path_length(path) == pytest.approx(
        P.astar_reference(lat, feat, real, valid, sign, np.array([start]), np.array([goal]))
    )


def test_astar_refuses_a_sign_change_and_a_closed_wall():
    lat, q, feat, real, valid, sign = _toy()
    start, goal = lat.nearest(np.array([-0.9, 0.0])), lat.nearest(np.array([0.9, 0.0]))
    flipped = np.where(q[:, :1] > 0, -1, 1).astype(np.int8)
    assert not P.astar(lat, feat, real, valid, flipped, np.array([start]), np.array([goal])).found
    closed = valid & ~(np.abs(q[:, :1]) < 0.05)
    res = P.astar(lat, feat, real, closed, sign, np.array([start]), np.array([goal]))
    assert not res.found and res.expanded > 0.4 * lat.size  # it searched the left half


def test_reachable_is_what_a_search_can_reach():
    lat, q, feat, real, valid, sign = _toy(16)
    closed = valid & ~(np.abs(q[:, :1]) < 0.1)  # a wall without a gap: two halves
    start = lat.nearest(np.array([-0.9, 0.0]))
    seen = P.reachable(lat, np.array([start]), feat, closed & real, sign)
    assert seen.shape == real.shape
    assert np.array_equal(seen[:, 0], closed[:, 0] & (q[:, 0] < 0))  # the left half, valid cells
    for cell in (lat.nearest(np.array([-0.2, 0.9])), lat.nearest(np.array([0.5, 0.0]))):
        d = P.astar_reference(lat, feat, real, closed, sign, np.array([start]), np.array([cell]))
        assert seen[cell, 0] == np.isfinite(d)
    # with the gap (the toy's own wall) everything valid is one region; a flipped det sign
    # on the right half cuts it again
    assert np.array_equal(P.reachable(lat, np.array([start]), feat, valid, sign)[:, 0], valid[:, 0])
    flipped = np.where(q[:, :1] > 0, -1, 1).astype(np.int8)
    assert not P.reachable(lat, np.array([start]), feat, valid, flipped)[q[:, 0] > 0].any()


def test_astar_blocks_a_handover_to_another_solution():
    """Two solutions per cell. For x > 0 solution 0 turns complex (its continuation is no
    longer valid); the nearest *real* solution there is solution 1, but taking it would be a
    jump between branches: the edge must not exist. Two equally near solutions (ambiguous
    continuation) give no edge either."""
    lat, q, _, _, _, _ = _toy(16)
    n = len(q)
    right = q[:, 0] > 0
    feat = np.zeros((n, 2, 3))
    feat[:, 0, :2], feat[:, 1, :2] = q, q
    feat[:, 1, 2] = np.where(right, 0.6, 6.0)
    feat[:, 0, 2] = np.where(right, 0.1, 0.0)
    real = np.ones((n, 2), dtype=bool)
    real[right, 0] = False
    sign = np.ones((n, 2), dtype=np.int8)
    start = lat.nearest(np.array([-0.9, 0.0])) * 2
    goal_cell = lat.nearest(np.array([0.9, 0.0]))
    res = P.astar(lat, feat, real, real.copy(), sign, np.array([start]), np.array([goal_cell * 2 + 1]))
    assert not res.found and res.expanded > 0
    real[:] = True
    feat[right, 0, 2], feat[right, 1, 2] = 1.0, 1.0001
    res = P.astar(lat, feat, real, real.copy(), sign, np.array([start]), np.array([goal_cell * 2]))
    assert not res.found
    feat[right, 1, 2] = 3.0  # unambiguous again: the continuation exists
    res = P.astar(lat, feat, real, real.copy(), sign, np.array([start]), np.array([goal_cell * 2]))
    assert res.found


def test_periodic_axis_wraps():
    lat, q, feat, real, valid, sign = _toy(24, periodic=True)
    # features must wrap too on the periodic axis: use (cos, sin) of the angle pi x
    ang = np.pi * q[:, 0]
    feat = np.stack([np.cos(ang), np.sin(ang), q[:, 1]], axis=-1)[:, None, :]
    wall = (np.abs(q[:, 0]) < 0.05)[:, None]  # a full wall at x = 0: only the seam is open
    start, goal = lat.nearest(np.array([-0.5, 0.0])), lat.nearest(np.array([0.5, 0.0]))
    res = P.astar(lat, feat, real, valid & ~wall, sign, np.array([start]), np.array([goal]))
    assert res.found
    xs = q[res.nodes, 0]
    assert xs.min() == pytest.approx(-1.0)  # crossed the seam at x = -1 = +1


def test_lattice_nearest_and_points():
    lat = P.Lattice(np.array([0.0, -np.pi]), np.array([1.0, np.pi]), (11, 8), np.array([False, True]))
    pts = lat.points()
    assert pts.shape == (88, 2) and np.allclose(lat.step, [0.1, np.pi / 4])
    assert np.allclose(pts[lat.nearest(np.array([0.31, np.pi - 0.1]))], [0.3, -np.pi])
    with pytest.raises(ValueError):
        P.Lattice(np.array([0.0]), np.array([1.0]), (4,), np.array([False]))


def test_segments_lengths_and_winding():
    seg = P.straight_line(np.array([0.0, 0.0]), np.array([1.0, 0.0]), 0.1)
    assert len(seg) == 11 and np.allclose(np.diff(seg[:, 0]), 0.1)
    dense = P.densify(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), 0.3)
    assert np.max(np.linalg.norm(np.diff(dense, axis=0), axis=-1)) <= 0.3 + 1e-12
    assert P.path_length(dense) == pytest.approx(2.0)
    t = np.linspace(0, 2 * np.pi, 50)
    circle = np.stack([np.cos(t), np.sin(t)], axis=-1)
    assert P.winding_number(circle, np.zeros(2)) == 1
    assert P.winding_number(circle[::-1], np.zeros(2)) == -1
    assert P.winding_number(circle, np.array([2.0, 0.0])) == 0
    q = np.array([3.0, 0.0])
    assert np.allclose(
        P.wrap_near(q, np.array([-3.0, 0.0]), np.array([True, False]), np.array([2 * np.pi, 1.0])),
        [3.0 - 2 * np.pi, 0.0],
    )


def test_shortcut_pulls_a_staircase_around_an_obstacle():
    # a staircase from (0, 0) to (1, 1) around a disc of radius 0.3 at (0.6, 0.3)
    steps = np.arange(0, 11) / 10
    stair = np.concatenate([np.stack([0 * steps, steps], -1), np.stack([steps[1:], 0 * steps[1:] + 1], -1)])
    centre, radius = np.array([0.6, 0.3]), 0.3
    checked: list[tuple[int, int]] = []

    def ok(i: int, j: int) -> bool:
        checked.append((i, j))
        seg = P.straight_line(stair[i], stair[j], 0.01)
        return bool(np.all(np.linalg.norm(seg - centre, axis=-1) > radius))

    kept = P.shortcut(len(stair), ok)
    assert kept[0] == 0 and kept[-1] == len(stair) - 1 and kept == sorted(kept)
    assert all(ok(i, j) for i, j in zip(kept[:-1], kept[1:], strict=True))
    short = stair[kept]
    assert P.path_length(short) < P.path_length(stair) - 0.3  # 2.0 -> about 1.5
    assert P.path_length(short) > np.sqrt(2)  # the straight chord crosses the disc
    assert len(checked) < 4 * len(kept) * np.log2(len(stair))
    # a free plane: one chord, start to end, found by the first check
    checked.clear()
    assert P.shortcut(len(stair), lambda i, j: True) == [0, len(stair) - 1] and len(checked) == 0
    assert P.shortcut(1, ok) == [0]


def test_densify_indexed_keeps_every_vertex():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.05]])
    dense, index = P.densify_indexed(path, 0.3)
    assert np.allclose(dense[index], path) and index[-1] == len(dense) - 1
    assert np.allclose(dense, P.densify(path, 0.3))
    lat = P.Lattice(np.array([-np.pi, 0.0]), np.array([np.pi, 1.0]), (16, 5), np.array([True, False]))
    q = np.array([[np.pi - 0.01, 0.5], [-3.0, 2.0], [0.3, -1.0]])
    assert lat.nearest_many(q).tolist() == [lat.nearest(x) for x in q]


def test_arc_length_samples_are_even_in_length():
    # a path sampled finely on its first half and coarsely on its second
    path = np.concatenate(
        [np.linspace([0.0, 0.0], [1.0, 0.0], 101), np.linspace([1.0, 0.0], [1.0, 1.0], 11)[1:]]
    )
    idx = P.arc_length_samples(path, 21)
    assert idx[0] == 0 and idx[-1] == len(path) - 1 and np.all(np.diff(idx) >= 0)
    pos = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=-1))])[idx]
    assert np.allclose(pos, np.linspace(0, 2, 21), atol=0.1 + 1e-9)  # within one coarse step
    assert np.sum(idx <= 100) == 11  # half the frames on the first (dense) half
    assert P.arc_length_samples(path[:1], 5).tolist() == [0]
    assert P.arc_length_samples(np.zeros((4, 2)), 5).tolist() == [0]


def test_astar_stops_when_its_caller_cancels():
    """The compiled search reads the stop flag of :func:`kinematics.cancel.stop_flag`: a
    stop requested before it starts ends it at its first look; a caller that never stops
    gets the uncancelled path."""
    from kinematics.cancel import Cancelled, cancellable

    lat, q, feat, real, valid, sign = _toy()
    ends = np.array([lat.nearest(np.array([-0.9, -0.9]))]), np.array([lat.nearest(np.array([0.9, -0.9]))])
    plain = P.astar(lat, feat, real, valid, sign, *ends)
    with cancellable(lambda: True), pytest.raises(Cancelled):
        P.astar(lat, feat, real, valid, sign, *ends)
    with cancellable(lambda: False):
        kept = P.astar(lat, feat, real, valid, sign, *ends)
    assert np.array_equal(kept.nodes, plain.nodes) and kept.expanded == plain.expanded > 0


def test_the_stop_flag_follows_the_stop_condition():
    import threading

    from kinematics.cancel import cancellable, stop_flag

    stop = threading.Event()
    with stop_flag() as outside:
        assert not outside[0]
    with cancellable(stop.is_set), stop_flag() as flag:
        assert not flag[0]
        stop.set()
        assert stop.wait(1) and _eventually(lambda: bool(flag[0]))


def _eventually(cond, timeout: float = 30.0) -> bool:
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return False
