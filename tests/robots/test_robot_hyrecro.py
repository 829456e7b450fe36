"""The HyReCRo robot module: geometry, presets, JSON mapping, IK options, scene, structures."""

import dataclasses

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics import hyrecro as K
from robots.hyrecro import HyReCRo
from robots.structures import STRUCTURES, structure

R = HyReCRo()
G = R.default_geometry
T_EX1 = np.array(
    [
        [0, 0, -1, -20],
        [np.sin(np.pi / 3), np.cos(np.pi / 3), 0, 5],
        [np.cos(np.pi / 3), -np.sin(np.pi / 3), 0, 30],
        [0, 0, 0, 1.0],
    ]
)
T_EX2 = np.array([[0, 1, 0, 11], [-1, 0, 0, -11], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def test_registered_with_presets():
    assert robots.get("hyrecro") is robots.REGISTRY["hyrecro"]
    p = R.presets
    assert dataclasses.astuple(p["thesis-5.3.1.1"]) == (4.0, 4.0, 19.0, 6.0, 15.6, 16.0)
    assert (p["thesis-6.2.1.3"].rho0, p["thesis-6.2.1.3"].drho) == (19.5, 5.0)
    assert p["thesis-7.4.2"].drho == 7.5
    assert dataclasses.astuple(p["prototype-8.1"]) == (2.5, 3.15, 10.0, 5.0, 11.0, 7.0)
    specs = R.joint_specs(G)
    assert [s.name for s in specs] == list(K.JOINTS)
    assert all((s.min, s.max) == (19.0, 25.0) for s in specs[:8])


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"rho0": 7.0}, "geometry.rho0"),
        ({"p": -1.0}, "geometry.p"),
        ({"t": 0}, "geometry.t"),
        ({"h": "x"}, "geometry.h"),
    ],
)
def test_bad_geometry(values, field):
    with pytest.raises(FieldError) as e:
        R.geometry(values)
    assert e.value.field == field


@pytest.mark.parametrize("name", list(HyReCRo.presets))
def test_every_preset_home_is_feasible_and_clear(name):
    g = R.presets[name]
    q = R.home(g)
    fk = R.fk(g, q)
    assert fk.real.all() and fk.pose.shape == (1, 16)
    assert R.within_limits(g, q) and not R.collides(g, q, np.real(fk.pose[0]))
    T = np.real(fk.pose[0]).reshape(4, 4)
    assert np.allclose(T[:3, 3], [g.t, 0, 0]) and np.allclose(T[:3, :3], np.eye(3))


def test_parse_pose_and_pose_dict():
    x = R.parse_pose({"T": T_EX1.tolist()})
    assert x.shape == (16,) and np.array_equal(x.reshape(4, 4), T_EX1)
    assert R.pose_dict(x) == {"T": T_EX1.tolist()}
    xb = R.parse_pose({"T": [T_EX1.tolist(), T_EX2.tolist()]})
    assert xb.shape == (2, 16)


@pytest.mark.parametrize(
    ("pose", "field"),
    [
        ({"T": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "pose.T"),
        ({"T": (2 * np.eye(4)).tolist()}, "pose.T"),
        ({"T": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]}, "pose.T"),
        ({"T": [[float("nan")] * 4] * 4}, "pose.T"),
        ({}, "pose.T"),
        ({"T": np.eye(4).tolist(), "x": 1}, "pose.x"),
    ],
)
def test_parse_pose_rejects(pose, field):
    with pytest.raises(FieldError) as e:
        R.parse_pose(pose)
    assert e.value.field == field


def test_ik_with_decision_and_branch_example_1():
    x = T_EX1.reshape(16)
    before = x.copy()
    dec = {"phi1B": 0.2, "yB": 27.75075, "y1A": 20.21, "y1B": 21.7925}
    ik = R.ik(G, x, decision=dec, branch={"sigma1": -1, "sigma2": -1})
    assert np.array_equal(x, before)
    assert ik.joints.shape == (1, 10) and ik.real[0] and ik.within_limits[0]
    q = R.joints_dict(ik.joints[0])
    assert round(q["thetaA"], 2) == -2.51 and round(q["thetaB"], 2) == -0.94
    extra = R.solution_extra(ik.extra, (0,))
    assert np.round(extra["ranges"]["y1A"], 2).tolist() == [20.21, 20.31]
    assert extra["branch"] == {"sigma1": -1, "sigma2": -1}
    assert set(extra["intermediate"]) == set(K.INTERMEDIATE)
    assert extra["intermediate"]["y1A"] == 20.21
    # every branch at once; only sigma1 = sigma2 = -1 is in the limits at P1
    allb = R.ik(G, x, decision=dec)
    assert allb.joints.shape == (4, 10)
    assert allb.within_limits.tolist() == [True, False, False, False]


def test_ik_case_2_needs_phi2B_and_no_sigma1():
    x = T_EX2.reshape(16)
    dec = {"phi1B": -0.8, "yB": 26.0, "y1A": 22.0, "y1B": 22.0}
    with pytest.raises(FieldError) as e:
        R.ik(G, x, decision=dec)
    assert e.value.field == "decision.phi2B"
    with pytest.raises(FieldError) as e:
        R.ik(G, x, decision={**dec, "phi2B": -0.2}, branch={"sigma1": 1, "sigma2": 1})
    assert e.value.field == "branch.sigma1"
    ik = R.ik(G, x, decision={**dec, "phi2B": -0.2}, branch={"sigma2": 1})
    assert ik.within_limits.tolist() == [True]
    assert R.solution_extra(ik.extra, (0,))["branch"] == {"sigma1": None, "sigma2": 1}
    with pytest.raises(FieldError) as e:
        R.ik(G, T_EX1.reshape(16), decision={**dec, "phi2B": 0.1})
    assert e.value.field == "decision.phi2B"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"decision": {"phi1B": 0.2, "yB": 27.0, "y1A": 20.0}}, "decision.y1B"),
        ({"decision": {"phi1B": "a", "yB": 27.0, "y1A": 20.0, "y1B": 21.0}}, "decision.phi1B"),
        ({"decision": {"phi1B": 0.2, "yB": 27.0, "y1A": 20.0, "y1B": 21.0, "z": 1}}, "decision.z"),
        ({"branch": {"sigma1": 2, "sigma2": 1}}, "branch.sigma1"),
        ({"branch": {"sigma1": 1}}, "branch.sigma2"),
        ({"reference": {"l1A": 20.0}}, "reference.r1A"),
    ],
)
def test_ik_bad_options(kwargs, field):
    with pytest.raises(FieldError) as e:
        R.ik(G, T_EX1.reshape(16), **kwargs)
    assert e.value.field == field


def test_ik_without_decision_returns_the_posture_closest_to_the_reference():
    rng = np.random.default_rng(0)
    lo, hi = R.joint_limits(G)
    found = 0
    for _ in range(40):
        q = lo + (hi - lo) * rng.random(10)
        q[:8] = 21.0 + 2.0 * rng.random(8)  # well inside WS_pm
        x = np.real(R.fk(G, q).pose[0])
        ik = R.ik(G, x, reference=R.joints_dict(q))
        d = np.abs(np.real(ik.joints) - q)
        d[:, 8:] = np.abs(np.angle(np.exp(1j * d[:, 8:])))
        assert d.max(axis=-1).min() < 1e-6
        found += 1
        if found == 4:
            break
    assert found == 4


def test_scene_actuators_have_the_joint_lengths():
    rng = np.random.default_rng(0)
    q = np.concatenate([19 + 6 * rng.random(8), [0.4, -1.1]])
    x = np.real(R.fk(G, q).pose[0])
    prims = {p.name: p for p in R.scene(G, q, x)}
    for name, v in R.joints_dict(q).items():
        if name.startswith("theta"):
            continue
        seg = prims[name]
        assert np.linalg.norm(np.subtract(seg.end, seg.start)) == pytest.approx(v, abs=1e-9)
    feet = [p for p in prims.values() if p.role == "foot"]
    assert {p.name for p in feet} == {"foot_A", "foot_B"}
    T = x.reshape(4, 4)
    fb = prims["foot_B"]
    assert np.allclose(fb.center, T[:3, :3] @ [0, (0.04 + 2.0) / 2, 0] + T[:3, 3])


def test_collision_boxes_and_self_collisions_agree():
    s = K.psik(G.g, "A", 2.0, np.pi / 2, 21.0, 21.0)
    boxes = R.collision_boxes(G, s.joints)
    assert [b.name for b in boxes] == [
        "collision_foot_A",
        "collision_body_A",
        "collision_foot_B",
        "collision_body_B",
        "collision_hip",
    ]
    assert R.self_collisions(G, s.joints) == [("foot_A", "foot_B"), ("body_A", "body_B")]
    x = np.real(R.fk(G, s.joints).pose[0])
    assert R.collides(G, np.stack([s.joints, R.home(G)]), np.stack([x, x])).tolist() == [True, False]


@pytest.mark.parametrize("name", STRUCTURES)
def test_structures_start_on_a_face(name):
    s = structure(name)
    TA = np.array(s.start)
    assert R.support(s, TA, 0.05) is not None
    lifted = TA.copy()
    lifted[2, 3] += 1.0
    assert R.support(s, lifted, 0.05) is None
    assert R.structure_collisions(G, R.home(G), s, TA) == []


def test_convex_transition_walk_on_fig_5_13():
    s = structure("fig-5.13")
    T_world_B = np.array(s.start)  # foot B fixed on the top face, as in 5.4.6.2
    ik = R.ik(
        G,
        T_EX2.reshape(16),
        decision={"phi1B": -0.8, "phi2B": -0.2, "yB": 26.0, "y1A": 22.0, "y1B": 22.0},
        branch={"sigma2": 1},
    )
    q = np.real(ik.joints[0])
    TA, TB = R.world_feet(G, q, "B", T_world_B)
    assert np.allclose(TB, T_world_B)
    assert R.support(s, TA, 0.05) == "beam:+x"  # foot A reached the side face: it may attach
    assert np.allclose(R.target_T_B_A("B", TB, TA), T_EX2, atol=1e-9)
    assert np.allclose(R.target_T_B_A("A", TA, TB), T_EX2, atol=1e-9)
    assert R.structure_collisions(G, q, s, TA) == []


def test_feasible_region_collision_free_removes_the_void():
    g = R.presets["thesis-7.4.2"]
    T = np.eye(4)
    T[0, 3] = 3.0
    raw = R.feasible_region(g, T, 10_000, 0)
    free = R.feasible_region_collision_free(g, T, 10_000, 0)
    assert sum(len(r.points) for r in raw) > 500
    assert sum(len(r.points) for r in free) == 0


def test_singularities_are_module_parallel_singularities():
    from kinematics import rprpr

    curves = R.singularities(G, samples=181)
    assert len(curves) % 4 == 0 and curves and all(c.type == "parallel" for c in curves)
    for k, c in enumerate(curves[:4]):
        lr = c.joints[:, 2 * k : 2 * k + 2]
        # the module pose at those lengths: one of its FK solutions is singular (3.23)
        f = rprpr.forward((4.0, -4.0, 4.0, 4.0), lr[:, ::-1])
        pose = np.stack([f.phi, f.y], axis=-1)
        det = np.abs(rprpr.det_jpose((4.0, -4.0, 4.0, 4.0), pose)).min(axis=-1)
        assert np.all(det < 1e-6 * (1 + np.abs(pose).max())), c.label
    with pytest.raises(FieldError):
        R.singularities(G, samples=3)


def test_inchworm_steps_along_fig_5_4_until_beam_b2():
    s = structure("fig-5.4")
    fixed, T_fixed = "A", np.array(s.start)
    walked = []
    for _ in range(2):
        ps = R.psik(G, fixed, 10.0, np.pi / 2, 21.0, 21.0)  # omega = pi/2: feet 2 mu apart
        assert ps.feasible
        TA, TB = R.world_feet(G, ps.joints, fixed, T_fixed)
        free, T_free = ("B", TB) if fixed == "A" else ("A", TA)
        walked.append(T_free[0, 3])
        hits = R.structure_collisions(G, ps.joints, s, TA)
        if R.support(s, T_free, 0.05) and not hits:
            fixed, T_fixed = free, T_free
    # the first step lands 20 cm ahead on b1; the second would put foot A inside b2 (x >= 27.4)
    assert walked == pytest.approx([20.0, 40.0])
    assert fixed == "B" and T_fixed[0, 3] == pytest.approx(20.0)
    assert ("foot_A", "b2") in R.structure_collisions(G, ps.joints, s, TA)
