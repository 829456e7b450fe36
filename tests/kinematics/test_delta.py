"""Delta robot kinematics (thesis 4.3.1, fig. 4.10c): FK by sphere intersection, 8 working
modes, Jacobians, singularity slices."""

import numpy as np

from kinematics import delta as K

G = (0.2, 0.05, 0.25, 0.5)  # R, r, la, lb
G_SHORT = (0.2, 0.05, 0.3, 0.42)


def direct_constraint(g, theta, P):
    """|P + r u_i - E_i| - lb written out from the convention (independent of the module)."""
    R, r, la, lb = g
    out = []
    for i in range(3):
        phi = np.deg2rad(120 * i)
        u = np.array([np.cos(phi), np.sin(phi), 0.0])
        E = (R + la * np.cos(theta[i])) * u + np.array([0.0, 0.0, -la * np.sin(theta[i])])
        d = P + r * u - E
        out.append(np.sqrt(np.sum(d * d)) - lb)
    return np.array(out)


def test_fk_two_modes_satisfy_the_constraints():
    rng = np.random.default_rng(0)
    theta = rng.uniform(-0.5, 1.2, (50, 3))
    before = theta.copy()
    f = K.forward(G, theta)
    assert np.array_equal(theta, before)
    assert f.pose.shape == (50, 2, 3) and f.real.all()
    for b in range(50):
        for m in range(2):
            assert np.max(np.abs(direct_constraint(G, theta[b], f.pose[b, m].real))) < 1e-12
    # Mode 0 is the lower one (the usual assembly below the base).
    assert np.all(f.pose[:, 0, 2].real < f.pose[:, 1, 2].real)
    assert np.all(f.pose[:, 0, 2].real < 0)


def test_fk_complex_pair_when_the_spheres_do_not_meet():
    theta = np.array([0.0, 0.0, 0.0])  # arms horizontal: the centres are 0.45 > lb apart
    f = K.forward(G_SHORT, theta)
    assert f.h2 < 0 and not f.real.any()
    assert np.all(np.abs(f.pose.imag).max(axis=-1) > 1e-3)
    assert np.allclose(f.pose[0], np.conj(f.pose[1]))
    # Complex solutions still satisfy the (polynomial) constraints.
    assert np.max(np.abs(K.constraint_residuals(G_SHORT, theta, f.pose))) < 1e-12


def test_ik_eight_working_modes_and_round_trip():
    x = np.array([0.03, -0.02, -0.45])
    q, real = K.inverse_modes(G, x)
    assert q.shape == (8, 3) and real.all()
    assert len({tuple(np.round(v.real, 9)) for v in q}) == 8  # eight distinct modes
    for k in range(8):
        assert np.max(np.abs(direct_constraint(G, q[k].real, x))) < 1e-12
        f = K.forward(G, q[k].real)
        assert np.min(np.linalg.norm(f.pose.real - x, axis=-1)) < 1e-10
    # Mode 0: every arm on its elbow-out branch (largest cos theta).
    theta, _ = K.inverse(G, x)
    assert np.all(np.cos(theta[:, 0].real) >= np.cos(theta[:, 1].real))
    assert np.allclose(q[0], theta[:, 0])


def test_ik_out_of_reach_is_complex_not_nan():
    x = np.array([0.0, 0.0, -2.0])  # farther than la + lb
    q, real = K.inverse_modes(G, x)
    assert not real.any()
    assert np.all(np.isfinite(q))
    assert np.max(np.abs(K.constraint_residuals(G, q, np.broadcast_to(x, (8, 3))))) < 1e-10


def test_jacobians_match_finite_differences():
    theta = np.array([0.4, 0.7, 0.2])
    P = K.forward(G, theta).pose[0].real
    Jx, Jq = K.jacobians(G, theta, P)
    h = 1e-7
    fx = np.stack(
        [
            (K.constraint_residuals(G, theta, P + h * e) - K.constraint_residuals(G, theta, P - h * e))
            / (2 * h)
            for e in np.eye(3)
        ],
        -1,
    )
    fq = np.stack(
        [
            (K.constraint_residuals(G, theta + h * e, P) - K.constraint_residuals(G, theta - h * e, P))
            / (2 * h)
            for e in np.eye(3)
        ],
        -1,
    )
    assert np.allclose(Jx, fx, atol=1e-7) and np.allclose(Jq, fq, atol=1e-7)
    assert np.isclose(K.det_jpose(G, theta, P), np.linalg.det(fx), rtol=1e-6)
    # Velocity: J_pose dP = -J_joints dtheta gives the FK derivative.
    dq = np.array([1e-6, -2e-6, 0.5e-6])
    P2 = K.forward(G, theta + dq).pose[0].real
    assert np.allclose(P2 - P, -np.linalg.solve(Jx, Jq @ dq), atol=1e-10)


def test_joint_slice_fig_4_10c_is_where_the_modes_merge():
    curves = K.joint_slice(G_SHORT, 2, 0.5, -np.pi, np.pi, 121)
    assert len(curves) >= 2
    for q in curves:
        assert np.allclose(q[:, 2], 0.5)
        f = K.forward(G_SHORT, q)
        assert np.max(np.abs(f.h2)) < 1e-6 * G_SHORT[3] ** 2
        # The two assembly modes coincide there: det J_pose = 0.
        assert np.max(np.abs(f.pose[:, 0] - f.pose[:, 1])) < 2e-3
        d = K.det_jpose(G_SHORT, q, f.pose[:, 0].real)
        assert np.max(np.abs(d)) < 1e-4 * 8 * G_SHORT[3] ** 3
    # Off the curve the sign of h^2 separates assemblable (two real modes) from complex.
    inside = K.forward(G_SHORT, np.array([0.5, 0.5, 0.5]))
    assert inside.h2 > 0 and inside.real.all()


def test_pose_slice_parallel_and_serial_curves():
    parallel, serial = K.pose_slice(G_SHORT, (0, 2), 0.0, (-0.5, -0.7), (0.5, 0.1), 121)
    assert len(parallel) == 8 and serial
    assert sum(len(lines) for lines in parallel) > 0
    for mode, lines in enumerate(parallel):
        for x in lines:
            q, real = K.inverse_modes(G_SHORT, x)
            assert real[:, mode].all()
            assert np.max(np.abs(K.det_jpose(G_SHORT, q[:, mode].real, x))) < 1e-7
    for x in serial:
        A, B, C = K._arm_coefficients(G_SHORT, x)
        disc = np.min((A**2 + B**2 - C**2) / (G_SHORT[2] * G_SHORT[3]) ** 2, axis=-1)
        assert np.max(np.abs(disc)) < 1e-9
