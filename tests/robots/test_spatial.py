"""The spatial robots' modules: validated geometry, presets, collisions, lab data."""

import dataclasses

import numpy as np
import pytest

from kinematics import FieldError
from robots.delta import Delta
from robots.stewart import Stewart

STEWART = Stewart()
DELTA = Delta()


# ----------------------------------------------------------------------------- Stewart


def test_default_is_the_double_ring_of_table_7_2():
    g = STEWART.default_geometry
    assert (g.rho_min, g.rho_max) == (0.55, 1.0)
    assert np.allclose(g.a[0], (0.6, 0.0, 0.05)) and np.allclose(g.a[1], (0.36, 0.0, 0.05))
    assert np.allclose(g.a[4], (0.6 * np.cos(np.deg2rad(-120)), 0.6 * np.sin(np.deg2rad(-120)), 0.05))
    assert np.allclose(g.b[0], (0.34, 0.0, -0.05)) and np.allclose(g.b[1], (-0.17, 0.0, -0.05))
    assert np.allclose(g.b[3], (0.17 * np.cos(np.deg2rad(300)), 0.17 * np.sin(np.deg2rad(300)), -0.05))
    assert {"symmetric 6-6", "6-3"} <= set(STEWART.presets)
    spec = STEWART.joint_specs(g)
    assert [s.name for s in spec] == ["rho1", "rho2", "rho3", "rho4", "rho5", "rho6"]
    assert all((s.min, s.max, s.unit) == (0.55, 1.0, "m") for s in spec)


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"a": [[0, 0, 0]] * 5}, "geometry.a"),
        ({"b": [[0, 0]] * 6}, "geometry.b"),
        ({"a": [[0, 0, "x"]] * 6}, "geometry.a"),
        ({"b": [[0, 0, float("nan")]] * 6}, "geometry.b"),
        ({"a": [[0.1, 0.2, 0.0]] * 6}, "geometry.a"),
        ({"rho_min": 0.9, "rho_max": 0.8}, "geometry.rho_max"),
        ({"rho_min": -1.0}, "geometry.rho_min"),
        ({"c": 1.0}, "geometry.c"),
    ],
)
def test_stewart_bad_geometry_names_the_field(values, field):
    with pytest.raises(FieldError) as e:
        STEWART.geometry(values)
    assert e.value.field == field


def test_stewart_geometry_from_json_lists_equals_the_preset():
    g = STEWART.presets["6-3"]
    d = {"a": [list(p) for p in g.a], "b": [list(p) for p in g.b], "rho_min": 0.45, "rho_max": 0.95}
    assert STEWART.geometry(d) == g
    rows = STEWART.joint_positions_table(g)
    assert len(rows) == 6 and all(len(r) == 6 for r in rows)
    assert STEWART.geometry_from_table(g, rows) == g
    with pytest.raises(FieldError) as e:
        STEWART.geometry_from_table(g, rows[:5])
    assert e.value.field == "geometry.table"


def test_home_is_inside_the_limits_and_collision_free():
    for name, g in STEWART.presets.items():
        x = STEWART.home_pose(g)
        q = STEWART.home(g)
        assert STEWART.within_limits(g, q), name
        assert not STEWART.collides(g, q, x), name
        ik = STEWART.ik(g, x)
        assert ik.extra["collision"].shape == (1,) and not ik.extra["collision"][0]


def test_collision_cases_double_ring():
    g = STEWART.default_geometry
    # gamma = 0: the three inner legs cross the z axis at the same height.
    x = np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0])
    assert STEWART.colliding_links(g, x) == [("leg2", "leg4"), ("leg2", "leg6"), ("leg4", "leg6")]
    # Thesis example pose of 7.3.1 (x = 0.3, alpha = 0.63): legs 2-4 and 2-6 interfere.
    x = np.array([0.3, -0.1, 0.6, 0.63, 0.0, 0.0])
    assert STEWART.colliding_links(g, x) == [("leg2", "leg4"), ("leg2", "leg6")]
    # Platform pushed into the base: the two discs collide, and so do legs with discs.
    x = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.5])
    pairs = STEWART.colliding_links(g, x)
    assert ("base", "platform") in pairs and ("base", "leg1") in pairs
    # Turned by gamma = 0.5 at a mid height: free.
    assert STEWART.colliding_links(g, np.array([0.0, 0.0, 0.74, 0.0, 0.0, 0.5])) == []
    # IK reports the collision flag per pose of a batch.
    X = np.array([[0.0, 0.0, 0.6, 0.0, 0.0, 0.0], [0.0, 0.0, 0.74, 0.0, 0.0, 0.5]])
    before = X.copy()
    ik = STEWART.ik(g, X)
    assert np.array_equal(X, before)
    assert ik.extra["collision"].tolist() == [[True], [False]]
    extra = STEWART.solution_extra(ik.extra, (0, 0))
    assert extra == {"collision": True}


def test_six_three_legs_sharing_a_joint_are_not_a_collision():
    from kinematics import stewart_collision as C

    g = STEWART.presets["6-3"]
    pairs = C.checked_pairs(g.A, g.B)
    assert (1, 2) not in pairs and (3, 4) not in pairs and (5, 6) not in pairs
    assert (1, 3) in pairs and (0, 7) in pairs and len(pairs) == 28 - 3


def test_stewart_fk_extra_and_solution_extra():
    g = STEWART.default_geometry
    q = STEWART.home(g)
    fk = STEWART.fk(g, q)
    assert fk.count == 40
    i = int(np.flatnonzero(fk.real)[0])
    e = STEWART.solution_extra(fk.extra, (i,))
    assert e["success"] is True and isinstance(e["iterations"], int) and e["residual"] < 1e-10
    x = STEWART.home_pose(g)
    assert np.min(np.linalg.norm(fk.pose[fk.real].real - x, axis=-1)) < 1e-9
    tr = STEWART.fk_track(g, q + 0.001, x)
    assert tr.success and tr.residual < 1e-10
    assert np.linalg.norm(tr.pose - x) < 0.05


def test_stewart_singularity_options_are_validated():
    g = STEWART.default_geometry
    with pytest.raises(FieldError) as e:
        STEWART.singularities(g, axes=["y", "y"])
    assert e.value.field == "axes"
    with pytest.raises(FieldError) as e:
        STEWART.singularities(g, at={"x": 0.0})
    assert e.value.field == "at.y"
    with pytest.raises(FieldError) as e:
        STEWART.singularities(g, slice="cube")
    assert e.value.field == "slice"
    with pytest.raises(FieldError) as e:
        STEWART.singularities(g, samples=10**6)
    assert e.value.field == "samples"
    curves = STEWART.singularities(g, samples=60)
    assert curves and all(c.type == "parallel" for c in curves)
    for c in curves:
        assert np.allclose(c.joints, STEWART.ik(g, c.pose).joints[:, 0].real)
        assert np.max(np.abs(STEWART.det_jpose(g, c.pose))) < 1e-8


def test_stewart_scene_and_frame_round_trip():
    g = STEWART.default_geometry
    x = STEWART.home_pose(g)
    prims = STEWART.scene(g, STEWART.home(g), x)
    names = {p.name for p in prims}
    assert {"base", "platform", "leg1", "leg6", "A1", "B6"} <= names
    leg1 = next(p for p in prims if p.name == "leg1")
    assert np.isclose(np.linalg.norm(np.subtract(leg1.end, leg1.start)), STEWART.home(g)[0])
    pos, wxyz = STEWART.ee_frame(g, x)
    assert np.allclose(STEWART.pose_from_frame(g, pos, wxyz), x, atol=1e-12)


def test_stewart_workspace_slice():
    g = STEWART.default_geometry
    # The (y, z) slice of 7.3.1 (x = 0.3, alpha = 0.63, beta = 0): with gamma = 0 every
    # pose within the limits has the inner legs interfering; gamma = 0.5 frees most of it.
    ws0 = STEWART.workspace_slice(g, np.array([0.3, 0.0, 0.6, 0.63, 0.0, 0.0]), samples=24)
    assert not ws0["inside"].any() and ws0["colliding"].any()
    ws = STEWART.workspace_slice(g, np.array([0.3, 0.0, 0.6, 0.63, 0.0, 0.5]), samples=24)
    assert ws["inside"].shape == (24, 24)
    assert ws["inside"].sum() > ws["colliding"].sum() > 0
    assert not np.any(ws["inside"] & ws["colliding"])
    assert ws["boundary"]
    free = STEWART.workspace_slice(g, np.array([0.3, 0.0, 0.6, 0.63, 0.0, 0.5]), samples=24, collisions=False)
    assert np.array_equal(free["inside"], ws["inside"] | ws["colliding"])


# ----------------------------------------------------------------------------- Delta


@pytest.mark.parametrize(
    ("values", "field"),
    [
        ({"R": -0.1}, "geometry.R"),
        ({"r": 0.0}, "geometry.r"),
        ({"la": "long"}, "geometry.la"),
        ({"lb": float("inf")}, "geometry.lb"),
        ({"R": 2.0, "la": 0.1, "lb": 0.1}, "geometry.lb"),
    ],
)
def test_delta_bad_geometry_names_the_field(values, field):
    with pytest.raises(FieldError) as e:
        DELTA.geometry(values)
    assert e.value.field == field


def test_delta_presets_fk_ik_and_scene():
    for name, g in DELTA.presets.items():
        assert dataclasses.asdict(g).keys() == {"R", "r", "la", "lb"}
        q = DELTA.home(g)
        fk = DELTA.fk(g, q)
        assert fk.real.all(), name
        x = fk.pose[0].real
        assert x[2] < 0
        ik = DELTA.ik(g, x)
        assert ik.joints.shape == (8, 3) and ik.real.all()
        assert np.min(np.abs(ik.joints - q).max(axis=-1)) < 1e-10
        assert ik.within_limits[0]
        prims = DELTA.scene(g, q, x)
        assert len([p for p in prims if p.name.startswith("forearm")]) == 6


def test_delta_singularity_slices():
    g = DELTA.presets["short-forearm"]
    curves = DELTA.singularities(g)
    assert curves
    for c in curves:
        assert c.type == "parallel" and np.allclose(c.joints[:, 2], 0.5)
    pose_curves = DELTA.singularities(g, slice="pose", samples=81)
    assert {c.type for c in pose_curves} == {"parallel", "serial"}
    with pytest.raises(FieldError) as e:
        DELTA.singularities(g, fixed="theta9")
    assert e.value.field == "fixed"
    with pytest.raises(FieldError) as e:
        DELTA.singularities(g, lo=1.0, hi=0.0)
    assert e.value.field == "hi"
    inside = DELTA.joint_slice(g, 2, 0.5)
    assert inside and all(np.all(c >= -np.pi / 3 - 1e-3) for c in inside)


def test_delta_workspace_slice_counts_modes():
    g = DELTA.default_geometry
    ws = DELTA.workspace_slice(g, (0, 2), 0.0, (-0.6, -0.8), (0.6, 0.0), samples=31)
    assert ws["inside"].any() and not ws["inside"].all()
    assert ws["modes"].max() <= 8 and ws["modes"].max() >= 1


def test_batched_collision_check_matches_the_per_pose_fcl_check():
    from kinematics import stewart_collision as C

    g = STEWART.default_geometry
    rng = np.random.default_rng(7)
    X = np.concatenate(
        [rng.uniform(-0.3, 0.3, (300, 2)), rng.uniform(0.0, 1.0, (300, 1)), rng.uniform(-0.8, 0.8, (300, 3))],
        -1,
    )
    before = X.copy()
    batched = C.collides(g.A, g.B, X)
    assert np.array_equal(X, before)
    per_pose = np.array([bool(C.colliding_pairs(g.A, g.B, x)) for x in X])
    assert np.array_equal(batched, per_pose)
    assert 0.1 < batched.mean() < 0.95  # both outcomes occur


@pytest.mark.parametrize(
    ("preset", "finite"), [("double-ring (table 7.2)", 40), ("symmetric 6-6", 28), ("6-3", 16)]
)
def test_stewart_preset_solution_counts(preset, finite):
    """The presets' counts (README, preset comments): the others go to infinity, and the
    extras carry a condition number per solution."""
    g = STEWART.presets[preset]
    fk = STEWART.fk(g, STEWART.home(g))
    assert int(fk.extra["success"].sum()) == finite
    assert int(fk.extra["at_infinity"].sum()) == 40 - finite
    i = int(np.flatnonzero(fk.extra["success"])[0])
    e = STEWART.solution_extra(fk.extra, (i,))
    assert 1 <= e["condition"] < 1e8 and e["at_infinity"] is False


def test_stewart_joint_slice_is_seeded_from_the_whole_plane():
    """Seeds from the real modes at a grid of the slice plane: at least the curves the
    modes at the given point reach, each on the plane (four legs fixed) and singular."""
    from kinematics import stewart as K

    g = STEWART.default_geometry
    q0 = STEWART.home(g)
    curves = STEWART.singularities(g, slice="joints", axes=["rho1", "rho2"])
    f = K.forward(g.A, g.B, q0)
    lo, hi = g.rho_min, g.rho_max
    only_here = K.singularity_slice_joints(g.A, g.B, q0, (0, 1), f.pose[f.real].real, lo, hi)
    assert len(curves) >= len(only_here) >= 1
    seeds = STEWART._slice_seeds(g, q0, (0, 1), (lo, lo), (hi, hi))
    assert len(seeds) > int(f.real.sum())  # modes from other points of the plane
    for c in curves:
        assert np.allclose(c.joints[:, 2:], q0[2:], atol=1e-8)
        assert np.max(np.abs(STEWART.det_jpose(g, c.pose))) < 1e-8
