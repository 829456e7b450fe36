"""3RPR kinematics (thesis 3.4): general sextic and analytic cubic, quadruple solutions on
the gamma-curves, singularity slices, nonsingular transitions (3.48), (3.49)."""

import numpy as np
import pytest

from kinematics import threerpr as K
from kinematics import tracking

THESIS = (1.1, 0.3, 0.0, 0.7, 0.4, 0.0)


def random_design(rng):
    c2, c3, d3 = rng.uniform(0.5, 1.5), rng.uniform(-0.5, 1.0), rng.uniform(0.2, 1.0)
    l2, l3, beta = rng.uniform(0.3, 1.0), rng.uniform(0.3, 1.0), rng.uniform(0.3, 2.5)
    return (c2, c3, d3, l2, l3, beta)


def random_poses(rng, n):
    return np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-np.pi, np.pi, n)])


def pose_distance(sols, pose):
    d = np.abs(sols[..., :2] - pose[..., None, :2]).max(axis=-1)
    dphi = np.abs(np.angle(np.exp(1j * (sols[..., 2].real - pose[..., None, 2]))))
    return np.maximum(d, dphi) + np.abs(sols[..., 2].imag)


@pytest.mark.parametrize("solver", ["general", "analytic"])
def test_six_solutions_residuals_and_round_trip(solver):
    rng = np.random.default_rng(0)
    for _ in range(4):
        g = random_design(rng) if solver == "general" else (*random_design(rng)[:2], 0.0, 0.7, 0.4, 0.0)
        pose = random_poses(rng, 400)
        rho = K.inverse(g, pose)
        rho0 = rho.copy()
        f = K.forward_general(g, rho) if solver == "general" else K.forward_analytic(g, rho)
        assert np.array_equal(rho, rho0)
        assert f.pose.shape == (400, 6, 3)
        res = np.abs(K.constraint_residuals(g, rho[:, None, :], f.pose))
        assert res.max() < 1e-9
        # the pose the joints came from is among the six (FK o IK = id)
        assert pose_distance(f.pose, pose).min(axis=-1).max() < 1e-8
        # complex solutions come in conjugate pairs: an even number of real ones
        assert np.all(f.real.sum(axis=-1) % 2 == 0)


def test_cubic_coefficients_vanish_at_cos_phi():
    rng = np.random.default_rng(0)
    pose = random_poses(rng, 200)
    rho = K.inverse(THESIS, pose)
    k = K.cubic_coefficients(THESIS, rho)
    psi = np.cos(pose[:, 2])
    p = k[:, 0] * psi**3 + k[:, 1] * psi**2 + k[:, 2] * psi + k[:, 3]
    assert np.max(np.abs(p) / np.abs(k).max(axis=-1)) < 1e-12


def test_general_and_analytic_agree_on_flat_design():
    rng = np.random.default_rng(0)
    rho = K.inverse(THESIS, random_poses(rng, 200))
    fa = K.forward_analytic(THESIS, rho)
    fg = K.forward_general(THESIS, rho)
    # every analytic solution, complex ones too, is matched by a general one (phi wrapped)
    assert matched_distance(fa.pose, fg.pose).max() < 1e-9
    assert np.array_equal(fa.real.sum(-1), fg.real.sum(-1))


def matched_distance(a, b):
    """For each solution of ``a (n, 6, 3)``, the distance to the nearest of ``b``: the max
    of |dx|, |dy| and the wrapped |dphi| (plus |Im dphi|)."""
    diff = a[:, :, None, :] - b[:, None, :, :]
    dphi = np.abs(np.angle(np.exp(1j * diff[..., 2].real))) + np.abs(diff[..., 2].imag)
    return np.maximum(np.abs(diff[..., :2]).max(axis=-1), dphi).min(axis=-1)


def leg_lengths_squared(g, pose):
    """|AB|^2, |CD|^2, |FE|^2 written out from the frames of the module docstring (thesis
    3.4): B = (x, y), D = B + l2 e(phi), E = B + l3 e(phi + beta); complex-safe."""
    c2, c3, d3, l2, l3, beta = g
    x, y, phi = pose[..., 0], pose[..., 1], pose[..., 2]
    dx, dy = x + l2 * np.cos(phi), y + l2 * np.sin(phi)
    ex, ey = x + l3 * np.cos(phi + beta), y + l3 * np.sin(phi + beta)
    return np.stack([x**2 + y**2, (dx - c2) ** 2 + dy**2, (ex - c3) ** 2 + (ey - d3) ** 2], axis=-1)


def test_analytic_solver_at_beta_pi():
    """beta = pi (E on the far side of B from D) is analytic too: the six solutions satisfy
    the leg equations, contain the pose, agree with the general sextic and with the beta = 0
    robot whose l3 is negated."""
    rng = np.random.default_rng(7)
    g = (1.1, 0.3, 0.0, 0.7, 0.4, np.pi)
    assert K.is_analytic(g)
    pose = random_poses(rng, 300)
    rho = K.inverse(g, pose)
    assert np.abs(rho**2 - leg_lengths_squared(g, pose)).max() < 1e-12
    fa = K.forward_analytic(g, rho)
    res = leg_lengths_squared(g, fa.pose) - rho[:, None, :] ** 2
    assert np.abs(res).max() < 1e-9
    assert pose_distance(fa.pose, pose).min(axis=-1).max() < 1e-8
    assert matched_distance(fa.pose, K.forward_general(g, rho).pose).max() < 1e-9
    mirrored = K.forward_analytic((1.1, 0.3, 0.0, 0.7, -0.4, 0.0), rho)
    assert matched_distance(fa.pose, mirrored.pose).max() < 1e-9
    # and it is not the beta = 0 robot: those legs give other poses
    assert matched_distance(fa.pose, K.forward_analytic(THESIS, rho).pose).max() > 1e-3


@pytest.mark.parametrize("omega", [0.3, 0.7, 0.9, 1.4])
def test_quadruple_solution_on_gamma_0_minus(omega):
    rho = K.gamma_curve(THESIS, "0-", np.array(omega))
    f = K.forward(THESIS, rho)
    quad = f.multiplicity == 4
    assert quad.sum() == 4
    p = f.pose[quad]
    assert np.all(np.abs(p[:, 2]) == 0.0) and np.all(np.abs(p[:, 1]) < 1e-12)
    assert np.max(np.abs(K.constraint_residuals(THESIS, rho, p))) < 1e-12


def test_quadruple_solution_on_gamma_pi():
    for name in ("pi+", "pi-"):
        rho = K.gamma_curve(THESIS, name, np.array(0.6))
        f = K.forward(THESIS, rho)
        quad = f.multiplicity == 4
        assert quad.sum() == 4
        assert np.allclose(np.abs(f.pose[quad][:, 2].real), np.pi)
        assert np.max(np.abs(f.pose[quad][:, 1])) < 1e-12


def test_gamma_0_minus_splits_off_the_design():
    # lifting F off the base line destroys the exact quadruple solution (thesis 3.5)
    rho = K.gamma_curve(THESIS, "0-", np.array(0.9))
    f = K.forward((1.1, 0.3, 0.02, 0.7, 0.4, 0.0), rho)
    assert f.multiplicity.max() < 4


def test_singularity_slice_points_are_singular():
    for g in (THESIS, (1.0, 0.4, 0.8, 0.7, 0.6, 0.9)):
        curves = K.slice_curves(g, 1, 1.0, 121)
        assert curves
        for q, p in curves:
            assert np.allclose(q[:, 1], 1.0)
            assert np.max(np.abs(K.inverse(g, p) - q)) < 1e-12
            scale = np.abs(K.det_parallel(g, p + [0.05, 0.0, 0.0])).max()
            assert np.max(np.abs(K.det_parallel(g, p))) < 1e-9 * max(scale, 1.0)


def test_slice_points_are_double_fk_solutions():
    g = (1.0, 0.4, 0.8, 0.7, 0.6, 0.9)
    q, p = max(K.slice_curves(g, 1, 1.0, 121), key=len)
    f = K.forward(g, q[::10])
    # the singular pose is (numerically) a double root: two solutions close to it
    d = pose_distance(f.pose, p[::10])
    assert np.all(np.sort(d, axis=-1)[:, 1] < 1e-4)


def tracked_transition(path):
    f = K.forward(THESIS, path)
    order = tracking.track(tracking.features(f.pose, np.array([False, False, True])))
    return f, order


@pytest.mark.parametrize("path", ["t0", "rho2"])
def test_nonsingular_transition_changes_assembly_mode(path):
    theta = np.linspace(0, 2 * np.pi, 721)
    q = K.trajectory_t0(theta) if path == "t0" else K.trajectory_rho2(theta)
    f, order = tracked_transition(q)
    start, end = order[0], order[-1]
    # closed path: the same six solutions at the end, but labels permuted (figs. 3.15b, 3.17b)
    assert np.allclose(q[0], q[-1])
    assert not np.array_equal(start, end)
    real0 = np.nonzero(f.real[0])[0]
    assert len(real0) == 4
    moved = [lab for lab in range(6) if start[lab] in real0 and end[lab] != start[lab]]
    assert len(moved) >= 2
    # the moving real solutions stay real and away from det J_pose = 0 along the path
    for lab in moved:
        idx = order[:, lab]
        assert f.real[np.arange(len(q)), idx].all()
        det = K.det_parallel(THESIS, f.pose[np.arange(len(q)), idx].real)
        assert np.min(np.abs(det)) > 1e-3


def test_hyperboloid_slices_satisfy_their_equations():
    for kind in ("pi", "0"):
        a, b, c, d = K.hyperboloid_coefficients(THESIS, kind)
        lines = K.hyperboloid_slice(THESIS, kind, 1, 1.0, 3.0)
        assert lines
        for ln in lines:
            r = ln**2
            assert np.max(np.abs(a * r[:, 0] + b * r[:, 1] + c * r[:, 2] - d)) < 1e-9
            # psi = -1 (pi) or 1 (0) is a root of the cubic there
            k = K.cubic_coefficients(THESIS, ln)
            s = -1.0 if kind == "pi" else 1.0
            val = k[:, 0] * s**3 + k[:, 1] * s**2 + k[:, 2] * s + k[:, 3]
            assert np.max(np.abs(val) / np.abs(k).max(axis=-1)) < 1e-9


def test_constant_orientation_singularities_and_workspace():
    g = (1.0, 0.4, 0.8, 0.7, 0.6, 0.9)
    lines = K.constant_orientation_singularities(g, 0.3, (-2, 2, -2, 2), 121)
    assert lines
    for ln in lines:
        pose = np.column_stack([ln, np.full(len(ln), 0.3)])
        assert np.max(np.abs(K.det_parallel(g, pose))) < 1e-9
    x, y, m_const = K.workspace_grid(g, 0.05, 2.0, 0.3, 61)
    _, _, m_reach = K.workspace_grid(g, 0.05, 2.0, None, 61)
    assert m_const.any() and np.all(m_reach[m_const])
    assert m_reach.sum() > m_const.sum()


def test_cusps_are_triple_and_appear_in_pairs_when_f_moves():
    # figs. 4.11d-g: shifting F deforms the locus; cusps are created or destroyed in pairs
    # (swallowtail) between c3 = 0.6 and c3 = 0.4 in the slice rho1 = 0.4
    counts = []
    for c3 in (0.6, 0.4):
        g = (1.0, c3, 0.8, 0.7, 0.6, 0.9)
        qs, ps = K.cusps(g, 0, 0.4, K.slice_curves(g, 0, 0.4, 151))
        for q, p in zip(qs, ps, strict=True):
            assert np.allclose(q[0], 0.4) and np.allclose(K.inverse(g, p), q)
            assert abs(K.det_parallel(g, p)) < 1e-9
            d = np.sort(pose_distance(K.forward(g, q).pose, p))
            assert d[2] < 1e-3 and d[3] > 1e-2
        counts.append(len(qs))
    assert counts == [4, 6]


def test_surface_slices_stack_singular_slices():
    values = np.array([0.5, 1.0])
    lines = K.surface_slices(THESIS, 1, values, 81)
    assert lines
    levels = {round(float(ln[0, 1]), 12) for ln in lines}
    assert levels <= {0.5, 1.0} and len(levels) == 2
    for ln in lines:
        assert np.allclose(ln[:, 1], ln[0, 1])
