"""HyReCRo maths (thesis ch. 5): module and chain FK, PSIK, general IK, R_f, collisions."""

import numpy as np
import pytest

from kinematics import hyrecro as K
from kinematics import rprpr
from kinematics.hyrecro import collision as C

G = (4.0, 4.0, 19.0, 6.0, 15.6, 16.0)  # b, p, rho0, drho, t, h of 5.3.1.1 / 5.4.6
G742 = (4.0, 4.0, 19.0, 7.5, 15.6, 16.0)  # 7.4.2
T_EX1 = np.array(  # (5.80)
    [
        [0, 0, -1, -20],
        [np.sin(np.pi / 3), np.cos(np.pi / 3), 0, 5],
        [np.cos(np.pi / 3), -np.sin(np.pi / 3), 0, 30],
        [0, 0, 0, 1.0],
    ]
)
T_EX2 = np.array([[0, 1, 0, 11], [-1, 0, 0, -11], [0, 0, 1, 0], [0, 0, 0, 1.0]])  # (5.82)


def random_joints(rng, n, g=G, theta=True):
    """In-limit joints whose four modules are in WS_pm (the physical H+ assemblies)."""
    out = []
    pm = K.phi_limit(g)
    while sum(len(o) for o in out) < n:
        q = np.empty((4 * n, 10))
        q[:, :8] = g[2] + g[3] * rng.random((4 * n, 8))
        q[:, 8:] = rng.uniform(-np.pi, np.pi, (4 * n, 2)) if theta else 0.0
        f = K.forward(g, q)
        it = f.intermediate
        ok = f.real.copy()
        for k in range(4):
            ok &= K.in_module_workspace(g, it[:, 2 * k], it[:, 2 * k + 1], pm)
        out.append(q[ok])
    return np.concatenate(out)[:n]


# ----------------------------------------------------------------------------- modules


def test_module_fk_is_the_highest_real_rprpr_solution():
    rng = np.random.default_rng(0)
    lr = 19 + 6 * rng.random((500, 2))
    m = K.module_forward(4.0, 4.0, lr)
    assert m.real.all()
    # the 2RPR-PR of ch. 3 with a1 = -a2 = b, b1 = b2 = p: l1 = r, l2 = l
    f = rprpr.forward((4.0, -4.0, 4.0, 4.0), lr[:, ::-1])
    y_real = np.where(f.real, f.y.real, -np.inf)
    best = np.argmax(y_real, axis=-1)
    assert np.allclose(m.y, y_real[np.arange(500), best], atol=1e-9)
    assert np.allclose(m.phi, f.phi.real[np.arange(500), best], atol=1e-9)
    back = K.module_inverse(4.0, 4.0, m.phi, m.y)
    assert np.abs(back - lr).max() < 1e-10


def test_module_fk_equal_lengths_gives_phi_zero_and_swap_negates_phi():
    m = K.module_forward(4.0, 4.0, np.array([21.0, 21.0]))
    assert m.phi == 0.0 and np.isclose(m.y, np.sqrt(21.0**2))
    a = K.module_forward(4.0, 4.0, np.array([20.0, 23.0]))
    b = K.module_forward(4.0, 4.0, np.array([23.0, 20.0]))  # 5.2.1: swapping l, r negates phi
    assert np.isclose(a.phi, -b.phi, atol=1e-12) and np.isclose(a.y, b.y, atol=1e-12)


def test_module_fk_without_real_solution_is_flagged_complex():
    m = K.module_forward(4.0, 4.0, np.array([[1.0, 30.0]]))
    assert not m.real[0]
    assert abs(np.imag(m.y[0])) + abs(np.imag(m.phi[0])) > 1e-6


def test_module_workspace_bounds():
    pm = K.phi_limit(G)
    lo, hi = K.y_bounds(G, np.array([0.0, pm, 0.3]))
    assert np.isclose(lo[1], hi[1], atol=1e-9)  # the diamond closes at phi_max (fig. 5.10)
    assert lo[0] == pytest.approx(19.0) and hi[0] == pytest.approx(25.0)  # phi = 0: y = l = r
    # on the bounds one length is exactly at a limit
    lr = K.module_inverse(4.0, 4.0, np.array([0.3, 0.3]), np.array([lo[2], hi[2]]))
    assert np.isclose(lr[0].min(), 19.0) and np.isclose(lr[1].max(), 25.0)
    assert 0.8 < pm < 0.9


# ----------------------------------------------------------------------------- chain


def test_closed_form_leg_transform_matches_product():
    rng = np.random.default_rng(0)
    p1, p2, th = rng.uniform(-0.8, 0.8, (3, 50))
    y1, y2 = 19 + 6 * rng.random((2, 50))
    prod = K.T_F_foot(p1, y1) @ K.T_G_F(p2, y2, 16.0) @ K.T_H_G(th)  # (5.17)
    assert np.abs(prod - K.T_H_foot(p1, p2, y1 + y2 - 16.0, th)).max() < 1e-12  # (5.43)


def test_forward_is_rigid_and_frames_agree():
    rng = np.random.default_rng(0)
    q = random_joints(rng, 200)
    before = q.copy()
    f = K.forward(G, q)
    assert np.array_equal(q, before)
    R = f.T_B_A[:, :3, :3]
    assert np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max() < 1e-12
    assert np.allclose(np.linalg.det(R), 1.0)
    fr = K.leg_frames(G, f.intermediate, q[:, 8:])
    assert np.abs(fr["B"] - f.T_B_A).max() < 1e-10
    inter = f.intermediate
    assert np.allclose(inter[:, 8], inter[:, 1] + inter[:, 3] - 16.0)  # y_A (5.40)


# ----------------------------------------------------------------------------- PSIK


def trunc3(x):
    return np.floor(np.asarray(x) * 1000) / 1000


def test_psik_example_5_3_1_1_printed_digits():
    s = K.psik(G, "B", 27.4, np.pi / 4, 22.0, 22.0)
    q = dict(zip(K.JOINTS, s.joints, strict=True))
    assert s.real and s.feasible
    # the thesis prints the lengths cut (not rounded) to three decimals
    assert trunc3(q["r1B"]) == 20.595 and trunc3(q["l1B"]) == 23.407
    assert trunc3(q["r2B"]) == 23.656 and trunc3(q["l2B"]) == 20.349
    assert q["l1A"] == q["r1B"] and q["r1A"] == q["l1B"]  # (5.21)
    assert np.isclose(np.sin(s.phi2), (13.7 * np.sqrt(2) - 7.8) / 28.0)  # (5.36)


@pytest.mark.parametrize("foot", ["A", "B"])
@pytest.mark.parametrize(("mu", "omega"), [(27.4, np.pi / 4), (15.0, np.pi / 2), (12.0, 3 * np.pi / 4)])
def test_psik_postures_reach_5_23(foot, mu, omega):
    s = K.psik(G, foot, mu, omega, 21.5, 22.5)
    assert s.real
    T = K.forward(G, s.joints).T_B_A
    T_kj = T if foot == "A" else K.invert_transform(T)
    assert np.abs(T_kj - K.psik_pose(G, mu, omega)).max() < 1e-10


def test_psik_out_of_reach_is_not_real():
    s = K.psik(G, "A", 80.0, np.pi / 2, 20.0, 20.0)
    assert not s.real and not s.feasible and np.all(np.isfinite(s.joints))


def test_psik_workspace_points_satisfy_psik():
    pts, lr = K.psik_workspace(G, 3000, np.random.default_rng(0))
    assert len(pts) > 100
    omega, mu = pts[:, 0], pts[:, 1]
    m1 = K.module_forward(4.0, 4.0, lr[:, :2])
    m2 = K.module_forward(4.0, 4.0, lr[:, 2:])
    s = K.psik(G, "A", mu, omega, m1.y, m2.y)
    assert s.feasible.all()
    assert np.abs(s.joints[:, :4] - lr).max() < 1e-8


# ----------------------------------------------------------------------------- general IK


EX1_PRINTED = dict(
    l1A=21.42,
    r1A=19.00,
    l2A=21.52,
    r2A=19.10,
    l1B=21.00,
    r1B=22.59,
    l2B=24.99,
    r2B=19.01,
    thetaA=-2.51,
    thetaB=-0.94,
)


def _ex1(phi1B, yB, y1A, y1B):
    return K.inverse(G, T_EX1, np.array(phi1B), np.array(yB), y1A, y1B, -1.0, -1.0)


def test_example_5_4_6_1_printed_inputs_within_last_digit():
    s = _ex1(0.2, 27.75, 20.21, 21.79)
    assert s.real and s.within_limits and s.in_workspace
    q = dict(zip(K.JOINTS, s.joints.real, strict=True))
    for n, v in EX1_PRINTED.items():
        assert abs(q[n] - v) <= 0.0101, n
    exact = {n for n in EX1_PRINTED if round(q[n], 2) == EX1_PRINTED[n]}
    assert exact == set(EX1_PRINTED) - {"r1B"}  # r1B = 22.5848: the printed P1 is rounded
    assert np.round(s.range_y1A, 2).tolist() == [20.21, 20.31]
    assert abs(s.range_y1B[0] - 21.79) < 0.0101 and round(s.range_y1B[1], 2) == 21.80


def test_example_5_4_6_1_all_digits_from_inside_the_rounding_cell():
    # P1 = (0.2, 27.75) and y1B = 21.79 are printed rounded; this point rounds to them
    s = _ex1(0.2, 27.75075, 20.21, 21.7925)
    q = dict(zip(K.JOINTS, s.joints.real, strict=True))
    assert {n: round(q[n], 2) for n in EX1_PRINTED} == EX1_PRINTED
    assert np.round(s.range_y1A, 2).tolist() == [20.21, 20.31]
    assert np.round(s.range_y1B, 2).tolist() == [21.79, 21.80]
    assert np.abs(K.forward(G, s.joints.real).T_B_A - T_EX1).max() < 1e-10


def test_example_5_4_6_2_case_2():
    assert K.is_case2(T_EX2) and not K.is_case2(T_EX1)
    s = K.inverse(G, T_EX2, np.array(-0.8), np.array(26.0), 22.0, 22.0, 0.0, 1.0, np.array(-0.2))
    assert s.real and s.within_limits and s.in_workspace
    q = dict(zip(K.JOINTS, s.joints.real, strict=True))
    printed = dict(l1A=19.22, r1A=24.84, l2A=23.63, r2A=22.11, l1B=24.90, r1B=19.17, l2B=20.80, r2B=19.21)
    for n, v in printed.items():
        assert abs(q[n] - v) <= 0.0101, n
    # all but l2B (20.7948) reproduce the printed digits exactly
    assert {n for n, v in printed.items() if round(q[n], 2) == v} == set(printed) - {"l2B"}
    assert abs(q["thetaA"]) < 1e-12 and abs(q["thetaB"]) < 1e-12  # theta_A = theta_B = 0
    assert np.round(s.range_y1A, 2).tolist() == [21.78, 22.16]
    assert abs(s.range_y1B[0] - 21.84) < 0.0101 and round(s.range_y1B[1], 2) == 22.10
    assert np.abs(K.forward(G, s.joints.real).T_B_A - T_EX2).max() < 1e-10


@pytest.mark.parametrize("theta", [True, False], ids=["case1", "case2"])
def test_fk_ik_round_trip_random(theta):
    rng = np.random.default_rng(0)
    q = random_joints(rng, 300, theta=theta)
    f = K.forward(G, q)
    T, it = f.T_B_A, f.intermediate
    case2 = K.is_case2(T)
    assert case2.all() if not theta else not case2.any()
    before = T.copy()
    best = np.full(len(q), np.inf)
    for s1, s2 in [(-1, -1), (-1, 1), (1, -1), (1, 1)]:
        inv = K.inverse(G, T, it[:, 4], it[:, 9], it[:, 1], it[:, 5], float(s1), float(s2), it[:, 6])
        d = np.abs(inv.joints - q)
        d[:, 8:] = np.abs(np.angle(np.exp(1j * d[:, 8:])))
        best = np.minimum(best, np.where(inv.real, d.max(axis=-1), np.inf))
    assert np.array_equal(T, before)
    assert best.max() < 1e-8


def test_ik_outside_theta_range_is_complex_continuation():
    # |sin theta_A| > 1 (5.59): pz far above the hip span
    T = T_EX1.copy()
    T[2, 3] = 200.0
    s = K.inverse(G, T, np.array(0.2), np.array(27.75), 20.2, 21.8, -1.0, -1.0)
    assert not s.real and not s.within_limits
    assert np.abs(s.joints.imag).max() > 1e-3


# ----------------------------------------------------------------------------- R_f


def test_feasible_region_branch_emptiness_example_1():
    regs = K.feasible_region(G, T_EX1, 50_000, np.random.default_rng(0))
    counts = {(r.sigma1, r.sigma2): len(r.points) for r in regs}
    assert set(counts) == {(-1, -1), (-1, 1), (1, -1), (1, 1)}
    assert counts[(-1, -1)] > 1000  # only sigma1 = sigma2 = -1 is non-empty (5.4.6.1)
    assert counts[(-1, 1)] == counts[(1, -1)] == counts[(1, 1)] == 0
    pts = regs[0].points
    assert pts.shape[1] == 2
    # P1 lies near the boundary of R_f (fig. 5.12): some points surround it
    assert np.any(np.hypot(pts[:, 0] - 0.2, (pts[:, 1] - 27.75) / 10) < 0.05)


def test_feasible_region_branch_emptiness_example_2():
    regs = K.feasible_region(G, T_EX2, 50_000, np.random.default_rng(0))
    counts = {(r.sigma1, r.sigma2): len(r.points) for r in regs}
    assert set(counts) == {(0, -1), (0, 1)}
    assert counts[(0, 1)] > 100 and counts[(0, -1)] == 0  # only sigma2 = +1 (5.4.6.2)
    pts = regs[1].points
    assert pts.shape[1] == 3
    # P3 = (-0.8, -0.2, 26) is a feasible solution: points around it
    assert np.any(np.abs(pts - [-0.8, -0.2, 26.0]).max(axis=1) < [0.1])


@pytest.mark.parametrize("T", [T_EX1, T_EX2], ids=["ex1", "ex2"])
def test_every_feasible_point_completes_to_a_valid_posture(T):
    regs = K.feasible_region(G, T, 20_000, np.random.default_rng(1))
    n = 0
    for r in regs:
        if not len(r.points):
            continue
        for where in (0.0, 0.5, 1.0):
            s = K.posture_at(G, T, r.points[:300], float(r.sigma1), float(r.sigma2), where)
            assert s.real.all() and s.within_limits.all() and s.in_workspace.all()
            assert np.all(s.range_y1A[:, 0] <= s.range_y1A[:, 1] + 1e-9)  # (5.78)-(5.79)
            Tf = K.forward(G, s.joints.real).T_B_A
            assert np.abs(Tf - T).max() < 1e-8
        n += len(r.points)
    assert n > 0


def _grid_feasible(phi1B, yB, phi2B, ys):
    """Per sample, whether the general IK (``K.inverse``, branch sigma = (-1, -1) of
    example 5.4.6.1) gives a valid posture for some y_1A and some y_1B among ``ys``: side A
    with all four lengths within [rho0, rho0 + drho] and both A modules in WS_pm, side B
    likewise (each side's lengths depend only on its own y_1j)."""
    rho0, drho = G[2], G[3]
    pm = K.phi_limit(G)
    m, k = len(phi1B), len(ys)
    s = K.inverse(G, T_EX1, np.repeat(phi1B, k), np.repeat(yB, k), np.tile(ys, m), np.tile(ys, m), -1.0, -1.0)
    q, it = np.real(s.joints), np.real(s.intermediate)
    ok = s.real & np.repeat(np.abs(phi2B) <= pm, k) & (it[:, 8] > 0)
    in_lim = (q[:, :8] >= rho0 - 1e-9) & (q[:, :8] <= rho0 + drho + 1e-9)
    ws = np.stack([K.in_module_workspace(G, it[:, 2 * j], it[:, 2 * j + 1], pm) for j in range(4)], -1)
    side_a = (ok & in_lim[:, :4].all(-1) & ws[:, :2].all(-1)).reshape(m, k).any(-1)
    side_b = (ok & in_lim[:, 4:].all(-1) & ws[:, 2:].all(-1)).reshape(m, k).any(-1)
    return side_a & side_b


def test_feasible_region_rejects_only_infeasible_samples():
    """Algorithm 1 (vectorized, with early compaction) against the general IK: the samples it
    draws are rebuilt from the same generator and each is solved by ``K.inverse`` over a grid
    of y_1A = y_1B values covering the module workspace (:func:`_grid_feasible`). No rejected
    sample may be solvable on a 0.05 grid; every accepted one must be, on a 0.05 grid or,
    for the few whose valid y range is thinner, on a 0.002 grid."""
    rho0, drho, h = G[2], G[3], G[5]
    n = 2000
    rng = np.random.default_rng(2)
    pm = K.phi_limit(G)
    phi1B = rng.uniform(-pm, pm, n)
    u = rng.random(n)
    regs = K.feasible_region(G, T_EX1, n, np.random.default_rng(2))
    # lines 4 and 6-8 of Algorithm 1: phi_2B by (5.57) and y_B uniform on its interval
    sB, cB = K.phi_difference_B(T_EX1, -1.0)
    phi2B = K.wrap(phi1B - np.arctan2(sB, cB))
    lo1, hi1 = K.y_bounds(G, phi1B)
    lo2, hi2 = K.y_bounds(G, phi2B)
    yB = lo1 + lo2 - h + u * (hi1 + hi2 - lo1 - lo2)
    got = regs[0].points
    accepted = np.isin(phi1B, got[:, 0])
    assert accepted.sum() == len(got) > 100
    mine, theirs = np.argsort(phi1B[accepted]), np.argsort(got[:, 0])  # the same draws
    assert np.allclose(yB[accepted][mine], got[theirs, 1], rtol=0, atol=1e-12)
    feasible = _grid_feasible(phi1B, yB, phi2B, np.arange(rho0 - 0.5, rho0 + drho + 0.5, 0.05))
    assert not np.any(feasible & ~accepted), "Algorithm 1 rejected a sample the general IK solves"
    thin = np.flatnonzero(accepted & ~feasible)
    assert len(thin) < 0.1 * accepted.sum()
    fine = np.arange(rho0 - 0.01, rho0 + drho + 0.01, 0.002)
    assert _grid_feasible(phi1B[thin], yB[thin], phi2B[thin], fine).all(), "accepted but infeasible"


# ----------------------------------------------------------------------------- collisions


def _posture(g, q):
    f = K.forward(g, q)
    return C.robot_cuboids(g, K.leg_frames(g, f.intermediate, q[8:]), f.intermediate)


def test_home_posture_is_clear_and_converging_legs_collide():
    home = np.array([22.0] * 8 + [0.0, 0.0])
    assert C.self_collisions(_posture(G, home)) == []
    # inchworm postures (omega = pi/2, fig. 5.7): within joint limits for any mu here, but
    # the feet are 2 mu apart and the legs lean towards each other
    hits = {}
    for mu in (2.0, 4.0, 6.0):
        s = K.psik(G, "A", mu, np.pi / 2, 21.0, 21.0)
        assert s.feasible
        hits[mu] = C.self_collisions(_posture(G, s.joints))
    assert hits[2.0] == [("foot_A", "foot_B"), ("body_A", "body_B")]
    assert hits[4.0] == [("foot_A", "foot_B")]
    assert hits[6.0] == []


def test_sat_batch_agrees_with_fcl():
    rng = np.random.default_rng(0)
    q = random_joints(rng, 400)
    f = K.forward(G, q)
    batch = C.postures_collide(G, f.intermediate, q[:, 8:])
    single = np.array([bool(C.self_collisions(_posture(G, qi))) for qi in q])
    assert batch.sum() > 20 and (~batch).sum() > 20  # both outcomes occur
    assert np.array_equal(batch, single)


def test_foot_inside_a_beam_is_detected_and_resting_foot_is_not():
    home = np.array([22.0] * 8 + [0.0, 0.0])
    beam = C.Cuboid("beam", np.eye(4), np.array([200.0, 22.0, 22.0]))
    beam.T[:3, 3] = [0, -11.0, 0]  # top face at y = 0 of frame A: foot A rests on it
    cub = _posture(G, home)
    assert C.structure_collisions(cub, [beam]) == []
    sunk = np.eye(4)
    sunk[1, 3] = -1.0  # the whole robot 1 cm lower: foot A inside the beam
    assert ("foot_A", "beam") in C.structure_collisions(C.transformed(sunk, cub), [beam])
    f = K.forward(G, home)
    assert C.postures_collide(G, f.intermediate[None], home[None, 8:], [beam], sunk)[0]
    assert not C.postures_collide(G, f.intermediate[None], home[None, 8:], [beam])[0]


def test_void_around_foot_a_with_collisions_7_4_2_1():
    # identity orientation, foot B 3 cm from foot A: joint limits allow it, the legs do not
    T = np.eye(4)
    T[0, 3] = 3.0
    regs = K.feasible_region(G742, T, 20_000, np.random.default_rng(0))
    assert sum(len(r.points) for r in regs) > 1000
    for r in regs:
        s = K.posture_at(G742, T, r.points, float(r.sigma1), float(r.sigma2))
        assert C.postures_collide(G742, s.intermediate, s.joints[:, 8:]).all()
    # far away (20 cm) some postures are collision-free
    T[0, 3] = 20.0
    r = K.feasible_region(G742, T, 20_000, np.random.default_rng(0))[1]
    s = K.posture_at(G742, T, r.points, float(r.sigma1), float(r.sigma2))
    assert (~C.postures_collide(G742, s.intermediate, s.joints[:, 8:])).sum() > 100


def test_support_face():
    beam = C.Cuboid("beam", np.eye(4), np.array([22.0, 200.0, 22.0]))
    beam.T[:3, 3] = [0, 0, -11.0]
    foot = np.eye(4)
    foot[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # +Y_foot = +Z world
    assert C.support_face([beam], foot, 0.1) == "beam:+z"
    up = foot.copy()
    up[2, 3] = 0.5
    assert C.support_face([beam], up, 0.1) is None  # "walking on the air" (5.5.1)
    tilted = foot.copy()
    tilted[:3, :3] = foot[:3, :3] @ K.T_H_G(np.array(0.0))[:3, :3] @ K.T_G_F(np.array(0.3), 0.0, 0.0)[:3, :3]
    assert C.support_face([beam], tilted, 0.1) is None


# ----------------------------------------------------------------------------- Euler


def test_euler_zxz_round_trip():
    rng = np.random.default_rng(0)
    ang = np.stack(
        [
            rng.uniform(-np.pi, np.pi, 100),
            rng.uniform(0.01, np.pi - 0.01, 100),
            rng.uniform(-np.pi, np.pi, 100),
        ],
        -1,
    )
    R = K.euler_zxz_matrix(ang)
    assert np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3))
    assert np.allclose(K.euler_zxz_from_matrix(R), ang)
    rz = K.euler_zxz_matrix(np.array([0.7, 0.0, 0.0]))
    assert np.allclose(rz, K.T_F_foot(np.array(-0.7), np.array(0.0))[:3, :3])  # Rz(0.7)
