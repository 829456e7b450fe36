"""REST API v1: every verb, batches and bad input (422 naming the field, never a 500)."""

import numpy as np
import pytest

import robots
from robots import MAX_BATCH

KINDS = list(robots.REGISTRY)


def test_list_robots(client):
    r = client.get("/api/v1/robots")
    assert r.status_code == 200
    kinds = [x["kind"] for x in r.json()]
    assert kinds == KINDS
    rp = next(x for x in r.json() if x["kind"] == "2rpr-pr")
    assert rp["geometry"]["a1"] == 0.3 and rp["geometry"]["a2"] == -0.7
    assert {"thesis-3.1.2", "hyrecro-module"} <= set(rp["presets"])
    assert rp["presets"]["hyrecro-module"]["b1"] == 3.15


def test_landing_page_lists_robots_and_links(client):
    r = client.get("/")
    assert r.status_code == 200
    for kind in KINDS:
        assert f"<code>{kind}</code>" in r.text
    assert 'href="/docs"' in r.text
    assert client.get("/docs").status_code == 200
    assert client.get("/openapi.json").status_code == 200


def test_fk_six_solutions_and_quadruple_at_lambda_pi(client):
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": 0.9, "l2": 1.2}})
    assert r.status_code == 200
    sols = r.json()["solutions"]
    assert len(sols) == 6
    quad = [s for s in sols if s.get("multiplicity") == 4]
    assert len(quad) == 4
    for s in quad:
        assert abs(abs(s["pose"]["phi"]) - np.pi) < 1e-9 and abs(s["pose"]["y"]) < 1e-9
        assert s["real"] is True


def test_fk_complex_solutions_have_imag(client):
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": 1.325, "l2": 1.075}})
    sols = r.json()["solutions"]
    complex_ = [s for s in sols if not s["real"]]
    assert len(complex_) == 2
    assert all(abs(s["imag"]["phi"]) + abs(s["imag"]["y"]) > 1e-6 for s in complex_)


def test_fk_batch_in_input_order(client):
    l1 = [0.9, 1.325, 1.0]
    l2 = [1.2, 1.075, 1.0]
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": l1, "l2": l2}})
    assert r.status_code == 200
    batch = r.json()["batch"]
    assert len(batch) == 3
    for sols, a, b in zip(batch, l1, l2, strict=True):
        single = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": a, "l2": b}})
        assert sols == single.json()["solutions"]


def test_fk_with_geometry_override(client):
    g = {"a1": 2.5, "a2": -2.5, "b1": 3.15, "b2": 3.15, "l_min": 10, "l_max": 15}
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"geometry": g, "joints": {"l1": 12, "l2": 12}})
    sols = r.json()["solutions"]
    # symmetric module at equal lengths: the platform parallel to the base (phi = 0) is real
    assert any(s["real"] and abs(s["pose"]["phi"]) < 1e-9 and s["pose"]["y"] > 0 for s in sols)


def test_ik_and_round_trip(client):
    r = client.post("/api/v1/robots/2rpr-pr/ik", json={"pose": {"phi": 0.4, "y": 1.1}})
    assert r.status_code == 200
    (sol,) = r.json()["solutions"]
    assert sol["real"] and sol["within_limits"]
    fk = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": sol["joints"]}).json()
    assert any(
        abs(s["pose"]["phi"] - 0.4) < 1e-9 and abs(s["pose"]["y"] - 1.1) < 1e-9 for s in fk["solutions"]
    )


def test_ik_outside_limits_flagged(client):
    r = client.post("/api/v1/robots/2rpr-pr/ik", json={"pose": {"phi": 0.0, "y": 5.0}})
    assert r.json()["solutions"][0]["within_limits"] is False


def test_singularities_points_have_joints_and_pose(client):
    r = client.post("/api/v1/robots/2rpr-pr/singularities", json={"samples": 181})
    assert r.status_code == 200
    curves = r.json()["curves"]
    assert curves and all(c["type"] == "parallel" for c in curves)
    p = curves[0]["points"][len(curves[0]["points"]) // 2]
    assert set(p["joints"]) == {"l1", "l2"} and set(p["pose"]) == {"phi", "y"}
    # the pose is singular: det J_pose (3.23) vanishes
    from kinematics.rprpr import det_jpose

    assert abs(det_jpose((0.3, -0.7, 0.6, 0.5), np.array([p["pose"]["phi"], p["pose"]["y"]]))) < 1e-9


def test_track_keeps_labels_continuous(client):
    theta = np.linspace(0, 2 * np.pi, 400)
    l1 = (1.025 + 0.3 * np.cos(theta)).tolist()
    l2 = (1.075 + 0.3 * np.sin(theta)).tolist()
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": l1, "l2": l2}, "track": True})
    batch = r.json()["batch"]
    phi = np.array([[s["pose"]["phi"] + 1j * s["imag"]["phi"] for s in sols] for sols in batch])
    step = np.abs(np.diff(np.exp(1j * phi.real), axis=0)).max()
    assert step < 0.2  # no label jumps between neighbouring samples


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"joints": {"l1": 1.0}}, "l2"),
        ({"joints": {"l1": "a", "l2": 1.0}}, "l1"),
        ({"joints": {"l1": True, "l2": 1.0}}, "l1"),
        ({"joints": {"l1": [1.0, 2.0], "l2": [1.0]}}, "joints"),
        ({"joints": {"l1": 1.0, "l2": 1.0, "l3": 1.0}}, "l3"),
        ({"geometry": {"b1": 0}, "joints": {"l1": 1.0, "l2": 1.0}}, "b1"),
        ({"geometry": {"b2": -1}, "joints": {"l1": 1.0, "l2": 1.0}}, "b2"),
        ({"geometry": {"a1": 0.5, "a2": 0.5}, "joints": {"l1": 1.0, "l2": 1.0}}, "a2"),
        ({"geometry": {"a1": "x"}, "joints": {"l1": 1.0, "l2": 1.0}}, "a1"),
        ({"geometry": {"zz": 1}, "joints": {"l1": 1.0, "l2": 1.0}}, "zz"),
        ({"joints": {"l1": [], "l2": []}}, "l1"),
        ({}, "joints"),
    ],
)
def test_fk_bad_input_is_422_naming_field(client, body, field):
    r = client.post("/api/v1/robots/2rpr-pr/fk", json=body)
    assert r.status_code == 422, r.text
    locs = [str(x) for d in r.json()["detail"] for x in d["loc"]]
    assert field in locs


@pytest.mark.parametrize("bad", ["NaN", "Infinity", "-Infinity"])
def test_fk_nan_inf_rejected(client, bad):
    body = f'{{"joints": {{"l1": {bad}, "l2": 1.0}}}}'
    r = client.post("/api/v1/robots/2rpr-pr/fk", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422
    assert "l1" in str(r.json()["detail"])


def test_fk_batch_cap(client):
    n = MAX_BATCH + 1
    r = client.post("/api/v1/robots/2rpr-pr/fk", json={"joints": {"l1": [1.0] * n, "l2": [1.0] * n}})
    assert r.status_code == 422 and "batch" in r.text


def test_unknown_robot_404(client):
    assert client.post("/api/v1/robots/nope/fk", json={"joints": {}}).status_code == 404
    assert client.get("/api/v1/robots/nope").status_code == 404


def test_unknown_verb_404(client):
    assert client.post("/api/v1/robots/2rpr-pr/dance", json={}).status_code == 404


def test_singularities_bad_option_422(client):
    r = client.post("/api/v1/robots/2rpr-pr/singularities", json={"samples": -3})
    assert r.status_code == 422 and "samples" in r.text
    r = client.post("/api/v1/robots/2rpr-pr/singularities", json={"bogus": 1})
    assert r.status_code == 422 and "bogus" in r.text


def test_ik_bad_pose_422(client):
    r = client.post("/api/v1/robots/2rpr-pr/ik", json={"pose": {"phi": 0.1}})
    assert r.status_code == 422 and "y" in str(r.json()["detail"])


@pytest.mark.parametrize("kind", KINDS)
def test_every_robot_answers_every_verb(client, kind):
    info = client.get(f"/api/v1/robots/{kind}").json()
    robot = robots.get(kind)
    q = robot.home(robot.default_geometry)
    joints = robot.joints_dict(q)
    fk = client.post(f"/api/v1/robots/{kind}/fk", json={"joints": joints})
    assert fk.status_code == 200, fk.text
    real = [s for s in fk.json()["solutions"] if s["real"]]
    assert real
    assert set(real[0]["pose"]) == set(info["pose"])  # the listed pose fields are the JSON keys
    ik = client.post(f"/api/v1/robots/{kind}/ik", json={"pose": real[0]["pose"]})
    assert ik.status_code == 200, ik.text
    best = min(max(abs(s["joints"][n] - joints[n]) for n in joints) for s in ik.json()["solutions"])
    assert best < 1e-6
    sing = client.post(f"/api/v1/robots/{kind}/singularities", json={})
    assert sing.status_code == 200 and sing.json()["curves"]
    assert [j["name"] for j in info["joints"]] == list(robot.joint_names)
