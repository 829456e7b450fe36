"""REST API of the 3UPS-PU (Tricept module): listed, FK with 28 solutions closing the legs,
IK-FK round trip, the special-singularities verb (multiplicity 8), 422 naming the field,
and workspace jobs by sampling (MC) and by the GG method through the generic engine, in
pose coordinates (the joint-sampling default runs in tests/robots/test_workspace_problems)."""

from __future__ import annotations

import io
from collections.abc import Iterator

import numpy as np
import pytest
from conftest import jobs_client, run_job
from fastapi.testclient import TestClient

from kinematics import tricept as K

API = "/api/v1/robots/3ups-pu"
POSE = ("z", "alpha", "beta")


@pytest.fixture(scope="module")
def api() -> Iterator[TestClient]:
    yield from jobs_client()


def _geometry(api: TestClient) -> K.Geometry:
    g = next(x for x in api.get("/api/v1/robots").json() if x["kind"] == "3ups-pu")["geometry"]
    A = np.array([[g["a1x"], g["a1y"]], [g["a2x"], g["a2y"]], [g["a3x"], g["a3y"]]])
    B = np.array([[g["b1x"], g["b1y"]], [g["b2x"], g["b2y"]], [g["b3x"], g["b3y"]]])
    return A, B


def test_listed_with_joints_pose_and_presets(api):
    kinds = {x["kind"]: x for x in api.get("/api/v1/robots").json()}
    t = kinds["3ups-pu"]
    assert [j["name"] for j in t["joints"]] == ["l1", "l2", "l3"]
    assert t["pose"] == list(POSE)
    assert set(t["presets"]) == {"generic", "symmetric"}


def test_fk_ik_round_trip(api):
    g = _geometry(api)
    joints = {"l1": 1.41, "l2": 1.27, "l3": 1.37}
    r = api.post(f"{API}/fk", json={"joints": joints})
    assert r.status_code == 200, r.text
    sols = r.json()["solutions"]
    assert len(sols) == K.GENERIC_COUNT
    q = np.array(list(joints.values()))
    pose = np.array([[complex(s["pose"][k], s["imag"][k]) for k in POSE] for s in sols])
    assert K.relative_residuals(g, q, pose).max() < 1e-9
    real = [s for s in sols if s["real"]]
    assert len(real) >= 2 and len(real) % 2 == 0
    for s in real:
        back = api.post(f"{API}/ik", json={"pose": s["pose"]}).json()["solutions"]
        assert np.allclose([back[0]["joints"][k] for k in joints], q, atol=1e-9)


def test_special_singularities_verb(api):
    r = api.post(f"{API}/special-singularities", json={})
    assert r.status_code == 200, r.text
    points = r.json()["points"]
    assert [p["name"] for p in points] == ["λ00", "λπ0", "λ0π", "λππ"]
    assert all(p["multiplicity"] == 8 and p["pose"]["z"] == 0.0 for p in points)
    fk = api.post(f"{API}/fk", json={"joints": points[3]["joints"]}).json()["solutions"]
    assert max(s["multiplicity"] for s in fk) == 8
    bad = api.post(f"{API}/special-singularities", json={"samples": 3})
    assert bad.status_code == 422 and "samples" in bad.text


def test_bad_design_is_422_naming_the_field(api):
    geo = {"a1x": 0.0, "a1y": 0.0, "a2x": 1.0, "a2y": 0.0, "a3x": 2.0, "a3y": 0.0}
    r = api.post(f"{API}/fk", json={"geometry": geo, "joints": {"l1": 1, "l2": 1, "l3": 1}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "geometry"]


def _run(api: TestClient, body: dict, timeout: float = 120.0) -> tuple[dict, dict]:
    result, job = run_job(api, f"{API}/workspace", body, timeout)
    data = api.get(f"/api/v1/jobs/{job}/points", params={"format": "npz"})
    return result, dict(np.load(io.BytesIO(data.content)))


@pytest.mark.parametrize(
    "method",
    [
        {"method": "uniform", "points": 4000, "coordinates": "pose"},
        {"method": "gg", "gg": {"seeds": 200, "seed_beta": 0.1, "Nc": 2, "nf_max": 3}, "coordinates": "pose"},
    ],
    ids=["mc", "gg"],
)
def test_workspace_jobs_reach_poses_in_the_limits(api, method):
    g = _geometry(api)
    box = {"min": [-2.5, -np.pi, -np.pi], "max": [2.5, np.pi, np.pi], "cells": [10, 8, 8]}
    res, data = _run(api, {"box": box, "seed": 4, "time_budget_s": 30, **method})
    assert res["axes"] == list(POSE) and res["points"] > 20
    pts = data["points"]
    # every point is a pose whose legs (the closed-form IK) are within the limits
    legs = K.inverse(g, pts)
    assert legs.min() >= 0.3 - 1e-9 and legs.max() <= 2.5 + 1e-9
    # and not every sampled pose is reachable: the workspace is a part of the box
    assert res["cells_reached"] < 10 * 8 * 8
