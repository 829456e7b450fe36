"""REST ``POST /robots/{kind}/plan`` (thesis 4.4.6): the two planners of fig. 4.13 on the 5R,
a nonsingular mode change on the 3RPR, reasons, 404 for robots without planning, 422 naming
the field."""

import numpy as np
import pytest

API = "/api/v1/robots"
START = {"theta1": 0.27410391, "theta2": 2.73364066}
GOAL = {"theta1": 1.98456641, "theta2": -3.12438615}


def _plan(client, kind, **body):
    return client.post(f"{API}/{kind}/plan", json=body)


def test_5r_naive_and_astar(client):
    body = {"start": {"joints": START}, "goal": {"joints": GOAL}, "assembly_mode": 0}
    naive = _plan(client, "5r", planner="naive", **body)
    assert naive.status_code == 200, naive.text
    n = naive.json()
    assert not n["feasible"] and n["unassemblable_fraction"] > 0.1 and "assembled" in n["reason"]
    assert n["joints"][0] == pytest.approx(START) and n["joints"][-1] == pytest.approx(GOAL)
    assert len(n["joints"]) == len(n["pose"]) == len(n["real"]) == len(n["det"])
    assert not all(n["real"])
    a = _plan(client, "5r", planner="astar", **body).json()
    assert a["feasible"] and a["reason"] is None and all(a["real"])
    assert a["min_det"] == pytest.approx(min(abs(d) for d in a["det"])) and a["min_det"] >= a["clearance"]
    assert a["nodes_expanded"] > 0 and a["seconds"] > 0 and a["start_mode"] == a["goal_mode"] == 0
    # the path's poses are the FK of its joints in mode 0
    q = np.array([[j["theta1"], j["theta2"]] for j in a["joints"][::25]])
    fk = client.post(
        f"{API}/5r/fk", json={"joints": {"theta1": q[:, 0].tolist(), "theta2": q[:, 1].tolist()}}
    )
    x = np.array([[s[0]["pose"]["x"], s[0]["pose"]["y"]] for s in fk.json()["batch"]])
    assert np.allclose(x, [[p["x"], p["y"]] for p in a["pose"][::25]])
    # string-pulled; smooth=false returns the lattice staircase
    raw = _plan(client, "5r", planner="astar", smooth=False, **body).json()
    assert raw["feasible"] and raw["length"] == pytest.approx(raw["raw_length"]) == pytest.approx(
        a["raw_length"]
    )
    assert a["length"] < a["raw_length"] - 0.1 and n["raw_length"] == pytest.approx(n["length"])


def test_5r_no_path_says_why(client):
    body = {"start": {"joints": START, "assembly_mode": 0}, "goal": {"joints": GOAL, "assembly_mode": 1}}
    r = _plan(client, "5r", **body).json()
    assert not r["feasible"] and r["joints"] == [] and "another assembly mode" in r["reason"]
    r = _plan(client, "5r", start={"joints": START}, goal={"pose": {"x": 9.0, "y": 0.0}}).json()
    assert "outside the workspace" in r["reason"]


def test_3rpr_nonsingular_mode_change(client):
    geo = {"c2": 1.0, "c3": 0.4, "d3": 0.8, "l2": 0.7, "l3": 0.6, "beta": 0.9}
    q0 = {"rho1": 0.4, "rho2": 1.32524712, "rho3": 1.46391035}
    body = {
        "geometry": geo,
        "start": {"joints": q0, "assembly_mode": 3},
        "goal": {"joints": q0, "assembly_mode": 2},
        "allow_mode_change": "nonsingular",
    }
    r = _plan(client, "3rpr", **body)
    assert r.status_code == 200, r.text
    j = r.json()
    assert j["feasible"] and j["mode_changed"] and j["fixed"] == "rho1"
    assert len(j["cusps"]) == 1 and j["cusps"][0]["rho2"] == pytest.approx(1.37287783, abs=1e-6)
    assert all(p["rho1"] == 0.4 for p in j["joints"])


def test_robots_without_planning_are_404(client):
    r = _plan(client, "2rpr-pr", start={"joints": {"l1": 1, "l2": 1}}, goal={"joints": {"l1": 1, "l2": 1.1}})
    assert r.status_code == 404 and "planning" in r.json()["detail"]


@pytest.mark.parametrize(
    ("change", "loc"),
    [
        ({"grid": 100000}, ["body", "grid"]),
        ({"grid": 2}, ["body", "grid"]),
        ({"planner": "rrt"}, ["body", "planner"]),
        ({"clearance": 5}, ["body", "clearance"]),
        ({"allow_mode_change": "nonsingular"}, ["body", "allow_mode_change"]),
        ({"fixed": "theta1"}, ["body", "fixed"]),
        ({"start": {"joints": {"theta1": 0.1}}}, ["body", "start", "joints", "theta2"]),
        ({"start": {"joints": START, "pose": {"x": 0, "y": 1}}}, ["body", "start"]),
        ({"goal": {"pose": {"x": 0.5}}}, ["body", "goal", "pose", "y"]),
        ({"goal": {"joints": GOAL, "assembly_mode": 7}}, ["body", "goal", "assembly_mode"]),
        ({"goal": {"joints": {"theta1": [0.1, 0.2], "theta2": [0.1, 0.2]}}}, ["body", "goal", "joints"]),
        ({"bogus": 1}, ["body", "bogus"]),
    ],
)
def test_bad_input_is_422_naming_the_field(client, change, loc):
    body = {"start": {"joints": START}, "goal": {"joints": GOAL}, **change}
    r = _plan(client, "5r", **body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc
