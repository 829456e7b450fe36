"""Interior barriers (thesis ch. 7): sampling, clustering, matching and the grid search."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics import threerrr as K
from kinematics.barriers import (
    BarrierParams,
    TaskGrid,
    assemble,
    cluster,
    find_barriers,
    find_barriers_strip,
    joint_rates,
    match,
    node_manifolds,
    sample_manifolds,
    strips,
)
from kinematics.barriers.clustering import cluster_reference
from kinematics.barriers.examples import CircleWithBand, ReachTwoR
from kinematics.barriers.grid import pair_offsets
from kinematics.barriers.matching import joint_rates_reference, match_reference
from kinematics.barriers.stewart import StewartBarriers
from kinematics.barriers.threerrr import ThreeRRRBarriers, rectangles_overlap
from kinematics.stewart_collision import colliding_pairs
from robots.stewart import StewartGeometry
from robots.threerrr import ThreeRRRGeometry

G = ThreeRRRGeometry().g
RRR = ThreeRRRBarriers(G)
SG = StewartGeometry()
STEWART = StewartBarriers(np.array(SG.a), np.array(SG.b))


def leg_radii(p: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """|B_j - O_j| ``(len(phi), 3)`` for the platform centre ``p`` at orientations ``phi``."""
    pose = np.stack([np.full_like(phi, p[0]), np.full_like(phi, p[1]), phi], axis=-1)
    return np.linalg.norm(K.platform_joints(G, pose) - K.base_points(G), axis=-1)


def manifold_count(p: np.ndarray, n_phi: int = 20000) -> int:
    """Self-motion manifolds of the 3RRR at ``p`` without collisions, counted from the
    orientations alone: over an interval of phi where every leg reaches its B_j there are
    8 sheets (two elbows per leg); the two elbows of leg j meet where leg j is stretched or
    folded, at the end of the interval where it stops reaching. So an interval ending on
    the same leg at both ends holds 4 manifolds, on two different legs 2, and a full circle 8."""
    a, b = np.asarray(G[0]), np.asarray(G[1])
    phi = np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    r = leg_radii(p, phi)
    reach = (r <= a + b) & (r >= np.abs(a - b))
    ok = reach.all(axis=1)
    if ok.all():
        return 8
    if not ok.any():
        return 0
    shift = int(np.argmin(ok))  # start the circle outside an interval
    ok, reach = np.roll(ok, -shift), np.roll(reach, -shift, axis=0)
    total = 0
    edges = np.flatnonzero(np.diff(ok.astype(int)))
    for s, e in zip(edges[::2] + 1, edges[1::2], strict=True):
        left = int(np.flatnonzero(~reach[s - 1])[0])
        right = int(np.flatnonzero(~reach[(e + 1) % n_phi])[0])
        total += 4 if left == right else 2
    return total


# ----------------------------------------------------------------------------- sampling


@pytest.mark.parametrize(
    ("problem", "t"),
    [
        (RRR, np.array([0.25, 0.1])),
        (RRR, np.array([0.4, -0.1])),
        (ThreeRRRBarriers(G, collisions=True), np.array([0.25, 0.1])),
        (STEWART, np.array([-0.1, 0.66])),
        (StewartBarriers(np.array(SG.a), np.array(SG.b), collisions=True), np.array([-0.25, 0.6])),
        (CircleWithBand(), np.array([1.4])),
        (ReachTwoR(), np.array([1.2])),
    ],
    ids=[
        "3rrr-centre",
        "3rrr-side",
        "3rrr-collisions",
        "stewart",
        "stewart-collisions",
        "circle-band",
        "2r-reach",
    ],
)
def test_samples_satisfy_the_constraints(problem, t):
    s = sample_manifolds(problem, t, 120)
    assert len(s.theta) > 50
    assert np.abs(problem.residuals(s.theta, s.psi, s.t)).max() < 1e-9
    assert np.all((s.theta >= problem.lower - 1e-12) & (s.theta <= problem.upper + 1e-12))
    assert problem.admissible(s.theta, s.psi, s.t).all()


def test_sweeping_every_axis_fills_the_gaps_of_one_axis():
    """Fig. 7.3b-d: sweeping theta_1 alone leaves the circle split where it has a vertical
    tangent; sweeping both axes (Algorithm 5) gives one connected manifold."""
    p = CircleWithBand(band_low=5.0, band_high=6.0)  # no forbidden band: the full circle
    full = sample_manifolds(p, np.array([0.3]), 60)
    assert cluster(full).count == 1
    values = np.linspace(-2.2, 2.2, 60)
    on_grid = np.isclose(full.theta[:, 0, None], values[None, :], atol=1e-12).any(axis=1)
    assert 0 < on_grid.sum() < len(full.theta)
    only_theta1 = type(full)(full.t, full.theta[on_grid], full.psi[on_grid], full.step)
    assert cluster(only_theta1, sigma_c=1.0).count >= 2


def test_collisions_remove_samples():
    t = np.array([0.25, 0.1])
    free = sample_manifolds(RRR, t, 120)
    coll = sample_manifolds(ThreeRRRBarriers(G, collisions=True), t, 120)
    assert 0 < len(coll.theta) < len(free.theta)


def test_stewart_collision_filter_agrees_with_fcl_on_manifold_samples():
    """The samples kept with collisions are exactly the collision-free ones by fcl's
    pairwise test, and the ones dropped collide (legs 2 and 6 cross on this slice)."""
    t = np.array([-0.1, 0.66])
    free = sample_manifolds(STEWART, t, 200)
    kept = sample_manifolds(StewartBarriers(np.array(SG.a), np.array(SG.b), collisions=True), t, 200)
    a, b = np.array(SG.a), np.array(SG.b)
    fcl_free = np.array([not colliding_pairs(a, b, STEWART.pose(t, g)) for g in free.psi[:, 0]])
    assert 0 < fcl_free.sum() < len(free.theta)
    assert len(kept.theta) == fcl_free.sum()
    assert np.allclose(np.sort(kept.theta, axis=0), np.sort(free.theta[fcl_free], axis=0))


def test_rectangles_overlap_by_the_separating_axis_theorem():
    p1 = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    q1 = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    p2 = np.array([[0.5, -0.5], [0.5, 0.05], [1.03, -0.5]])
    q2 = np.array([[0.5, 0.5], [0.5, 1.0], [1.03, 0.5]])
    # crossing; parallel offsets just outside the width 0.035 / overhang 0.0175
    assert rectangles_overlap(p1, q1, p2, q2, 0.035, 0.0175).tolist() == [True, False, True]
    assert rectangles_overlap(p1, q1, p2, q2, 0.035, 0.0).tolist() == [True, False, False]


# ----------------------------------------------------------------------------- clustering


def test_two_elbows_of_a_2r_arm_are_two_manifolds():
    arm = ReachTwoR(l1=1.0, l2=0.6)
    s = sample_manifolds(arm, np.array([1.2]), 101)
    c = cluster(s)
    assert c.count == 2
    elbow = np.sign(s.theta[:, 1])
    assert all(len(set(elbow[c.labels == k])) == 1 for k in range(2))
    # stretched: the elbows coincide; beyond reach: nothing
    assert cluster(sample_manifolds(arm, np.array([1.6 - 1e-9]), 101)).count == 1
    assert cluster(sample_manifolds(arm, np.array([1.7]), 101)).count == 0


def test_3rrr_manifold_count_matches_the_orientation_intervals():
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(0.0, 0.5, 40), rng.uniform(-0.19, 0.41, 40)])
    seen = []
    for t in points:
        expected = manifold_count(t)
        if expected == 0:
            continue
        s = sample_manifolds(RRR, t, 200)
        c = cluster(s)
        assert c.count == expected, t
        seen.append(expected)
    assert {2, 4, 8} <= set(seen) and len(seen) >= 20
    s = sample_manifolds(RRR, np.array([0.308, -0.011]), 200)
    ref = cluster_reference(s)
    assert ref.count == 8
    assert np.array_equal(cluster(s).labels, ref.labels)


def test_cluster_factor_below_one_is_refused():
    s = sample_manifolds(ReachTwoR(), np.array([1.2]), 11)
    with pytest.raises(ValueError, match="sigma_c"):
        cluster(s, sigma_c=0.5)


# ----------------------------------------------------------------------------- matching


def test_rates_solve_the_first_order_system_with_minimum_norm():
    t = np.array([0.25, 0.1])
    s = sample_manifolds(RRR, t, 60)
    rates = joint_rates(RRR, s.theta, s.psi, s.t)
    assert np.allclose(rates, joint_rates_reference(RRR, s.theta, s.psi, s.t), atol=1e-9)
    # (7.5): some dpsi makes f_theta dtheta + f_t dt + f_psi dpsi vanish, for dt = e_x
    f_theta, f_psi, f_t = RRR.jacobians(s.theta, s.psi, s.t)
    lhs = np.einsum("nij,nj->ni", f_theta, rates[:, :, 0]) + f_t[:, :, 0]
    dpsi = -np.einsum("ni,ni->n", f_psi[:, :, 0], lhs) / np.einsum("ni,ni->n", f_psi[:, :, 0], f_psi[:, :, 0])
    assert np.abs(lhs + f_psi[:, :, 0] * dpsi[:, None]).max() < 1e-8 * np.abs(f_t).max()
    # to first order, moving along the rates keeps (7.2) satisfied
    step = 1e-6
    moved = RRR.residuals(s.theta + step * rates[:, :, 0], s.psi + step * dpsi[:, None], s.t + [step, 0.0])
    assert np.abs(moved).max() < 1e-9


@pytest.mark.parametrize("dt", [[0.0025, 0.0], [0.0, 0.003], [0.0025, -0.003]])
def test_match_kernel_equals_the_kd_tree_version(dt):
    dt = np.array(dt)
    for t in ([0.25, 0.1], [0.4, -0.1]):
        t = np.array(t)
        a = node_manifolds(RRR, t, BarrierParams(n_s=150))
        b = node_manifolds(RRR, t + dt, BarrierParams(n_s=150))
        om = match(a.clustered, b.clustered, a.rates, dt, RRR)
        assert np.array_equal(om, match_reference(a.clustered, b.clustered, a.rates, dt, RRR))
        part = match(a.clustered, b.clustered, a.rates, dt, RRR, full=False)
        assert np.array_equal(part.any(axis=0), om.any(axis=0)) and np.array_equal(
            part.any(axis=1), om.any(axis=1)
        )
        # a small step inside a region of constant topology: a one-to-one matching
        assert om.sum() == a.count == b.count
        assert np.array_equal(om.sum(axis=0), np.ones(b.count))


# ----------------------------------------------------------------------------- barriers


def test_band_barriers_at_sin_099_point_outwards():
    """Fig. 7.6e: with H = (1, 1.99) the barriers B1, B2 sit at sin t1 = 0.99 and forbid
    leaving the arc between them (where the cap of C above H exists); the traversable
    singularities at cos t1 = +-1 give no barrier."""
    grid = TaskGrid((-np.pi / 2 + 0.013,), (3 * np.pi / 2 - 0.017,), (361,))
    r = find_barriers(CircleWithBand(1.0, 1.99), grid, BarrierParams(n_s=401, sigma_m=1.5))
    assert len(r.boundary.point) == 0
    assert r.done.all()
    pts = r.interior.point[:, 0]
    dirs = np.sign(r.interior.direction[:, 0])
    assert len(pts) == 2
    b1, b2 = np.arcsin(0.99), np.pi - np.arcsin(0.99)
    step = grid.step[0]
    order = np.argsort(pts)
    assert abs(pts[order[0]] - b1) < step and dirs[order[0]] == -1
    assert abs(pts[order[1]] - b2) < step and dirs[order[1]] == 1
    inside = (grid.axis(0) > b1 + step) & (grid.axis(0) < b2 - step)
    assert (r.counts[inside] == 2).all() and (
        r.counts[~inside & (np.abs(grid.axis(0) - np.pi / 2) > 0.2)] == 1
    ).all()


def test_elusive_barrier_is_found_only_on_a_node():
    """7.2.5.1: with H = (1, 2) the manifold V = (0, 2) exists only at t1 = pi/2; a grid
    with a node there finds the bidirectional barrier, a grid without misses it."""
    band = CircleWithBand(1.0, 2.0)
    params = BarrierParams(n_s=401, sigma_m=1.5)
    on = TaskGrid((np.pi / 2 - 0.5,), (np.pi / 2 + 0.5,), (101,))
    r = find_barriers(band, on, params)
    assert r.counts[50] == 2 and (np.delete(r.counts, 50) == 1).all()
    assert sorted(np.sign(r.interior.direction[:, 0]).tolist()) == [-1.0, 1.0]
    assert np.allclose(np.sort(r.interior.point[:, 0]), np.pi / 2 + np.array([-0.5, 0.5]) * on.step[0])
    off = TaskGrid((np.pi / 2 - 0.5,), (np.pi / 2 + 0.5,), (100,))
    assert len(find_barriers(band, off, params).interior.point) == 0


def test_reach_boundary_forbids_leaving_the_workspace():
    grid = TaskGrid((0.2,), (1.8,), (33,))
    r = find_barriers(ReachTwoR(1.0, 0.6), grid, BarrierParams(n_s=61))
    assert len(r.interior.point) == 0
    b = r.boundary
    assert len(b.point) == 2
    order = np.argsort(b.point[:, 0])
    # the annulus 0.4 <= t <= 1.6
    assert abs(b.point[order[0], 0] - 0.4) <= grid.step[0] and b.direction[order[0], 0] < 0
    assert abs(b.point[order[1], 0] - 1.6) <= grid.step[0] and b.direction[order[1], 0] > 0


def test_strips_assemble_to_the_whole_grid():
    grid = TaskGrid((0.05, -0.1), (0.45, 0.3), (9, 7))
    params = BarrierParams(n_s=80)
    parts = [find_barriers_strip(RRR, grid, params, a, b) for a, b in strips(grid.counts[0], 3)]
    r = assemble(grid, parts)
    whole = find_barriers(RRR, grid, params)
    assert [p.start for p in parts] == [0, 3, 6]
    assert np.array_equal(r.counts, whole.counts)
    assert np.array_equal(np.sort(r.barriers.point, axis=0), np.sort(whole.barriers.point, axis=0))
    partial = assemble(grid, parts[:2])
    assert partial.done.tolist() == [True] * 6 + [False] * 3
    assert (partial.counts[6:] == 0).all() and np.array_equal(partial.counts[:6], whole.counts[:6])


def test_pair_offsets_visit_each_neighbour_pair_once():
    for m, count in ((1, 1), (2, 4), (3, 13)):
        offs = pair_offsets(m)
        assert len(offs) == count
        assert not {tuple(-np.array(o)) for o in offs} & set(offs)


def test_3rrr_small_grid_barriers_sit_where_two_legs_are_stretched_or_folded():
    """7.3.3, fig. 7.14 at low resolution: the workspace is the reachable workspace, and the
    interior barriers lie where two serial limbs are simultaneously stretched or folded."""
    grid = TaskGrid((0.0, -0.19), (0.5, 0.41), (26, 31))
    params = BarrierParams(n_s=120)
    r = find_barriers(RRR, grid, params)
    # workspace: some orientation reaches every leg (interior nodes of the mask)
    x, y = grid.axis(0), grid.axis(1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    phi = np.linspace(-np.pi, np.pi, 2000, endpoint=False)
    a, b = np.asarray(G[0]), np.asarray(G[1])
    reach = np.array(
        [
            (((rr := leg_radii(np.array([px, py]), phi)) <= a + b) & (rr >= abs(a - b))).all(axis=1).any()
            for px, py in zip(X.ravel(), Y.ravel(), strict=True)
        ]
    ).reshape(X.shape)
    assert np.mean((r.counts > 0) == reach) > 0.97
    inner = r.interior
    assert len(inner.point) >= 8
    on_double_limit = 0
    h = grid.step.max() * 1.5
    for p in inner.point:
        rr = leg_radii(p, phi)
        near = (np.abs(rr - (a + b)) < h) | (np.abs(rr - abs(a - b)) < h)
        on_double_limit += bool((near.sum(axis=1) >= 2).any())
    assert on_double_limit >= 0.9 * len(inner.point)


# ----------------------------------------------------------------------------- HyReCRo (7.4)


def test_hyrecro_branch_workspaces_are_mirror_images_with_a_void_at_foot_a():
    from kinematics.barriers.hyrecro import HyReCRoSlice, attainable
    from robots.hyrecro import HyReCRoGeometry

    s = HyReCRoSlice(HyReCRoGeometry(drho=7.5).g, np.eye(3), n_a=3000)
    rng = np.random.default_rng(0)
    assert s.branches() == [(0, -1), (0, 1)]
    assert attainable(s, np.array([40.0, 0.0]), rng).tolist() == [False, True]
    assert attainable(s, np.array([-40.0, 0.0]), rng).tolist() == [True, False]
    assert attainable(s, np.array([0.0, 0.0]), rng).tolist() == [False, False]
    # out of reach of the legs
    assert attainable(s, np.array([0.0, 60.0]), rng).tolist() == [False, False]


def test_hyrecro_barriers_from_hand_built_branch_masks():
    from kinematics.barriers.hyrecro import barriers_from_masks

    grid = TaskGrid((0.0, 0.0), (4.0, 2.0), (5, 3))
    masks = np.zeros((5, 3, 2), dtype=bool)
    masks[:3, :, 0] = True  # WS_0: x <= 2
    masks[2:, :, 1] = True  # WS_1: x >= 2
    r = barriers_from_masks(grid, masks)
    assert r.counts[:, 0].tolist() == [1, 1, 2, 1, 1]
    # branch 0 cannot go right past x = 2 (into WS_1 only: interior), branch 1 not left
    inner = r.interior
    right = inner.direction[:, 0] > 0
    assert np.allclose(inner.point[right, 0], 2.5) and np.allclose(inner.point[~right, 0], 1.5)
    assert len(r.boundary.point) == 0
    # 3 rows, straight and two diagonals per row except at the edges: 3 + 2 + 2 each way
    assert right.sum() == 7 and (~right).sum() == 7
    # the result keeps the branch workspaces and says which branch each point stops: moving
    # right out of x = 2 stops branch 0 only, moving left out of it branch 1 only
    assert np.array_equal(r.masks, masks) and r.sigma.tolist() == [[0, -1], [0, 1]]
    blocked = r.blocked()
    east = r.barriers.direction[:, 0] > 0
    assert blocked[east].tolist() == [[True, False]] * 7
    assert blocked[~east].tolist() == [[False, True]] * 7
