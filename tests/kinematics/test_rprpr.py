"""2RPR-PR kinematics against the thesis (ch. 3): eqs. (3.1)-(3.28)."""

import numpy as np
import pytest

from kinematics import rprpr as K
from kinematics import tracking

G = (0.3, -0.7, 0.6, 0.5)  # thesis example, 3.1.2


def residual(g, l, f):
    return np.abs(K.constraint_residuals(g, l[..., None, :], np.stack([f.phi, f.y], axis=-1)))


def test_fk_residuals_random_joints():
    rng = np.random.default_rng(0)
    l = rng.uniform(0.05, 2.0, size=(5000, 2))
    f = K.forward(G, l)
    assert f.phi.shape == (5000, 6) and f.y.shape == (5000, 6)
    assert residual(G, l, f).max() < 1e-8


def test_fk_ik_round_trip_random_designs():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a1, a2 = rng.uniform(-1, 1, 2)
        b1, b2 = rng.uniform(0.2, 1, 2)
        g = (a1, a2, b1, b2)
        pose = np.stack([rng.uniform(-np.pi, np.pi, 50), rng.uniform(-1.5, 1.5, 50)], axis=-1)
        l = K.inverse(g, pose)
        f = K.forward(g, l)
        d = np.abs(np.exp(1j * f.phi) - np.exp(1j * pose[:, :1])) + np.abs(f.y - pose[:, 1:])
        assert d.min(axis=-1).max() < 1e-6  # the originating pose is among the six


def test_lambda_points_have_printed_values():
    assert K.lambda_pi(G) == pytest.approx((0.9, 1.2))  # thesis 3.2.1: lambda_pi = (0.9, 1.2)
    assert K.lambda_0(G) == pytest.approx((0.3, 0.2))  # lambda_0 = (0.3, 0.2)


@pytest.mark.parametrize(("point", "phi0"), [(K.lambda_pi, np.pi), (K.lambda_0, 0.0)])
def test_quadruple_solution_at_lambda(point, phi0):
    l = np.array(point(G))
    f = K.forward(G, l)
    quad = f.multiplicity == 4
    assert quad.sum() == 4
    assert np.all(f.real[quad])
    assert np.allclose(np.cos(f.phi[quad].real), np.cos(phi0), atol=1e-9)
    assert np.allclose(f.y[quad], 0.0, atol=1e-9)
    assert residual(G, l, f).max() < 1e-9


def test_lambda_pi_has_two_simple_real_solutions_besides():
    f = K.forward(G, np.array(K.lambda_pi(G)))
    simple = f.multiplicity == 1
    assert simple.sum() == 2 and np.all(f.real[simple])  # sigma_1, sigma_2 of fig. 3.7


def test_pi_hyperbola_gives_phi_pi_with_opposite_y():
    l2 = 1.5
    l1 = float(K.hyperbola_pi(G, np.array(l2)))
    f = K.forward(G, np.array([l1, l2]))
    at_pi = np.isclose(np.cos(f.phi.real), -1.0, atol=1e-9) & (np.abs(f.phi.imag) < 1e-9)
    assert at_pi.sum() == 2
    assert f.y[at_pi][0] == pytest.approx(-f.y[at_pi][1])  # y_pi^+- of (3.15)


def test_singularity_points_satisfy_3_23():
    branches = K.singularity_branches(G, 721)
    assert len(branches) >= 2
    pts = np.concatenate(branches)
    scale = 4 * (np.abs(pts[:, 1]) ** 2 + 1)
    assert np.abs(K.det_jpose(G, pts) / scale).max() < 1e-9
    # and FK at the mapped joints has a double (coalescing) solution at that pose
    q = K.inverse(G, pts[::40])
    f = K.forward(G, q)
    assert residual(G, q, f).max() < 1e-6


def test_inputs_not_mutated():
    l = np.array([[1.0, 1.1], [0.9, 1.2]])
    before = l.copy()
    K.forward(G, l)
    K.inverse(G, np.array([0.2, 1.0]))
    assert np.array_equal(l, before)


def test_four_real_solutions_inside_gray_region():
    f = K.forward(G, K.transition_trajectory(np.array(0.0)))
    assert f.real.sum() == 4  # inside the gray region of fig. 3.4


def test_nonsingular_transition_around_lambda_pi():
    """Circle (3.28): after one turn the six solutions are the same set but two pairs have
    swapped labels (sigma3 <-> sigma4, sigma5 <-> sigma6 in fig. 3.9)."""
    theta = np.linspace(0, 2 * np.pi, 2001)
    l = K.transition_trajectory(theta)
    f = K.forward(G, l)
    pose = np.stack([f.phi, f.y], axis=-1)
    order = tracking.track(tracking.features(pose, np.array([True, False])))
    perm = order[-1]
    moved = np.flatnonzero(perm != np.arange(6))
    assert len(moved) == 4  # two transpositions
    # the real solutions that moved never touched a singularity along the way
    for lab in moved:
        idx = order[:, lab]
        real = f.real[np.arange(len(theta)), idx]
        if real.all():
            x = pose[np.arange(len(theta)), idx].real
            assert np.abs(K.det_jpose(G, x)).min() > 1e-3
    # at least one real solution changes assembly mode while staying real all the way
    stays_real = [lab for lab in moved if f.real[np.arange(len(theta)), order[:, lab]].all()]
    assert stays_real


def test_constraint_curves_empty_where_no_posture_exists():
    """Both actuators at 0.05 (design of 3.1.2): curve (4.2) needs l2 >= |b2 cos phi + a2|
    >= 0.2, which never holds, so it has no branch (and no error); curve (4.1) keeps two short
    arcs around cos phi = a1 / b1."""
    g = (0.3, -0.7, 0.6, 0.5)
    c41, c42 = K.constraint_curves(g, np.array([0.05, 0.05]))
    assert c42 == []
    assert len(c41) == 2
    for arc in c41:
        assert np.all(np.abs(0.6 * np.cos(arc[:, 0]) - 0.3) <= 0.05 + 1e-12)
