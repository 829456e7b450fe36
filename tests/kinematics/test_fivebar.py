"""5R kinematics (thesis 4.3.1, figs. 4.11-4.13): FK/IK residuals, counts, round trips,
singularities and the workspace split."""

import numpy as np

from kinematics import fivebar as K

EQUAL = (1.0, 1.0, 1.0, 1.0, 1.0)
SHORT = (0.3, 1.0, 1.0, 0.3, 1.0)


def random_design(rng):
    return tuple(float(v) for v in rng.uniform(0.3, 1.5, 5))


def test_fk_residuals_and_counts_on_random_designs():
    rng = np.random.default_rng(0)
    for _ in range(5):
        g = random_design(rng)
        q = rng.uniform(-np.pi, np.pi, (500, 2))
        q0 = q.copy()
        f = K.forward(g, q)
        assert np.array_equal(q, q0)
        assert f.pose.shape == (500, 2, 2)
        # every solution, complex ones included, satisfies both circle equations
        assert np.max(np.abs(K.constraint_residuals(g, q[:, None, :], f.pose))) < 1e-12
        # real solutions come in pairs (both or none)
        assert np.all(f.real[:, 0] == f.real[:, 1])
        assert 0 < f.real.mean() < 1


def test_ik_four_working_modes_and_round_trip():
    rng = np.random.default_rng(0)
    g = random_design(rng)
    q = rng.uniform(-np.pi, np.pi, (400, 2))
    f = K.forward(g, q)
    rows, cols = np.nonzero(f.real)
    p = f.pose[rows, cols].real
    qi = K.inverse(g, p)
    assert qi.shape == (len(p), 4, 2)
    assert np.max(np.abs(K.constraint_residuals(g, qi, p[:, None, :]))) < 1e-12
    # the joints the pose came from are one of the four working modes
    d = np.abs(np.angle(np.exp(1j * (qi.real - q[rows, None, :]))))
    assert np.max(np.min(np.max(d, axis=-1), axis=-1)) < 1e-9


def test_ik_complex_out_of_reach():
    qi = K.inverse(EQUAL, np.array([5.0, 0.0]))
    assert np.all(np.abs(qi.imag).max(axis=-1) > 0.1)
    assert np.max(np.abs(K.constraint_residuals(EQUAL, qi, np.array([5.0, 0.0])))) < 1e-12


def test_parallel_singularities_are_double_fk_solutions():
    curves = K.parallel_curves(EQUAL, 121)
    assert curves
    for q, p in curves:
        f = K.forward(EQUAL, q)
        assert np.all(f.multiplicity == 2)
        assert np.all(f.real)
        assert np.max(np.abs(f.pose[:, 0, :] - p)) < 1e-6
        assert np.max(np.abs(K.det_parallel(EQUAL, q, p))) < 1e-6


def test_serial_singularities_have_a_straight_leg():
    curves = K.serial_curves((0.8, 1.1, 0.9, 0.7, 1.2), 361)
    assert {c[2] for c in curves} >= {"leg 1 stretched", "leg 2 stretched", "leg 1 folded"}
    for q, p, _ in curves:
        g = (0.8, 1.1, 0.9, 0.7, 1.2)
        assert np.max(np.abs(K.constraint_residuals(g, q, p))) < 1e-9
        assert np.max(np.min(np.abs(K.det_serial(g, q, p)), axis=-1)) < 1e-9


def test_non_assemblable_region_matches_fk():
    theta, count = K.assembly_grid(EQUAL, 41)
    T1, T2 = np.meshgrid(theta, theta, indexing="ij")
    f = K.forward(EQUAL, np.stack([T1, T2], axis=-1))
    assert np.array_equal(count, 2 * f.real[..., 0])
    assert (count == 0).any() and (count == 2).any()


def test_workspace_splits_when_proximal_links_shrink():
    assert K.workspace_components(EQUAL) == 1
    assert K.workspace_components(SHORT) == 2
    # short proximal links: singularity-free (fig. 4.11b)
    assert K.parallel_curves(SHORT, 91) == []
    assert K.parallel_curves(EQUAL, 91) != []


def test_workspace_boundary_is_reachable_and_serial():
    for line in K.workspace_boundary(SHORT):
        qi = K.inverse(SHORT, line)
        real = np.all(np.abs(qi.imag) <= 1e-6, axis=-1)
        assert real.any(axis=-1).all()


def test_real_plane_circles_meet_at_the_fk_solutions():
    q = np.array([1.9, 1.2])
    rp = K.real_plane(EQUAL, q)
    assert len(rp["intersections"]) == 2
    for pt in rp["intersections"]:
        assert abs(np.linalg.norm(pt - rp["B1"]) - 1.0) < 1e-12
        assert abs(np.linalg.norm(pt - rp["B2"]) - 1.0) < 1e-12


def test_degenerate_b1_equals_b2_is_flagged():
    # B1 = B2 = (0.5, sqrt(3)/2) for l1 = l4 = d = 1
    q = np.array([np.pi / 3, 2 * np.pi / 3])
    assert K.forward(EQUAL, q).degenerate
    assert not K.forward(EQUAL, q + 0.1).degenerate


def test_parallel_curves_lie_in_the_joint_square_and_bound_both_forbidden_parts():
    """The joint-plane locus is drawn in [-pi, pi)^2: its contour on the torus is wrapped back
    and split, so both borders of the non-assemblable region (theta1 < 0 and > 0) survive."""
    curves = K.parallel_curves(EQUAL, 181)
    q = np.concatenate([c for c, _ in curves])
    assert np.all((q >= -np.pi) & (q < np.pi))
    b1, b2 = K.elbows(EQUAL, q)
    assert np.allclose(np.hypot(*(b2 - b1).T), 2.0, atol=1e-6)
    assert (q[:, 0] > 1.5).sum() > 50 and (q[:, 0] < -1.5).sum() > 50
