"""Every registered robot honours the robot interface (parametrized over the registry)."""

import dataclasses

import numpy as np
import pytest

import robots
from kinematics import FieldError

ROBOTS = list(robots.REGISTRY.values())
IDS = [r.kind for r in ROBOTS]


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_describe_has_names_limits_and_presets(robot):
    d = robot.describe()
    assert d["kind"] == robot.kind
    assert [j["name"] for j in d["joints"]] == list(robot.joint_names)
    assert all(j["min"] < j["max"] for j in d["joints"])
    assert d["pose"] == list(robot.pose_fields or robot.pose_names)
    assert d["presets"] and set(d["geometry"]) == {f.name for f in dataclasses.fields(robot.Geometry)}


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_presets_are_valid_and_frozen(robot):
    for name, g in robot.presets.items():
        assert robot.geometry(dataclasses.asdict(g)) == g, name
        field = dataclasses.fields(g)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(g, field, 0)


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_home_fk_has_a_real_solution_and_scene(robot):
    g = robot.default_geometry
    q = robot.home(g)
    assert q.shape == (len(robot.joint_names),)
    fk = robot.fk(g, q)
    assert fk.real.any()
    x = np.real(fk.pose[np.flatnonzero(fk.real)[0]])
    prims = robot.scene(g, q, x)
    assert prims
    for p in prims:
        for attr in ("start", "end", "center"):
            if hasattr(p, attr):
                assert np.all(np.isfinite(getattr(p, attr)))


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_fk_ik_round_trip_at_home(robot):
    g = robot.default_geometry
    q = robot.home(g)
    fk = robot.fk(g, q)
    for i in np.flatnonzero(fk.real):
        ik = robot.ik(g, np.real(fk.pose[i]))
        d = np.abs(ik.joints - q).max(axis=-1)
        assert d.min() < 1e-6, f"solution {i}: IK does not return the FK joints"


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_batch_fk_matches_single(robot):
    g = robot.default_geometry
    q = robot.home(g)
    lo, hi = robot.joint_limits(g)
    qb = np.stack([q, q + 0.01 * (hi - lo)])
    before = qb.copy()
    fb = robot.fk(g, qb)
    assert np.array_equal(qb, before)  # inputs never mutated
    f0 = robot.fk(g, q)
    assert fb.pose.shape[0] == 2
    # the same real solutions (as a set: a numerical solver may order them differently)
    single = np.real(f0.pose[f0.real])
    batch = np.real(fb.pose[0][fb.real[0]])
    assert len(single) == len(batch)
    for x in single:
        assert np.abs(batch - x).max(axis=-1).min() < 1e-6


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_bad_geometry_raises_field_error(robot):
    field = dataclasses.fields(robot.Geometry)[0].name
    with pytest.raises(FieldError) as e:
        robot.geometry({field: float("nan")})
    assert field in str(e.value)
    with pytest.raises(FieldError):
        robot.geometry({"no_such_field": 1.0})


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_singularity_curves_are_labelled(robot):
    curves = robot.singularities(robot.default_geometry)
    assert curves
    for c in curves:
        assert c.type in ("parallel", "serial")
        assert c.joints.shape[-1] == len(robot.joint_names)
        assert len(c.joints) == len(c.pose)


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_pose_specs_name_the_pose_and_its_units(robot):
    names = [s.name for s in robot.pose_specs]
    assert len(set(names)) == len(names) and tuple(names) == robot.pose_names
    for s in robot.pose_specs:
        assert (s.unit == "rad") == s.angular, s
        assert s.angular or s.unit in (robot.length_unit, ""), s
    assert robot.complex_coordinate is None or robot.complex_coordinate in names
    x = robot.ik(
        robot.default_geometry,
        np.real(robot.fk(robot.default_geometry, robot.home(robot.default_geometry)).pose[0]),
    )
    assert len(robot.working_modes) in (0, x.joints.shape[-2])


def test_working_mode_labels_carry_the_elbow_signs():
    assert robots.get("5r").working_mode_label(1) == "2 (+-)"
    assert robots.get("3rrr").working_mode_label(7) == "8 (---)"
    assert robots.get("delta").working_mode_label(0) == "1"


def test_a_robot_without_pose_specs_is_refused_at_class_creation():
    with pytest.raises(TypeError, match="pose_specs"):

        class NoPose(robots.RPRPR):
            pose_specs = ()

    with pytest.raises(TypeError, match="complex_coordinate 'w'"):

        class BadPlot(robots.RPRPR):
            complex_coordinate = "w"
