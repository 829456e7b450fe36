"""Stewart 6-UPS kinematics (thesis 7.3.1, eq. 7.9): IK, complete FK by homotopy, tracking,
Jacobians and singularity slices."""

import warnings

import numpy as np
import pytest

from kinematics import stewart as K
from kinematics.rotations import rot_x, rot_y, rot_z
from kinematics.stewart import _paths
from kinematics.stewart._families import FAMILY_COUNTS
from kinematics.stewart._families import random_design as family_design


def ring(radius, degrees, z):
    t = np.deg2rad(degrees)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.full(len(t), z)], axis=-1)


# Table 7.2 (double ring).
A72 = np.array([ring(r, [ang], 0.05)[0] for ang in (0, 120, -120) for r in (0.6, 0.36)])
B72 = np.array(
    [
        ring(r, [ang], -0.05)[0]
        for pair in ((0, 180), (120, 300), (-120, -300))
        for r, ang in zip((0.34, 0.17), pair, strict=True)
    ]
)


def random_design(rng):
    """A general (non-planar, non-symmetric) 6-6 design."""
    a = np.concatenate(
        [ring(0.6, rng.uniform(0, 360, 6), 0.0)[:, :2], rng.uniform(-0.1, 0.1, (6, 1))], axis=1
    )
    b = np.concatenate(
        [ring(0.35, rng.uniform(0, 360, 6), 0.0)[:, :2], rng.uniform(-0.1, 0.1, (6, 1))], axis=1
    )
    return a, b


def random_pose(rng):
    return np.array([*rng.uniform(-0.1, 0.1, 2), rng.uniform(0.5, 0.8), *rng.uniform(-0.3, 0.3, 3)])


def test_ik_is_eq_7_9_with_xyz_euler_angles():
    rng = np.random.default_rng(0)
    x = np.array([0.1, -0.2, 0.7, 0.3, -0.4, 1.1])
    R = rot_x(x[3]) @ rot_y(x[4]) @ rot_z(x[5])
    expected = np.linalg.norm(B72 @ R.T + x[:3] - A72, axis=-1)
    assert np.allclose(K.inverse(A72, B72, x), expected, atol=1e-15)
    batch = rng.uniform(-0.3, 0.3, (4, 5, 6))
    before = batch.copy()
    assert K.inverse(A72, B72, batch).shape == (4, 5, 6)
    assert np.array_equal(batch, before)


def test_euler_round_trip_real_and_complex():
    rng = np.random.default_rng(1)
    e = rng.uniform(-1.4, 1.4, (20, 3))
    assert np.allclose(K.euler_from_matrix(K.euler_matrix(e)), e, atol=1e-12)
    ec = e + 1j * rng.normal(scale=0.3, size=e.shape)
    R = K.euler_matrix(ec)
    assert np.allclose(K.euler_matrix(K.euler_from_matrix(R)), R, atol=1e-10)


def test_soma_coordinates_satisfy_the_leg_quadrics():
    rng = np.random.default_rng(2)
    x = random_pose(rng)
    rho = K.inverse(A72, B72, x)
    z = K.soma_from_pose(x) * (0.7 - 1.3j)  # projective: any scale
    c = np.sum(A72**2, -1) + np.sum(B72**2, -1) - rho**2
    Q0, _, _ = K._leg_quadrics(A72, B72, c, A72, B72, c)
    assert np.max(np.abs(np.einsum("i,kij,j->k", z, Q0, z))) < 1e-13
    c_wrong = c + 0.01
    Qw, _, _ = K._leg_quadrics(A72, B72, c_wrong, A72, B72, c_wrong)
    assert np.min(np.abs(np.einsum("i,kij,j->k", z, Qw, z)[:6])) > 1e-3
    pose, _, finite = K.pose_from_soma(z)
    assert finite and np.allclose(pose, x, atol=1e-12)


def test_start_system_has_40_distinct_nonsingular_solutions():
    st = K.start_system()
    assert st.z.shape == (K.GENERIC_COUNT, 8)
    assert st.total_degree_paths == 128
    Q0, _, _ = K._leg_quadrics(st.a, st.b, st.c, st.a, st.b, st.c)
    res = np.einsum("pi,kij,pj->pk", st.z, Q0, st.z)
    assert np.max(np.abs(res)) < 1e-9
    assert np.allclose(st.z @ st.h, 1.0)
    d = np.linalg.norm(st.z[:, None] - st.z[None], axis=-1) + np.eye(40)
    assert d.min() > 1e-6
    J = np.concatenate([2 * np.einsum("kij,pj->pki", Q0, st.z), np.broadcast_to(st.h, (40, 1, 8))], axis=1)
    assert np.max(np.linalg.cond(J)) < 1e8


def test_fk_finds_the_ik_pose_without_a_hint_on_random_designs():
    rng = np.random.default_rng(3)
    for _ in range(4):
        a, b = random_design(rng)
        x = random_pose(rng)
        rho = K.inverse(a, b, x)
        before = rho.copy()
        f = K.forward(a, b, rho)
        assert np.array_equal(rho, before)
        assert f.pose.shape == (40, 6)
        assert f.success.sum() == 40  # a general design: all 40 complex solutions
        assert np.all(f.multiplicity[f.success] == 1)  # no two paths on one solution
        real = f.pose[f.real].real
        assert np.min(np.linalg.norm(real - x, axis=-1)) < 1e-9
        # Every real assembly mode reproduces the leg lengths.
        assert np.max(np.abs(K.inverse(a, b, real) - rho)) < 1e-10
        assert np.all(f.residual[f.real] < 1e-10)
        assert np.all(f.residual[f.success] < 1e-7)
        assert np.all(f.iterations[f.success] > 0)
        # Real ones come first, highest z first.
        n = f.real.sum()
        assert np.all(f.real[:n]) and not f.real[n:].any()
        assert np.all(np.diff(real[:, 2]) <= 1e-12)
        # Complex ones really are complex.
        assert np.all(np.max(np.abs(f.pose[f.success & ~f.real].imag), axis=-1) > 1e-6)


def test_fk_double_ring_has_mirror_pairs_and_special_designs_fewer_modes():
    x = np.array([0.3, -0.1, 0.6, 0.63, 0.0, 0.2])
    f = K.forward(A72, B72, K.inverse(A72, B72, x))
    assert f.success.sum() == 40
    real = f.pose[f.real].real
    assert np.min(np.linalg.norm(real - x, axis=-1)) < 1e-9
    # Planar base (z = 0.05) and planar platform joints: reflecting the platform in the base
    # plane is another assembly mode, so the real modes pair up with the platform-joint
    # centroid at heights c and 0.1 - c.
    Rs = K.euler_matrix(real[:, 3:])
    centroid = np.einsum("nij,kj->nki", Rs, B72).mean(axis=1) + real[:, :3]
    cz = np.sort(centroid[:, 2])
    assert np.allclose(cz, np.sort(0.1 - cz), atol=1e-9)
    assert np.sum(cz > 0.05) == np.sum(cz < 0.05) >= 1
    # A 6-3 design (platform joints pairwise coincident): 16 finite assembly modes.
    a = ring(0.5, [-10, 10, 110, 130, 230, 250], 0.05)
    b = ring(0.3, [0, 0, 120, 120, 240, 240], -0.05)
    x = np.array([0.02, -0.03, 0.6, 0.1, -0.05, 0.2])
    f = K.forward(a, b, K.inverse(a, b, x))
    assert f.success.sum() == 16
    assert f.at_infinity.sum() == 24  # the other 24 paths end at poses at infinity (e.e = 0)
    assert np.min(np.linalg.norm(f.pose[f.real].real - x, axis=-1)) < 1e-9
    assert np.all(f.pose[~f.success] == 0)
    assert np.all(np.isinf(f.condition[~f.success])) and np.all(f.condition[f.success] < 1e6)


def test_batch_fk_equals_single_solves():
    rng = np.random.default_rng(4)
    a, b = random_design(rng)
    X = np.stack([random_pose(rng) for _ in range(2)])
    rho = K.inverse(a, b, X)
    fb = K.forward(a, b, rho)
    assert fb.pose.shape == (2, 40, 6)
    for i in range(2):
        fi = K.forward(a, b, rho[i])
        assert np.array_equal(fb.success[i], fi.success)
        assert np.allclose(fb.pose[i], fi.pose, atol=1e-9)


def test_tracking_follows_a_smooth_trajectory_without_jumping_modes():
    t = np.linspace(0, 2 * np.pi, 200)
    path = np.stack(
        [
            0.3 + 0.05 * np.sin(t),
            -0.1 + 0.1 * np.cos(t),
            0.65 + 0.05 * np.sin(t),
            0.63 + 0.05 * np.sin(2 * t),
            0.05 * np.cos(t),
            0.2 + 0.1 * np.sin(t),
        ],
        axis=-1,
    )
    # The path stays on one side of the singularity locus (else the mode ends at a fold).
    assert np.all(K.det_jpose(A72, B72, path) > 1e-3)
    rho = K.inverse(A72, B72, path)
    r = K.track_trajectory(A72, B72, rho, path[0])
    assert r.success.all()
    assert np.max(np.abs(r.pose - path)) < 1e-9  # the same assembly mode all along
    assert np.all(r.residual < 1e-10)
    assert r.iterations.max() <= 8
    # The mirror mode (below the base) is followed as itself, not pulled to the upper one.
    mirror = K.forward(A72, B72, rho[0])
    low = mirror.pose[mirror.real].real
    low = low[np.argmin(low[:, 2])]
    rl = K.track_trajectory(A72, B72, rho, low)
    assert rl.success.all() and np.all(rl.pose[:, 2] < 0.05)


def test_tracking_reports_failure_without_nan():
    x = np.array([0.0, 0.0, 0.7, 0.0, 0.0, 0.5])
    rho = np.full(6, 0.02)  # far too short: no assembly
    r = K.forward_tracking(A72, B72, rho, x)
    assert not r.success
    assert np.all(np.isfinite(r.pose)) and np.isfinite(r.residual) and r.residual > 1e-3
    assert r.iterations == 20


def test_det_jpose_and_pose_jacobian():
    rng = np.random.default_rng(5)
    x = np.array([0.3, -0.1, 0.6, 0.63, 0.2, 0.1])
    J = K.pose_jacobian(A72, B72, x)
    h = 1e-7
    Jfd = np.stack(
        [(K.inverse(A72, B72, x + h * e) - K.inverse(A72, B72, x - h * e)) / (2 * h) for e in np.eye(6)], -1
    )
    assert np.allclose(J, Jfd, atol=1e-7)
    assert np.isclose(np.linalg.det(J), K.det_jpose(A72, B72, x) * np.cos(x[4]), rtol=1e-9)
    # Twist Jacobian: rho_dot = J_t [v; omega] for a random rigid motion.
    v, w = rng.normal(size=3), rng.normal(size=3)
    R = K.euler_matrix(x[3:])
    Rb = B72 @ R.T
    l = Rb + x[:3] - A72
    rho_dot = np.sum(l * (v + np.cross(w, Rb)), -1) / np.linalg.norm(l, axis=-1)
    assert np.allclose(K.twist_jacobian(A72, B72, x) @ np.concatenate([v, w]), rho_dot)


def test_pose_slice_points_are_singular():
    x0 = np.array([0.3, 0.0, 0.6, 0.63, 0.0, 0.0])
    lines = K.singularity_slice_pose(A72, B72, x0, (1, 2), (-1.0, 0.05), (1.0, 1.2), 80)
    assert lines
    pts = np.concatenate(lines)
    assert np.allclose(pts[:, [0, 3, 4, 5]], x0[[0, 3, 4, 5]])
    d = K.det_jpose(A72, B72, pts)
    typical = np.max(
        np.abs(
            K.det_jpose(
                A72, B72, np.array([x0 + [0, dy, dz, 0, 0, 0] for dy in (-0.5, 0, 0.5) for dz in (0, 0.3)])
            )
        )
    )
    assert np.max(np.abs(d)) < 1e-6 * typical


def test_joint_slice_curve_keeps_four_legs_and_is_singular():
    x = np.array([0.3, -0.1, 0.7, 0.63, 0.0, 0.2])
    rho0 = K.inverse(A72, B72, x)
    curves = K.singularity_slice_joints(A72, B72, rho0, (0, 1), x[None], 0.4, 1.2, step=0.02, max_points=300)
    assert curves
    for c in curves:
        rho = K.inverse(A72, B72, c)
        assert np.allclose(rho[:, 2:], rho0[2:], atol=1e-9)
        assert np.max(np.abs(K.det_jpose(A72, B72, c))) < 1e-9
        assert len(c) >= 10


def test_compiled_slice_system_matches_the_reference():
    """The compiled G(x) and its Jacobian equal the numpy reference at random poses."""
    from kinematics.stewart import _slice_kernels, _slices

    rng = np.random.default_rng(3)
    rho0 = K.inverse(A72, B72, np.array([0.3, -0.1, 0.7, 0.63, 0.0, 0.2]))
    for fixed in (np.array([2, 3, 4, 5]), np.array([0, 3, 4, 5])):
        for _ in range(20):
            x = np.array([0.3, -0.1, 0.7, 0.63, 0.0, 0.2]) + rng.uniform(-0.2, 0.2, 6)
            G0, J0 = _slices._slice_system(A72, B72, rho0, fixed, x)
            G1, J1 = _slice_kernels.slice_system(A72, B72, rho0, fixed, x)
            assert np.allclose(G1, G0, rtol=1e-9, atol=1e-12)
            # the det row is a central difference (step 1e-6) of a determinant: rounding of
            # ~1e-16 in each det becomes ~1e-10 in the difference quotient
            assert np.allclose(J1, J0, rtol=1e-7, atol=1e-9)


def test_compiled_slice_trace_matches_the_reference():
    """The compiled continuation walks the same curve as the Python reference: the same
    number of points, each within 1e-8 of the reference's (as a set: the tangent's sign at
    the start may differ, which swaps the two branches)."""
    from kinematics.stewart import _slice_kernels, _slices

    x = np.array([0.3, -0.1, 0.7, 0.63, 0.0, 0.2])
    rho0 = K.inverse(A72, B72, x)
    for axes in ((0, 1), (1, 2)):
        fixed = np.array([m for m in range(6) if m not in axes])
        (c,) = K.singularity_slice_joints(A72, B72, rho0, axes, x[None], 0.4, 1.2, step=0.02, max_points=300)
        x0 = c[0] if np.allclose(c[0], c[-1]) else None
        start = c[len(c) // 2] if x0 is None else x0
        ref = _slices._trace_reference(A72, B72, rho0, fixed, axes, start, 0.2, 1.4, 0.02, 300)
        got = _slice_kernels.trace(A72, B72, rho0, fixed, np.array(axes), start, 0.2, 1.4, 0.02, 300)
        assert len(got) == len(ref) >= 10
        d = np.linalg.norm(got[:, None, :] - ref[None, :, :], axis=-1)
        assert d.min(axis=1).max() < 1e-8 and d.min(axis=0).max() < 1e-8


def test_forward_of_unreachable_lengths_has_no_real_mode_and_no_nan():
    f = K.forward(A72, B72, np.full(6, 0.02))  # legs far shorter than the joint offsets
    assert not f.real.any()
    assert np.all(np.isfinite(f.pose)) and np.all(np.isfinite(f.residual))


def _same_solution_sets(f1, f2):
    """Pose sets equal (angles modulo 2 pi) with the same real/success flags."""
    assert np.array_equal(f1.success, f2.success) and np.array_equal(f1.real, f2.real)
    d = f1.pose - f2.pose
    d[..., 3:] = (d[..., 3:].real + np.pi) % (2 * np.pi) - np.pi + 1j * d[..., 3:].imag
    return np.max(np.abs(d))


def test_warm_start_continues_the_complete_set():
    x = np.array([0.3, -0.1, 0.65, 0.63, 0.0, 0.3])
    rho = K.inverse(A72, B72, x)
    f = K.forward(A72, B72, rho)
    rho2 = rho + 0.03 * np.array([1.0, -1.0, 0.5, 0.2, -0.7, 1.0])
    warm = K.forward(A72, B72, rho2, K.WarmStart(rho, f.soma, f.success))
    cold = K.forward(A72, B72, rho2)
    assert warm.success.sum() == 40
    assert _same_solution_sets(warm, cold) < 1e-7
    # The warm solve took the short path: fewer steps than the full homotopy.
    assert warm.iterations[warm.success].mean() < cold.iterations[cold.success].mean()
    # A 6-3 design keeps its 16 finite modes through the warm start.
    a = ring(0.5, [-10, 10, 110, 130, 230, 250], 0.05)
    b = ring(0.3, [0, 0, 120, 120, 240, 240], -0.05)
    x = np.array([0.02, -0.03, 0.6, 0.1, -0.05, 0.2])
    rho = K.inverse(a, b, x)
    f = K.forward(a, b, rho)
    w = K.forward(a, b, rho + 0.01, K.WarmStart(rho, f.soma, f.success))
    assert w.success.sum() == 16
    assert _same_solution_sets(w, K.forward(a, b, rho + 0.01)) < 1e-7


def _conjugates_present(f):
    """Every finite solution's complex conjugate is in the set (angles modulo 2 pi)."""
    p = f.pose[f.success]
    feat = np.concatenate([p[:, :3], np.exp(1j * p[:, 3:].real) * np.exp(-p[:, 3:].imag)], axis=-1)
    conj = np.concatenate([np.conj(p[:, :3]), np.exp(1j * p[:, 3:].real) * np.exp(p[:, 3:].imag)], axis=-1)
    d = np.linalg.norm(conj[:, None] - feat[None], axis=-1)
    return bool(np.all(d.min(axis=1) < 1e-6 * (1 + np.abs(feat).max())))


@pytest.mark.parametrize("family", sorted(FAMILY_COUNTS))
def test_fk_is_complete_on_random_designs_of_every_family(family):
    """Seeded random designs (points in [-2, 2]^3, random pose): the family's count of
    finite solutions every time, the pose the legs came from among the real ones, every
    conjugate present, residual and condition number per solution, and no numpy warning
    (a[0] = b[0] = 0 here, the case that used to divide by a zero leg length)."""
    rng = np.random.default_rng(2025)
    for _ in range(12):
        a, b, rho, x = family_design(rng, family)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            f = K.forward(a, b, rho)
        assert f.success.sum() == FAMILY_COUNTS[family]
        assert f.at_infinity.sum() == 40 - FAMILY_COUNTS[family]
        assert np.all(f.multiplicity[f.success] == 1)
        d = f.pose[f.real].real - x
        d[:, 3:] = (d[:, 3:] + np.pi) % (2 * np.pi) - np.pi
        assert np.min(np.linalg.norm(d, axis=-1)) < 1e-7
        assert _conjugates_present(f)
        assert np.all(f.residual[f.success] < 1e-8) and np.all(f.residual[f.real] < 1e-10)
        assert np.all(np.isfinite(f.condition[f.success])) and np.all(f.condition[f.success] >= 1)


def test_family_designs_have_the_family_structure():
    rng = np.random.default_rng(0)
    a, b, rho, x = family_design(rng, "6-4")
    assert np.array_equal(b[0], b[1]) and np.array_equal(b[2], b[3]) and not np.array_equal(b[1], b[2])
    assert np.allclose(K.inverse(a, b, x), rho)
    a, b, _, _ = family_design(rng, "planar")
    assert np.all(a[:, 2] == 0) and np.all(b[:, 2] == 0)
    with pytest.raises(ValueError, match="family"):
        family_design(rng, "7-7")


@pytest.mark.parametrize("symmetry", ["conjugate", "mirror"])
def test_symmetry_restores_a_lost_solution(symmetry):
    """Drop one solution of a complete set: the conjugate check (complex solution) or the
    mirror check (planar base and platform, real solution) puts it back in a free slot."""
    rng = np.random.default_rng(7)
    a, b, rho, _ = family_design(rng, "planar")
    st = K.start_system()
    c = np.sum(a * a, -1) + np.sum(b * b, -1) - rho**2
    e = _paths.solve_paths(st.a, st.b, st.c[None], st.h, st.z, a, b, c[None])
    assert e.finite.sum() == 40 and e.repaired[0] == 0
    z, finite, at_inf, res = e.z[0].copy(), e.finite[0].copy(), e.at_infinity[0].copy(), e.residual[0].copy()
    e_ = z[:, :4]
    realish = np.max(np.abs(np.imag(z / z[:, :1])), axis=-1) < 1e-9
    lost = np.flatnonzero(~realish)[0] if symmetry == "conjugate" else np.flatnonzero(realish)[0]
    planes = (_paths.plane_of(a), _paths.plane_of(b)) if symmetry == "mirror" else (None, None)
    if symmetry == "mirror":
        assert planes[0] is not None and planes[1] is not None
    before = z[lost].copy()
    z[lost] = 0
    finite[lost] = False
    Q = K._leg_quadrics(st.a, st.b, st.c[None], a, b, c[None])
    E, G = _paths.leg_blocks(*Q)
    added = _paths._repair_symmetry(E, G, st.h.astype(complex), 0, z, finite, at_inf, res, planes)
    assert added == 1 and finite.all()
    assert np.min(np.linalg.norm(z - before, axis=-1)) < 1e-9
    assert e_.shape == (40, 4)


def test_warm_start_of_a_different_count_falls_back_to_the_full_solve():
    """A warm start whose set is incomplete (a solution removed) is refused: the cold solve's
    count comes back."""
    x = np.array([0.3, -0.1, 0.65, 0.63, 0.0, 0.3])
    rho = K.inverse(A72, B72, x)
    f = K.forward(A72, B72, rho)
    success = f.success.copy()
    success[np.flatnonzero(~f.real)[0]] = False
    w = K.forward(A72, B72, rho + 0.01, K.WarmStart(rho, f.soma, success))
    assert w.success.sum() == 40


def test_a_large_finite_solution_is_not_taken_for_one_at_infinity():
    """A base-planar design with a complex solution ~1e4 design sizes away (|p| ~ 1e4,
    condition ~1e7): the projective end game keeps it (a fixed |p| cut lost it), so all 40."""
    rng = np.random.default_rng(1)
    for _ in range(93):
        a, b, rho, _ = family_design(rng, "base-planar")
    f = K.forward(a, b, rho)
    assert f.success.sum() == 40 and not f.at_infinity.any()
    far = np.max(np.abs(f.pose[f.success, :3]), axis=-1)
    assert far.max() > 5e3
    big = np.argmax(np.where(f.success, np.max(np.abs(f.pose[..., :3]), axis=-1), 0))
    assert f.condition[big] > 1e5 and f.residual[big] < 1e-8
    assert _conjugates_present(f)


def test_every_retry_route_reaches_the_same_solution_set():
    """The routes a failed path is re-tracked along (a random gamma arc, a random
    intermediate design) permute the end points but reach the same 40 solutions."""
    rng = np.random.default_rng(11)
    a, b, rho, _ = family_design(rng, "general")
    st = K.start_system()
    c = (np.sum(a * a, -1) + np.sum(b * b, -1) - rho**2)[None]
    E, G = _paths.leg_blocks(*K._leg_quadrics(st.a, st.b, st.c[None], a, b, c))
    h = st.h.astype(complex)
    group = np.zeros(40, dtype=np.int64)
    straight = _paths._route(E, G, h, group, st.z, np.ones(40, complex))
    arc = _paths._route(E, G, h, group, st.z, _paths._random_gamma(np.random.default_rng(1), 40))
    via = _paths._via_random_design(st.a, st.b, st.c[None], h, st.z, a, b, c, group, np.random.default_rng(2))
    for z, steps, _, finite, at_inf in (straight, arc, via):
        assert finite.all() and not at_inf.any() and np.all(steps > 0)
        assert not _paths._has_duplicates(z)
        assert np.all(np.any(_paths._same(z, straight[0]), axis=1))
    # The arcs differ: the start points do not all end at the same solutions.
    assert not np.allclose(arc[0], straight[0])
