"""REST API for HyReCRo: fk, ik with decision/branch, psik, feasible-region."""

import json

import numpy as np
import pytest

BASE = "/api/v1/robots/hyrecro"
T_EX1 = [
    [0, 0, -1, -20],
    [float(np.sin(np.pi / 3)), 0.5, 0, 5],
    [0.5, float(-np.sin(np.pi / 3)), 0, 30],
    [0, 0, 0, 1],
]
T_EX2 = [[0, 1, 0, 11], [-1, 0, 0, -11], [0, 0, 1, 0], [0, 0, 0, 1]]
HOME = dict(l1A=22, r1A=22, l2A=22, r2A=22, l1B=22, r1B=22, l2B=22, r2B=22, thetaA=0, thetaB=0)


def test_fk_returns_T_and_intermediate(client):
    r = client.post(f"{BASE}/fk", json={"joints": {**HOME, "thetaA": 0.3}})
    assert r.status_code == 200, r.text
    (sol,) = r.json()["solutions"]
    T = np.array(sol["pose"]["T"])
    assert T.shape == (4, 4) and sol["real"] is True
    assert np.allclose(T[3], [0, 0, 0, 1]) and np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3))
    inter = sol["intermediate"]
    assert list(inter) == ["phi1A", "y1A", "phi2A", "y2A", "phi1B", "y1B", "phi2B", "y2B", "yA", "yB"]
    assert inter["phi1A"] == 0.0 and inter["yA"] == pytest.approx(inter["y1A"] + inter["y2A"] - 16)


def test_fk_batch(client):
    joints = {n: [v, v] for n, v in HOME.items()}
    joints["thetaA"] = [0.0, 0.5]
    r = client.post(f"{BASE}/fk", json={"joints": joints})
    batch = r.json()["batch"]
    assert len(batch) == 2 and batch[0][0]["pose"]["T"][0][3] == pytest.approx(15.6)
    single = client.post(f"{BASE}/fk", json={"joints": {**HOME, "thetaA": 0.5}}).json()
    assert batch[1] == single["solutions"]


def test_psik_example_5_3_1_1(client):
    body = {"fixed_foot": "B", "mu": 27.4, "omega": np.pi / 4, "y1": 22, "y2": 22}
    r = client.post(f"{BASE}/psik", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["feasible"] is True and out["real"] is True
    q = out["joints"]
    assert len(q) == 10
    assert [int(q[n] * 1000) / 1000 for n in ("r1B", "l1B", "r2B", "l2B")] == [20.595, 23.407, 23.656, 20.349]
    # FK of the PSIK joints is the pose it reports
    fk = client.post(f"{BASE}/fk", json={"joints": q}).json()["solutions"][0]
    assert np.allclose(fk["pose"]["T"], out["pose"]["T"], atol=1e-9)


def test_psik_unreachable(client):
    r = client.post(f"{BASE}/psik", json={"fixed_foot": "A", "mu": 90, "omega": 1.5, "y1": 20, "y2": 20})
    out = r.json()
    assert r.status_code == 200 and out["real"] is False and out["feasible"] is False
    assert out["joints"] is None and "reason" in out


def test_ik_example_5_4_6_1_with_decision_and_branch(client):
    body = {
        "pose": {"T": T_EX1},
        "decision": {"phi1B": 0.2, "yB": 27.75075, "y1A": 20.21, "y1B": 21.7925},
        "branch": {"sigma1": -1, "sigma2": -1},
    }
    r = client.post(f"{BASE}/ik", json=body)
    assert r.status_code == 200, r.text
    (sol,) = r.json()["solutions"]
    q = sol["joints"]
    printed = [21.42, 19.00, 21.52, 19.10, 21.00, 22.59, 24.99, 19.01, -2.51, -0.94]
    assert [round(q[n], 2) for n in q] == printed
    assert [round(v, 2) for v in sol["ranges"]["y1A"]] == [20.21, 20.31]
    assert [round(v, 2) for v in sol["ranges"]["y1B"]] == [21.79, 21.80]
    assert sol["within_limits"] is True and sol["real"] is True
    assert sol["collision"] is False and sol["branch"] == {"sigma1": -1, "sigma2": -1}
    assert set(sol["intermediate"]) >= {"phi1A", "yA", "yB"}


def test_ik_example_5_4_6_2_case_2(client):
    body = {
        "pose": {"T": T_EX2},
        "decision": {"phi1B": -0.8, "phi2B": -0.2, "yB": 26, "y1A": 22, "y1B": 22},
    }
    sols = client.post(f"{BASE}/ik", json=body).json()["solutions"]
    assert [s["branch"]["sigma2"] for s in sols] == [-1, 1]
    good = sols[1]
    assert good["within_limits"] is True and sols[0]["within_limits"] is False
    q = good["joints"]
    assert [round(q[n], 2) for n in ("l1A", "r1A", "l2A", "r2A", "l1B", "r1B", "r2B")] == [
        19.22,
        24.84,
        23.63,
        22.11,
        24.90,
        19.17,
        19.21,
    ]
    assert abs(q["thetaA"]) < 1e-12 and abs(q["thetaB"]) < 1e-12


def test_ik_without_decision_round_trips_home(client):
    fk = client.post(f"{BASE}/fk", json={"joints": HOME}).json()["solutions"][0]
    sols = client.post(f"{BASE}/ik", json={"pose": fk["pose"]}).json()["solutions"]
    assert len(sols) == 2  # Case 2 (feet parallel): two branches
    best = min(max(abs(s["joints"][n] - HOME[n]) for n in HOME) for s in sols)
    assert best < 1e-6


def test_feasible_region_branches(client):
    r = client.post(f"{BASE}/feasible-region", json={"pose": {"T": T_EX1}, "samples": 20000, "seed": 0})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["case"] == 1 and out["axes"] == ["phi1B", "yB"]
    sizes = {(b["sigma1"], b["sigma2"]): len(b["points"]) for b in out["branches"]}
    assert sizes[(-1, -1)] > 100 and sizes[(-1, 1)] == sizes[(1, -1)] == sizes[(1, 1)] == 0
    r2 = client.post(f"{BASE}/feasible-region", json={"pose": {"T": T_EX2}, "samples": 20000, "seed": 0})
    out2 = r2.json()
    assert out2["case"] == 2 and out2["axes"] == ["phi1B", "phi2B", "yB"]
    sizes2 = {(b["sigma1"], b["sigma2"]): len(b["points"]) for b in out2["branches"]}
    assert sizes2[(None, 1)] > 10 and sizes2[(None, -1)] == 0
    assert all(len(p) == 3 for p in out2["branches"][1]["points"])
    again = client.post(f"{BASE}/feasible-region", json={"pose": {"T": T_EX2}, "samples": 20000, "seed": 0})
    assert again.json() == out2  # seeded


def test_feasible_region_with_collisions(client):
    T = np.eye(4)
    T[0, 3] = 3.0
    body = {"geometry": {"drho": 7.5}, "pose": {"T": T.tolist()}, "samples": 5000, "seed": 0}
    free = client.post(f"{BASE}/feasible-region", json={**body, "collisions": True}).json()
    raw = client.post(f"{BASE}/feasible-region", json=body).json()
    assert sum(len(b["points"]) for b in raw["branches"]) > 100
    assert sum(len(b["points"]) for b in free["branches"]) == 0


def test_psik_and_module_workspaces(client):
    w = client.post(f"{BASE}/psik-workspace", json={"samples": 2000, "seed": 0}).json()
    assert w["axes"] == ["omega", "mu"] and len(w["points"]) > 100
    m = client.post(f"{BASE}/module-workspace", json={}).json()
    lo, hi = m["phi_range"]
    assert lo == -hi and 0.8 < hi < 0.9 and len(m["outline"]) > 100


@pytest.mark.parametrize(
    ("verb", "body", "field"),
    [
        ("ik", {"pose": {"T": [[1, 0], [0, 1]]}}, "T"),
        ("ik", {"pose": {"T": (2 * np.eye(4)).tolist()}}, "T"),
        ("ik", {"pose": {"T": T_EX1}, "decision": {"phi1B": 0.2, "yB": 27, "y1A": 20}}, "y1B"),
        ("ik", {"pose": {"T": T_EX1}, "branch": {"sigma1": 3, "sigma2": 1}}, "sigma1"),
        ("ik", {"pose": {"T": T_EX2}, "decision": {"phi1B": 0, "yB": 26, "y1A": 22, "y1B": 22}}, "phi2B"),
        ("ik", {"pose": {"T": T_EX1}, "bogus": 1}, "bogus"),
        ("psik", {"fixed_foot": "C", "mu": 1, "omega": 1, "y1": 20, "y2": 20}, "fixed_foot"),
        ("psik", {"mu": 1, "omega": 1, "y1": 20, "y2": 20}, "fixed_foot"),
        ("psik", {"fixed_foot": "A", "mu": 1, "omega": 1, "y1": 20}, "y2"),
        ("feasible-region", {"pose": {"T": T_EX1}, "samples": 10**9}, "samples"),
        ("feasible-region", {"pose": {"T": T_EX1}, "seed": -1}, "seed"),
        ("feasible-region", {"pose": {"T": T_EX1}, "collisions": "yes"}, "collisions"),
        ("feasible-region", {"samples": 10}, "pose"),
        ("fk", {"joints": {**HOME, "l1A": "x"}}, "l1A"),
        ("fk", {"geometry": {"rho0": 5}, "joints": HOME}, "rho0"),
    ],
)
def test_bad_input_is_422_naming_the_field(client, verb, body, field):
    r = client.post(f"{BASE}/{verb}", json=body)
    assert r.status_code == 422, r.text
    locs = [str(x) for d in r.json()["detail"] for x in d["loc"]]
    assert field in locs, locs


def test_nan_in_decision_is_422(client):
    T = json.dumps(T_EX1)
    body = '{"pose": {"T": ' + T + '}, "decision": {"phi1B": NaN, "yB": 27, "y1A": 20, "y1B": 21}}'
    r = client.post(f"{BASE}/ik", content=body, headers={"content-type": "application/json"})
    assert r.status_code == 422 and "phi1B" in r.text


def test_other_robots_reject_hyrecro_ik_fields(client):
    r = client.post("/api/v1/robots/2rpr-pr/ik", json={"pose": {"phi": 0.1, "y": 1.0}, "decision": {}})
    assert r.status_code == 422 and "decision" in r.text
