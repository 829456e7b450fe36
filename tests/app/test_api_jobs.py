"""Workspace jobs over REST on a real dask LocalCluster of two worker processes."""

from __future__ import annotations

import io
import time
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.jobs import (
    JobManager,
    WorkspacePlan,
    plan_workspace,
    suggest_box,
    suggest_sweep_box,
    sweep_range,
    sweep_values,
)
from app.settings import Settings
from kinematics import FieldError

BOX = {"min": [-3.2, -2.2], "max": [3.2, 2.2], "cells": [48, 40]}
GG = {"method": "gg", "box": BOX, "gg": {"seeds": 300, "Nc": 4}, "seed": 1}


@pytest.fixture(scope="module")
def jobs() -> Iterator[JobManager]:
    manager = JobManager(n_workers=2, processes=True)
    manager.start()
    try:
        yield manager
    finally:
        manager.close()


@pytest.fixture(scope="module")
def api(jobs: JobManager) -> Iterator[TestClient]:
    app = create_app(Settings())
    app.state.jobs = jobs
    with TestClient(app) as c:
        yield c


def _wait(api: TestClient, job: str, timeout: float = 60.0) -> tuple[dict, list[float]]:
    seen: list[float] = []
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        s = api.get(f"/api/v1/jobs/{job}").json()
        seen.append(s["progress"])
        if s["status"] in ("done", "failed", "cancelled"):
            return s, seen
        time.sleep(0.1)
    raise AssertionError(f"job {job} still {s['status']} after {timeout} s")


def test_cluster_has_two_workers(jobs: JobManager) -> None:
    assert len(jobs.client.scheduler_info()["workers"]) == 2


def test_gg_job_runs_and_exports(api: TestClient) -> None:
    r = api.post("/api/v1/robots/2rpr-pr/workspace", json=GG)
    assert r.status_code == 202
    job = r.json()["job"]
    s, seen = _wait(api, job)
    assert s["status"] == "done" and s["progress"] == 1.0
    res = s["result"]
    assert res["points"] > 1000 and res["axes"] == ["phi", "y"]
    assert 0 < res["boundary_cells"] < res["cells_reached"] <= 48 * 40
    assert seen == sorted(seen)
    # csv: header then one row per point, joints reproduce the points through the FK
    csv = api.get(f"/api/v1/jobs/{job}/points", params={"format": "csv"})
    assert csv.status_code == 200 and "attachment" in csv.headers["content-disposition"]
    lines = csv.text.splitlines()
    assert lines[0] == "phi,y,l1,l2"
    data = np.loadtxt(io.StringIO(csv.text), delimiter=",", skiprows=1)
    assert data.shape == (res["points"], 4)
    assert np.all((data[:, 2:] >= 0.05 - 1e-9) & (data[:, 2:] <= 2.0 + 1e-9))
    fk = api.post(
        "/api/v1/robots/2rpr-pr/ik",
        json={"pose": {"phi": data[:50, 0].tolist(), "y": data[:50, 1].tolist()}},
    ).json()
    l1 = [b[0]["joints"]["l1"] for b in fk["batch"]]
    np.testing.assert_allclose(l1, data[:50, 2], rtol=1e-6)
    # npz: the same points, the counts grid and the boundary mask
    npz = np.load(io.BytesIO(api.get(f"/api/v1/jobs/{job}/points?format=npz").content))
    np.testing.assert_allclose(npz["points"], data[:, :2], rtol=1e-8, atol=1e-8)
    assert npz["counts"].shape == (48, 40) and int(npz["boundary"].sum()) == res["boundary_cells"]
    assert list(npz["joint_names"]) == ["l1", "l2"]
    # ply of the boundary cells: a vertex per boundary cell
    ply = api.get(f"/api/v1/jobs/{job}/points?format=ply&subset=boundary").content
    head, body = ply.split(b"end_header\n", 1)
    assert b"format binary_little_endian 1.0" in head
    assert f"element vertex {res['boundary_cells']}".encode() in head
    verts = np.frombuffer(body, "<f4").reshape(-1, 3)
    assert verts.shape == (res["boundary_cells"], 3) and np.all(verts[:, 2] == 0)
    bad = api.get(f"/api/v1/jobs/{job}/points?format=xyz")
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][-1] == "format"


def test_classical_job_progress_increases_and_cancel_stops_it(api: TestClient) -> None:
    body = {"method": "beta", "beta": 0.5, "box": BOX, "time_budget_s": 120}
    job = api.post("/api/v1/robots/2rpr-pr/workspace", json=body).json()["job"]
    seen = []
    end = time.monotonic() + 30
    while time.monotonic() < end:
        s = api.get(f"/api/v1/jobs/{job}").json()
        if s["status"] == "running":
            seen.append(s["progress"])
        if len(set(seen)) >= 3:
            break
        time.sleep(0.2)
    assert len(set(seen)) >= 3 and seen == sorted(seen) and 0 < seen[-1] < 0.5
    pending = api.get(f"/api/v1/jobs/{job}/points")
    assert pending.status_code == 409
    t0 = time.monotonic()
    assert api.delete(f"/api/v1/jobs/{job}").status_code == 200
    s, _ = _wait(api, job, timeout=10)
    assert s["status"] == "cancelled" and time.monotonic() - t0 < 5
    assert s["result"]["stopped"] == "cancelled" and s["result"]["seconds"] < 60
    assert s["result"]["cells_reached"] > 0
    part = api.get(f"/api/v1/jobs/{job}/points?format=npz")  # the partial workspace
    assert np.load(io.BytesIO(part.content))["points"].shape[0] == s["result"]["points"]


def test_sweep_fans_out_and_workspace_grows_with_stroke(api: TestClient) -> None:
    body = {"method": "uniform", "box": BOX, "points": 20_000, "parameter": "l_max", "values": [1.2, 2.0]}
    r = api.post("/api/v1/robots/2rpr-pr/workspace-sweep", json=body)
    assert r.status_code == 202
    sweep, kids = r.json()["job"], r.json()["jobs"]
    assert len(kids) == 2
    s, _ = _wait(api, sweep)
    assert s["status"] == "done" and s["result"]["values"] == [1.2, 2.0]
    small, large = s["result"]["results"]
    assert large["cells_reached"] > 1.2 * small["cells_reached"]
    assert api.get(f"/api/v1/jobs/{kids[0]}").json()["result"] == small
    assert api.get(f"/api/v1/jobs/{sweep}/points").status_code == 409


def test_failing_job_is_reported_and_the_server_keeps_working(api: TestClient, jobs: JobManager) -> None:
    plan = plan_workspace("2rpr-pr", GG)
    broken = WorkspacePlan(**{**plan.__dict__, "kind": "no-such-robot"})
    job = jobs.submit(broken)
    s = jobs.wait(job, timeout=30)
    assert s["status"] == "failed" and "no-such-robot" in s["error"]
    assert api.get(f"/api/v1/jobs/{job}").json()["status"] == "failed"
    assert api.get(f"/api/v1/jobs/{job}/points").status_code == 409
    ok = api.post("/api/v1/robots/2rpr-pr/workspace", json={**GG, "gg": {"seeds": 50, "Nc": 2}})
    assert _wait(api, ok.json()["job"])[0]["status"] == "done"


def test_unknown_job_and_robot(api: TestClient) -> None:
    assert api.get("/api/v1/jobs/nope").status_code == 404
    assert api.get("/api/v1/jobs/nope/points").status_code == 404
    assert api.delete("/api/v1/jobs/nope").status_code == 404
    assert api.post("/api/v1/robots/nope/workspace", json=GG).status_code == 404


@pytest.mark.parametrize(
    ("patch", "loc"),
    [
        ({"box": {"min": [0], "max": [1], "cells": [3]}}, ["box", "min"]),
        ({"box": {**BOX, "cells": [48, 0]}}, ["box", "cells"]),
        ({"box": {**BOX, "max": [3.2, -3.0]}}, ["box", "max"]),
        ({"box": {**BOX, "cells": [3000, 3000]}}, ["box", "cells"]),
        ({"method": "grid"}, ["method"]),
        ({"method": "beta", "beta": 0, "gg": None}, ["beta"]),
        ({"method": "beta", "beta": 1.5, "gg": None}, ["beta"]),
        ({"beta": 0.3}, ["beta"]),
        ({"gg": {"omega": 1.0}}, ["gg", "omega"]),
        ({"gg": {"Nc": 0}}, ["gg", "Nc"]),
        ({"gg": {"seeds": 10, "bogus": 1}}, ["gg", "bogus"]),
        ({"time_budget_s": -1}, ["time_budget_s"]),
        ({"points": 0}, ["points"]),
        ({"geometry": {"zz": 1}}, ["geometry", "zz"]),
        ({"geometry": {"b1": -1}}, ["geometry", "b1"]),
        ({"orientation": {"phi": 0.1}}, ["orientation"]),
        ({"type": "constant-orientation", "orientation": {}}, ["type"]),
        ({"colour": "red"}, ["colour"]),
        ({"seed": -3}, ["seed"]),
    ],
)
def test_bad_input_is_422_naming_the_field(api: TestClient, patch: dict, loc: list[str]) -> None:
    body = {**GG, **patch}
    body = {k: v for k, v in body.items() if v is not None}
    r = api.post("/api/v1/robots/2rpr-pr/workspace", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][-len(loc) :] == loc, r.json()


def test_bad_sweep_input(api: TestClient) -> None:
    base = {"method": "uniform", "box": BOX, "points": 1000}
    r = api.post("/api/v1/robots/2rpr-pr/workspace-sweep", json={**base, "parameter": "zz", "values": [1]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "parameter"
    r = api.post(
        "/api/v1/robots/2rpr-pr/workspace-sweep", json={**base, "parameter": "l_max", "values": [1.0, -1.0]}
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-2:] == ["values", "1"]
    r = api.post("/api/v1/robots/2rpr-pr/workspace-sweep", json={**base, "parameter": "l_max", "values": []})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "values"


def test_sweep_helpers_of_the_lab() -> None:
    """The lab's range -> values, default range and shared box (no maths in the GUI)."""
    assert sweep_values(1.5, 2.5, 3) == [1.5, 2.0, 2.5]
    for args, field in (
        ((2.0, 1.0, 3), "to"),
        ((1.0, 1.0, 3), "to"),
        ((1.0, 2.0, 1), "count"),
        ((1.0, 2.0, 2.5), "count"),
    ):
        with pytest.raises(FieldError) as err:
            sweep_values(*args)
        assert err.value.field == field
    with pytest.raises(FieldError):
        sweep_values(1.0, 2.0, 9, max_count=8)
    for kind, robot in robots.REGISTRY.items():  # around the value, both ends valid designs
        g = robot.default_geometry
        for name in robots.scalar_fields(g):
            lo, hi = sweep_range(kind, None, name)
            assert lo < getattr(g, name) < hi, (kind, name)
            for end in (lo, hi):
                robot.geometry({name: end})  # raises FieldError if invalid
    assert sweep_range("2rpr-pr", None, "l_max") == (1.6, 2.4)
    body = {"type": "reachable"}
    box = suggest_sweep_box("2rpr-pr", body, "l_max", [1.2, 2.0])
    big = suggest_box("2rpr-pr", {"geometry": {"l_max": 2.0}})
    assert box["min"][1] <= big["min"][1] and box["max"][1] >= big["max"][1]
    with pytest.raises(FieldError) as err:
        suggest_sweep_box("2rpr-pr", body, "l_max", [1.0, -1.0])
    assert err.value.field == "values.1" and "l_max = -1" in err.value.message


def test_existing_scheduler_runs_the_same_jobs(jobs: JobManager) -> None:
    """``--dask-scheduler tls://host:port`` connects to a running cluster instead."""
    from app.__main__ import build_settings, parse_args

    address = jobs.client.scheduler.address
    settings = build_settings(parse_args(["--dask-scheduler", address]))
    assert settings.dask_scheduler == address
    remote = JobManager(settings.dask_scheduler, security=jobs.security)  # the cluster's TLS
    try:
        job = remote.submit_workspace("2rpr-pr", {**GG, "gg": {"seeds": 50, "Nc": 2}})
        s = remote.wait(job, timeout=30)
        assert s["status"] == "done" and s["result"]["cells_reached"] > 100
        assert remote._cluster is None  # no LocalCluster of its own
    finally:
        remote.close()
    assert len(jobs.client.scheduler_info()["workers"]) == 2  # the cluster survived
