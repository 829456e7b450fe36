"""REST API for the planar robots 5r, 3rpr, 3rrr: counts, residuals, singularities carrying
both joints and pose, robot verbs, 422 naming the field."""

import numpy as np
import pytest

from kinematics import fivebar, threerpr, threerrr

API = "/api/v1/robots"


def test_planar_kinds_listed(client):
    kinds = {x["kind"]: x for x in client.get(API).json()}
    assert {"5r", "3rpr", "3rrr"} <= set(kinds)
    assert kinds["3rpr"]["geometry"] == {"c2": 1.1, "c3": 0.3, "d3": 0.0, "l2": 0.7, "l3": 0.4, "beta": 0.0}
    assert kinds["3rrr"]["geometry"]["a"] == [0.18, 0.18, 0.18]
    assert [j["name"] for j in kinds["5r"]["joints"]] == ["theta1", "theta2"]


def test_3rpr_fk_six_solutions_with_residuals(client):
    r = client.post(f"{API}/3rpr/fk", json={"joints": {"rho1": 0.6, "rho2": 1.0, "rho3": 0.5}})
    assert r.status_code == 200
    sols = r.json()["solutions"]
    assert len(sols) == 6
    for s in sols:
        pose = np.array([complex(s["pose"][k], s["imag"][k]) for k in ("x", "y", "phi")])
        res = threerpr.constraint_residuals((1.1, 0.3, 0.0, 0.7, 0.4, 0.0), np.array([0.6, 1.0, 0.5]), pose)
        assert np.max(np.abs(res)) < 1e-9
    # the point d of fig. 3.17a is on gamma_0^-: a quadruple solution at phi = 0, y = 0
    quad = [s for s in sols if s.get("multiplicity") == 4]
    assert len(quad) == 4
    assert all(s["pose"]["phi"] == 0.0 and abs(s["pose"]["y"]) < 1e-12 and s["real"] for s in quad)


def test_3rpr_general_geometry_through_rest(client):
    geom = {"d3": 0.8, "beta": 0.9, "c3": 0.4, "l3": 0.6}
    r = client.post(f"{API}/3rpr/ik", json={"geometry": geom, "pose": {"x": 0.3, "y": 0.6, "phi": 0.2}})
    assert r.status_code == 200
    ik = r.json()["solutions"]
    assert len(ik) == 1
    r = client.post(f"{API}/3rpr/fk", json={"geometry": geom, "joints": ik[0]["joints"]})
    sols = r.json()["solutions"]
    assert len(sols) == 6
    best = min(
        abs(s["pose"]["x"] - 0.3) + abs(s["pose"]["y"] - 0.6) + abs(s["pose"]["phi"] - 0.2) for s in sols
    )
    assert best < 1e-9


def test_5r_and_3rrr_working_modes(client):
    r = client.post(f"{API}/5r/ik", json={"pose": {"x": 0.5, "y": 1.2}})
    sols = r.json()["solutions"]
    assert len(sols) == 4 and all(s["real"] for s in sols)
    g = (1.0, 1.0, 1.0, 1.0, 1.0)
    for s in sols:
        q = np.array([s["joints"]["theta1"], s["joints"]["theta2"]])
        assert np.max(np.abs(fivebar.constraint_residuals(g, q, np.array([0.5, 1.2])))) < 1e-12
    r = client.post(f"{API}/3rrr/ik", json={"pose": {"x": 0.25, "y": 0.1, "phi": 0.0}})
    sols = r.json()["solutions"]
    assert len(sols) == 8
    gr = (np.full(3, 0.18), np.full(3, 0.22), 0.15, 0.5, 0.3, 0.3)
    for s in sols:
        q = np.array([s["joints"][f"alpha{j}"] for j in (1, 2, 3)])
        assert np.max(np.abs(threerrr.constraint_residuals(gr, q, np.array([0.25, 0.1, 0.0])))) < 1e-12
        r = client.post(f"{API}/3rrr/fk", json={"joints": s["joints"]})
        fk = r.json()["solutions"]
        assert len(fk) == 6
        assert min(abs(f["pose"]["x"] - 0.25) + abs(f["pose"]["y"] - 0.1) for f in fk) < 1e-9


def test_5r_fk_two_modes_batch_tracked(client):
    t = np.linspace(1.5, 2.0, 11).tolist()
    r = client.post(f"{API}/5r/fk", json={"joints": {"theta1": t, "theta2": [1.2] * 11}, "track": True})
    assert r.status_code == 200
    batch = r.json()["batch"]
    assert len(batch) == 11 and all(len(b) == 2 for b in batch)


@pytest.mark.parametrize(
    ("kind", "body"),
    [
        ("5r", {"samples": 61}),
        ("3rpr", {"fixed": "rho2", "value": 1.0, "samples": 64}),
        ("3rrr", {"samples": 61}),
    ],
)
def test_singularities_carry_type_joints_and_pose(client, kind, body):
    r = client.post(f"{API}/{kind}/singularities", json=body)
    assert r.status_code == 200
    curves = r.json()["curves"]
    assert curves
    for c in curves:
        assert c["type"] in ("parallel", "serial")
        p = c["points"][0]
        assert set(p) == {"joints", "pose"}
    if kind == "3rpr":
        g = (1.1, 0.3, 0.0, 0.7, 0.4, 0.0)
        for c in curves:
            pose = np.array([[p["pose"][k] for k in ("x", "y", "phi")] for p in c["points"]])
            assert np.max(np.abs(threerpr.det_parallel(g, pose))) < 1e-9


@pytest.mark.parametrize(
    ("kind", "verb", "body", "field"),
    [
        ("5r", "fk", {"geometry": {"l1": -1}, "joints": {"theta1": 0, "theta2": 1}}, "geometry.l1"),
        ("5r", "fk", {"joints": {"theta1": 0}}, "joints.theta2"),
        ("3rpr", "fk", {"geometry": {"l3": 0.7}, "joints": {"rho1": 1, "rho2": 1, "rho3": 1}}, "geometry.l3"),
        ("3rpr", "singularities", {"fixed": "rho4"}, "fixed"),
        ("3rpr", "fk", {"joints": {"rho1": -1, "rho2": 1, "rho3": 1}}, "joints.rho1"),
        ("3rpr", "fk", {"joints": {"rho1": 1, "rho2": 1e6, "rho3": 1}}, "joints.rho2"),
        ("3rpr", "analytic", {"geometry": {"d3": 0.1}}, "geometry.d3"),
        ("3rpr", "transition", {"path": "nope"}, "path"),
        ("3rrr", "ik", {"geometry": {"a": [1, 2]}, "pose": {"x": 0, "y": 0, "phi": 0}}, "geometry.a"),
        ("3rrr", "singularities", {"value": 9.0}, "value"),
        ("5r", "real-plane", {"joints": {"theta1": "x", "theta2": 0}}, "joints.theta1"),
    ],
)
def test_bad_input_422_names_field(client, kind, verb, body, field):
    r = client.post(f"{API}/{kind}/{verb}", json=body)
    assert r.status_code == 422, r.text
    locs = [".".join(str(x) for x in d["loc"][1:]) for d in r.json()["detail"]]
    assert field in locs


def test_robot_verbs(client):
    r = client.post(f"{API}/5r/task-plane", json={"geometry": {"l1": 0.3, "l4": 0.3}, "samples": 81})
    assert r.status_code == 200 and r.json()["components"] == 2
    r = client.post(f"{API}/5r/task-plane", json={"samples": 81})
    assert r.json()["components"] == 1 and r.json()["parallel"]
    r = client.post(f"{API}/5r/real-plane", json={"joints": {"theta1": 1.9, "theta2": 1.2}})
    assert len(r.json()["intersections"]) == 2
    r = client.post(f"{API}/3rpr/analytic", json={"fixed": "rho2", "value": 1.0})
    assert r.status_code == 200
    assert np.allclose(r.json()["gamma_points"]["0-"][0], [0.6, 1.0, 0.5])
    r = client.post(f"{API}/3rpr/transition", json={"path": "rho2-circle", "steps": 361})
    body = r.json()
    assert len(body["joints"]) == 361 and body["start"] != body["end"]
    r = client.post(f"{API}/3rrr/planar-workspace", json={"phi": 0.0, "samples": 61})
    assert r.status_code == 200 and r.json()["area"] > 0


def test_3rrr_cusps_verb(client):
    r = client.post(f"{API}/3rrr/cusps", json={"fixed": "alpha1", "value": -1.5, "samples": 81})
    assert r.status_code == 200
    cusps = r.json()["cusps"]
    assert len(cusps) >= 1 and all(c["alpha1"] == -1.5 for c in cusps)


def test_3rpr_cusps_verb(client):
    geom = {"c3": 0.4, "d3": 0.8, "l3": 0.6, "beta": 0.9, "c2": 1.0}
    r = client.post(f"{API}/3rpr/cusps", json={"geometry": geom, "fixed": "rho1", "value": 0.4})
    assert r.status_code == 200
    cusps = r.json()["cusps"]
    assert len(cusps) == 6 and all(c["rho1"] == pytest.approx(0.4) for c in cusps)
