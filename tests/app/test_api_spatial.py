"""REST API v1 for the spatial robots (delta, stewart): verbs, extras and 422s."""

import numpy as np

from kinematics import stewart as K
from robots.stewart import Stewart

API = "/api/v1/robots"
STEWART = Stewart()


def test_spatial_robots_are_listed(client):
    r = client.get(API)
    assert r.status_code == 200
    by_kind = {x["kind"]: x for x in r.json()}
    assert by_kind["delta"]["pose"] == ["x", "y", "z"]
    assert set(by_kind["delta"]["geometry"]) == {"R", "r", "la", "lb"}
    st = by_kind["stewart"]
    assert st["pose"] == ["x", "y", "z", "alpha", "beta", "gamma"]
    assert len(st["geometry"]["a"]) == 6 and st["geometry"]["a"][0] == [0.6, 0.0, 0.05]
    assert st["geometry"]["rho_min"] == 0.55 and st["geometry"]["rho_max"] == 1.0
    assert {"symmetric 6-6", "6-3"} <= set(st["presets"])


def test_delta_fk_two_modes_and_ik_eight(client):
    r = client.post(f"{API}/delta/fk", json={"joints": {"theta1": 0.5, "theta2": 0.3, "theta3": 0.7}})
    assert r.status_code == 200
    sols = r.json()["solutions"]
    assert len(sols) == 2 and all(s["real"] for s in sols)
    low = sols[0]["pose"]
    assert low["z"] < 0
    r = client.post(f"{API}/delta/ik", json={"pose": low})
    assert r.status_code == 200
    modes = r.json()["solutions"]
    assert len(modes) == 8 and all(m["real"] for m in modes)
    d = [
        max(
            abs(m["joints"]["theta1"] - 0.5),
            abs(m["joints"]["theta2"] - 0.3),
            abs(m["joints"]["theta3"] - 0.7),
        )
        for m in modes
    ]
    assert min(d) < 1e-9
    # Out of reach: complex joints with their imaginary parts.
    r = client.post(f"{API}/delta/ik", json={"pose": {"x": 0, "y": 0, "z": -3}})
    sols = r.json()["solutions"]
    assert not any(s["real"] for s in sols) and all("joints_imag" in s for s in sols)


def test_delta_singularities_joint_slice(client):
    r = client.post(
        f"{API}/delta/singularities",
        json={"geometry": {"lb": 0.42, "la": 0.3}, "fixed": "theta3", "value": 0.5, "samples": 81},
    )
    assert r.status_code == 200
    curves = r.json()["curves"]
    assert curves and all(c["type"] == "parallel" for c in curves)
    assert all(p["joints"]["theta3"] == 0.5 for c in curves for p in c["points"])


def test_stewart_fk_all_modes_with_solver_report(client):
    x = np.array([0.3, -0.1, 0.65, 0.63, 0.0, 0.3])
    g = STEWART.default_geometry
    rho = K.inverse(g.A, g.B, x)
    r = client.post(f"{API}/stewart/fk", json={"joints": STEWART.joints_dict(rho)})
    assert r.status_code == 200
    sols = r.json()["solutions"]
    assert len(sols) == 40
    assert all({"success", "iterations", "residual"} <= set(s) for s in sols)
    assert all(s["success"] for s in sols)
    real = [s for s in sols if s["real"]]
    assert all(s["residual"] < 1e-10 for s in real)
    got = np.array([[s["pose"][n] for n in STEWART.pose_names] for s in real])
    assert np.min(np.linalg.norm(got - x, axis=-1)) < 1e-9
    cplx = [s for s in sols if not s["real"]]
    assert cplx and all(max(abs(v) for v in s["imag"].values()) > 0 for s in cplx)


def test_stewart_ik_reports_collision(client):
    free = {"x": 0.0, "y": 0.0, "z": 0.74, "alpha": 0.0, "beta": 0.0, "gamma": 0.5}
    hit = {**free, "z": 0.6, "gamma": 0.0}
    for pose, expected in ((free, False), (hit, True)):
        r = client.post(f"{API}/stewart/ik", json={"pose": pose})
        assert r.status_code == 200
        (sol,) = r.json()["solutions"]
        assert sol["collision"] is expected and sol["real"] is True
    r = client.post(f"{API}/stewart/collisions", json={"pose": hit})
    assert r.status_code == 200
    body = r.json()
    assert body["collision"] is True
    assert body["pairs"] == [["leg2", "leg4"], ["leg2", "leg6"], ["leg4", "leg6"]]
    assert len(body["checked"]) == 28


def test_stewart_fk_track_verb(client):
    g = STEWART.default_geometry
    x = STEWART.home_pose(g)
    x2 = x + np.array([0.01, -0.01, 0.005, 0.02, -0.01, 0.01])
    rho2 = K.inverse(g.A, g.B, x2)
    r = client.post(
        f"{API}/stewart/fk-track",
        json={"joints": STEWART.joints_dict(rho2), "previous": STEWART.pose_dict(x)},
    )
    assert r.status_code == 200
    body = r.json()
    assert body["success"] is True and body["residual"] < 1e-10 and 1 <= body["iterations"] <= 10
    assert np.allclose([body["pose"][n] for n in STEWART.pose_names], x2, atol=1e-9)


def test_spatial_bad_input_is_422_naming_the_field(client):
    cases = [
        (
            "stewart/fk",
            {"geometry": {"a": [[0, 0, 0]] * 5}, "joints": {f"rho{i}": 0.7 for i in range(1, 7)}},
            ["body", "geometry", "a"],
        ),
        ("stewart/fk", {"joints": {f"rho{i}": 0.7 for i in range(1, 6)}}, ["body", "joints", "rho6"]),
        (
            "stewart/fk",
            {"joints": {**{f"rho{i}": 0.7 for i in range(1, 6)}, "rho6": -0.7}},
            ["body", "joints", "rho6"],
        ),
        ("stewart/ik", {"geometry": {"rho_min": 2.0}, "pose": {"x": 0}}, ["body", "geometry", "rho_max"]),
        ("stewart/singularities", {"axes": ["y", "q"]}, ["body", "axes"]),
        (
            "stewart/singularities",
            {"slice": "joints", "at": {**{f"rho{i}": 0.7 for i in range(1, 6)}, "rho6": [0.7, 0.8]}},
            ["body", "at", "rho6"],
        ),
        ("stewart/singularities", {"lo": ["a", 1]}, ["body", "lo"]),
        ("stewart/fk-track", {"joints": {f"rho{i}": 0.7 for i in range(1, 7)}}, ["body", "previous"]),
        ("stewart/collisions", {"pose": {"x": 0}}, ["body", "pose", "y"]),
        (
            "delta/fk",
            {"geometry": {"lb": -1}, "joints": {"theta1": 0, "theta2": 0, "theta3": 0}},
            ["body", "geometry", "lb"],
        ),
        ("delta/singularities", {"fixed": "theta4"}, ["body", "fixed"]),
        ("delta/ik", {"pose": {"x": 0, "y": 0, "z": "low"}}, ["body", "pose", "z"]),
    ]
    for path, body, loc in cases:
        r = client.post(f"{API}/{path}", json=body)
        assert r.status_code == 422, (path, r.text)
        # pydantic may name the element too (``lo.0``)
        assert r.json()["detail"][0]["loc"][: len(loc)] == loc, (path, r.json())


def test_stewart_refuses_batches_that_would_hang(client):
    big = {f"rho{i}": [0.7] * 300 for i in range(1, 7)}
    r = client.post(f"{API}/stewart/fk", json={"joints": big})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "joints"]
