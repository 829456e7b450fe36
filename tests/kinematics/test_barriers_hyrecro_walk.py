"""Foot B of the HyReCRo moved on one IK branch until its workspace ends (thesis 7.4.1, fig.
7.18): the walk stops exactly where the branch mask turns empty, and the robot is posed at
the last node on the requested branch with the constraints met."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinematics import hyrecro as K
from kinematics.barriers import TaskGrid
from kinematics.barriers.hyrecro import (
    HyReCRoSlice,
    attainable,
    branch_index,
    branch_posture,
    walk_branch,
)
from kinematics.hyrecro import collision as C
from robots.hyrecro import HyReCRoGeometry

#: the design of 7.4.2 (b = p = 4, h = 16, t = 15.6, rho0 = 19, drho = 7.5 cm), 7.20: R = I
SLICE = HyReCRoSlice(HyReCRoGeometry(drho=7.5).g, np.eye(3), n_a=2000)
#: x = 20, 30, 40, 50, 60 cm; y = -10, 0, 10 cm
GRID = TaskGrid((20.0, -10.0), (60.0, 10.0), (5, 3))


def _hand_masks() -> np.ndarray:
    """WS of sigma_2 = +1 (index 1) is x >= 40 (i >= 2); WS of sigma_2 = -1 is empty."""
    masks = np.zeros((5, 3, 2), dtype=bool)
    masks[2:, :, 1] = True
    return masks


def _check_posture(s: HyReCRoSlice, p: np.ndarray, joints: np.ndarray, sigma2: int) -> None:
    """The joints put foot B at p with the slice's orientation (FK residual < 1e-9), within
    the joint limits, on branch sigma_2 (cos theta_A has its sign, eq. 5.60), legs apart."""
    fk = K.forward(s.g, joints[None])
    assert fk.real[0]
    residual = np.abs(np.real(fk.T_B_A[0]) - s.pose(p)).max()
    assert residual < 1e-9
    rho0, drho = s.g[2], s.g[3]
    assert np.all(joints[:8] >= rho0 - 1e-9) and np.all(joints[:8] <= rho0 + drho + 1e-9)
    assert np.sign(np.cos(joints[8])) == sigma2
    inter = np.real(fk.intermediate)
    assert not C.postures_collide(s.g, inter, joints[None, 8:])[0]


def test_the_walk_stops_at_the_last_node_of_the_branch_mask():
    masks = _hand_masks()
    plus = branch_index(SLICE, +1)
    assert plus == 1 and branch_index(SLICE, -1) == 0
    w = walk_branch(SLICE, GRID, np.array([60.0, 0.0]), plus, np.array([20.0, 0.0]), masks)
    assert w.blocked and w.sigma == (0, 1) and w.given_up == 0
    assert w.index.tolist() == [[4, 1], [3, 1], [2, 1]]  # x = 60, 50, 40
    assert w.blocked_index.tolist() == [1, 1] and np.allclose(w.blocked_point, [30.0, 0.0])
    assert np.allclose(w.stop, [35.0, 0.0])  # the barrier point of 7.4.1 between 40 and 30
    assert np.allclose(w.posture.p, [40.0, 0.0])
    _check_posture(SLICE, w.posture.p, w.posture.joints, +1)
    assert w.posture.clearance > 0 and w.posture.pair in C.SELF_PAIRS
    # the node beyond is out of the hand-built mask only: the real R_f there is not empty
    assert w.beyond is not None and w.beyond.within_limits > w.beyond.colliding
    # a diagonal walk stays on the grid line and stops the same way
    d = walk_branch(SLICE, GRID, np.array([60.0, 10.0]), plus, np.array([20.0, -10.0]), masks)
    assert d.index.tolist() == [[4, 2], [3, 2], [2, 1]] and d.blocked_index.tolist() == [1, 0]
    # towards a target inside the mask the walk arrives
    inside = walk_branch(SLICE, GRID, np.array([40.0, -10.0]), plus, np.array([60.0, 10.0]), masks)
    assert not inside.blocked and inside.beyond is None
    assert inside.index[-1].tolist() == [4, 2] and np.allclose(inside.stop, [60.0, 10.0])
    # a start out of the branch's workspace is refused
    with pytest.raises(ValueError, match="start"):
        walk_branch(SLICE, GRID, np.array([30.0, 0.0]), plus, np.array([60.0, 0.0]), masks)
    with pytest.raises(ValueError, match="start"):
        walk_branch(SLICE, GRID, np.array([60.0, 0.0]), 0, np.array([20.0, 0.0]), masks)


def test_the_posture_is_a_point_of_rf_on_the_requested_branch():
    rng = np.random.default_rng(0)
    for sigma2, p in ((+1, np.array([40.0, 0.0])), (-1, np.array([-40.0, 10.0]))):
        post = branch_posture(SLICE, p, branch_index(SLICE, sigma2), rng)
        _check_posture(SLICE, p, post.joints, sigma2)
        # the R_f point (phi1B, phi2B, yB) of Case 2 gives the same posture again
        again = K.posture_at(SLICE.g, SLICE.pose(p), post.rf[None], 0.0, float(sigma2))
        assert np.allclose(np.real(again.joints[0]), post.joints, atol=1e-12)


def test_foot_b_on_sigma2_plus_stops_where_the_legs_would_collide():
    """Fig. 7.18 on one row (y = 5 cm, just above foot A): from the right component towards
    the left, WS of sigma_2 = +1 computed node by node (Algorithm 1 with the collision
    test). The walk stops at the last node of WS_+1; beyond it the joint limits still allow
    postures, but all of them make the legs collide, and without the collision test the same
    walk goes on: the barrier comes from the legs' interference (7.4.2.1)."""
    grid = TaskGrid((-60.0, 5.0), (60.0, 10.0), (25, 2))  # x every 5 cm
    w = walk_branch(
        SLICE, grid, np.array([60.0, 5.0]), 1, np.array([-60.0, 5.0]), rng=np.random.default_rng(1)
    )
    assert w.blocked and w.points[0].tolist() == [60.0, 5.0]
    assert w.points[-1, 0] < 0  # on branch +1 past foot A, into the left half
    on = attainable(SLICE, w.blocked_point, np.random.default_rng(2))
    assert not on[1]  # the node beyond is out of WS of sigma_2 = +1 ...
    assert on[0]  # ... and in WS of sigma_2 = -1: an interior barrier
    b = w.beyond
    assert b is not None and b.legs_collide and b.within_limits >= 3 and "body_A" in b.pair
    _check_posture(SLICE, w.points[-1], w.posture.joints, +1)
    assert 0 < w.posture.clearance < 5.0  # cm: the legs are close at the last node
    free = dataclasses.replace(SLICE, collisions=False)
    f = walk_branch(
        free, grid, np.array([60.0, 5.0]), 1, np.array([-60.0, 5.0]), rng=np.random.default_rng(1)
    )
    assert f.points[-1, 0] < w.points[-1, 0]


def test_leg_clearance_is_zero_exactly_for_interfering_postures():
    rng = np.random.default_rng(3)
    p = np.array([-35.0, 5.0])  # beyond the barrier above: every posture collides
    reg = K.feasible_region(SLICE.g, SLICE.pose(p), 4000, rng)[1]
    full = K.posture_at(SLICE.g, SLICE.pose(p), reg.points, 0.0, 1.0)
    inter, theta = np.real(full.intermediate), np.real(full.joints[:, 8:])
    hit = C.postures_collide(SLICE.g, inter, theta)
    assert hit.all() and len(hit) > 0
    assert np.all(C.leg_clearance(SLICE.g, inter, theta)[0] == 0.0)
    post = branch_posture(SLICE, np.array([40.0, 5.0]), 1, rng)  # free, apart
    d, pair = C.leg_clearance(SLICE.g, post.intermediate[None], post.joints[None, 8:])
    assert d[0] == post.clearance > 0 and C.SELF_PAIRS[int(pair[0])] == post.pair
