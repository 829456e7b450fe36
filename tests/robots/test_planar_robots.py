"""The planar robots 5r, 3rpr, 3rrr: geometry validation (FieldError naming the field),
presets, home, scene, FK/IK through the Robot interface, panel data."""

import numpy as np
import pytest

import robots
from kinematics import FieldError

PLANAR = ["5r", "3rpr", "3rrr"]


@pytest.mark.parametrize("kind", PLANAR)
def test_home_is_assembled_and_round_trips(kind):
    r = robots.get(kind)
    for name, g in r.presets.items():
        q = r.home(g)
        assert q.shape == (len(r.joint_names),)
        assert np.all(r.within_limits(g, q)), name
        sols = r.fk(g, q)
        assert sols.real.any(), name
        x = sols.pose[np.argmax(sols.real)].real
        ik = r.ik(g, x)
        dq = np.abs(np.angle(np.exp(1j * (ik.joints.real - q))))
        assert np.min(np.max(dq, axis=-1)) < 1e-9, name
        prims = r.scene(g, q, x)
        assert len(prims) >= 8


@pytest.mark.parametrize(
    ("kind", "values", "field"),
    [
        ("5r", {"l1": -1.0}, "geometry.l1"),
        ("5r", {"d": 0}, "geometry.d"),
        ("5r", {"l2": "a"}, "geometry.l2"),
        ("3rpr", {"l2": 0.0}, "geometry.l2"),
        ("3rpr", {"c2": 0.0}, "geometry.c2"),
        ("3rpr", {"c3": 1.1}, "geometry.c3"),
        ("3rpr", {"c3": 0.0}, "geometry.c3"),
        ("3rpr", {"l3": 0.7}, "geometry.l3"),
        ("3rpr", {"c3": 0.44, "l3": 0.28}, "geometry.l3"),
        ("3rpr", {"beta": float("nan")}, "geometry.beta"),
        ("3rrr", {"a": [0.1, 0.2]}, "geometry.a"),
        ("3rrr", {"b": [0.1, -0.2, 0.3]}, "geometry.b"),
        ("3rrr", {"h": 0}, "geometry.h"),
        ("3rrr", {"c2x": 0.0}, "geometry.c2x"),
        ("3rrr", {"nope": 1}, "geometry.nope"),
    ],
)
def test_bad_geometry_names_the_field(kind, values, field):
    with pytest.raises(FieldError) as e:
        robots.get(kind).geometry(values)
    assert e.value.field == field


def test_counts_through_the_interface():
    r5, r3p, r3r = (robots.get(k) for k in PLANAR)
    g = r5.default_geometry
    assert r5.fk(g, np.array([1.8, 1.3])).count == 2
    assert r5.ik(g, np.array([0.5, 1.2])).joints.shape == (4, 2)
    g = r3p.default_geometry
    assert r3p.fk(g, np.array([0.6, 1.0, 0.5])).count == 6
    g = r3r.default_geometry
    assert r3r.fk(g, r3r.home(g)).count == 6
    assert r3r.ik(g, np.array([0.25, 0.1, 0.0])).joints.shape == (8, 3)


def test_3rpr_analytic_dispatch_and_overlays():
    r = robots.get("3rpr")
    assert r.is_analytic(r.default_geometry)
    assert not r.is_analytic(r.presets["almost-analytic"])
    o = r.analytic_overlays(r.default_geometry, 1, 1.0)
    # the gamma-curves cross the plane rho2 = 1 at omega = 1 (points d, e, g, h of fig. 3.17a)
    for pts in o.gamma_points.values():
        assert len(pts) == 1 and abs(pts[0][1] - 1.0) < 1e-12
    assert np.allclose(o.gamma_points["0-"][0], [0.6, 1.0, 0.5])
    with pytest.raises(FieldError) as e:
        r.analytic_overlays(r.presets["general"], 1, 1.0)
    assert e.value.field == "geometry.d3"


def test_singularity_options_validated():
    r = robots.get("3rpr")
    g = r.default_geometry
    for opts, field in (
        ({"fixed": "rho9"}, "fixed"),
        ({"value": -1.0}, "value"),
        ({"samples": 5}, "samples"),
        ({"bogus": 1}, "bogus"),
    ):
        with pytest.raises(FieldError) as e:
            r.singularities(g, **opts)
        assert e.value.field == field
    curves = r.singularities(g, fixed="rho2", value=1.0, samples=64)
    assert curves and all(c.type == "parallel" for c in curves)


def test_5r_panel_data():
    r = robots.get("5r")
    w = r.task_plane(r.presets["short-proximal"], 81)
    assert w.components == 2 and w.parallel == []
    jp = r.joint_plane(r.default_geometry, 41)
    assert jp.count.shape == (41, 41) and jp.parallel
    with pytest.raises(FieldError):
        r.fk(r.default_geometry, np.array([np.pi / 3, 2 * np.pi / 3]))


@pytest.mark.parametrize("kind", PLANAR)
def test_ee_frame_round_trip(kind):
    r = robots.get(kind)
    g = r.default_geometry
    x = np.array([0.3, 0.2, 0.7])[: len(r.pose_names)]
    pos, wxyz = r.ee_frame(g, x)
    assert np.allclose(r.pose_from_frame(g, pos, wxyz), x)


@pytest.mark.parametrize("kind", PLANAR)
def test_inputs_not_mutated(kind):
    r = robots.get(kind)
    g = r.default_geometry
    q = np.tile(r.home(g), (4, 1))
    q0 = q.copy()
    sols = r.fk(g, q)
    assert np.array_equal(q, q0)
    x = np.real(sols.pose[:, 0, :]).copy()
    x0 = x.copy()
    r.ik(g, x)
    assert np.array_equal(x, x0)
