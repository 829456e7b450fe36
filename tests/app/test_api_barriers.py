"""Interior-barrier jobs over REST (thesis ch. 7) on a real dask LocalCluster of two worker
processes: 202, progress, result, exports, cancel with a partial result, 422 naming the field."""

from __future__ import annotations

import io
import time
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.jobs import JobManager
from app.settings import Settings

RRR = {"grid": {"min": [0.15, -0.05], "max": [0.35, 0.15], "counts": [16, 6]}, "n_s": 60}


@pytest.fixture(scope="module")
def api() -> Iterator[TestClient]:
    manager = JobManager(n_workers=2, processes=True)
    manager.start()
    app = create_app(Settings())
    app.state.jobs = manager
    try:
        with TestClient(app) as c:
            yield c
    finally:
        manager.close()


def _wait(api: TestClient, job: str, timeout: float = 120.0) -> dict:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        s = api.get(f"/api/v1/jobs/{job}").json()
        if s["status"] in ("done", "failed", "cancelled"):
            return s
        time.sleep(0.2)
    raise AssertionError(f"job {job} still {s['status']} after {timeout} s")


@pytest.mark.timeout(300)  # the module's cluster starts in this test (`make warm` built its kernels)
def test_3rrr_barrier_job_lifecycle(api: TestClient) -> None:
    r = api.post("/api/v1/robots/3rrr/barriers", json=RRR)
    assert r.status_code == 202, r.text
    job = r.json()["job"]
    s = _wait(api, job)
    assert s["status"] == "done", s
    res = s["result"]
    assert res["complete"] and res["stopped"] == "complete" and res["axes"] == ["x", "y"]
    manifolds = np.array(res["manifolds"])
    assert manifolds.shape == (16, 6) and manifolds.min() >= 2
    assert len(res["barriers"]["point"]) == res["interior_points"] + res["boundary_points"]
    z = np.load(io.BytesIO(api.get(f"/api/v1/jobs/{job}/points?format=npz").content))
    assert np.array_equal(z["manifolds"], manifolds)
    csv = api.get(f"/api/v1/jobs/{job}/points?format=csv")
    assert csv.status_code == 200 and csv.text.splitlines()[0] == "x,y,dx,dy,interior"
    assert 'filename="barriers-3rrr-' in csv.headers["content-disposition"]
    bad = api.get(f"/api/v1/jobs/{job}/points?format=ply")
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][-1] == "format"


@pytest.mark.timeout(300)
def test_cancel_keeps_the_strips_done(api: TestClient) -> None:
    body = {**RRR, "grid": {"min": [0.05, -0.15], "max": [0.45, 0.35], "counts": [128, 80]}, "n_s": 200}
    job = api.post("/api/v1/robots/3rrr/barriers", json=body).json()["job"]
    end = time.monotonic() + 120
    while api.get(f"/api/v1/jobs/{job}").json()["progress"] <= 0.0 and time.monotonic() < end:
        time.sleep(0.2)
    api.delete(f"/api/v1/jobs/{job}")
    s = _wait(api, job)
    assert s["status"] == "cancelled", s
    res = s.get("result")
    assert res is not None and not res["complete"] and 0 < res["rows_done"] < 128


@pytest.mark.timeout(200)
def test_stewart_2d_manifold_job(api: TestClient) -> None:
    """7.3.2 as a job: beta passive (r = 2), the workspace of a small grid of the thesis box."""
    body = {"grid": {"min": [-0.46, 0.28], "max": [0.38, 0.83], "counts": [6, 5]}, "r": 2, "n_s": 24}
    r = api.post("/api/v1/robots/stewart/barriers", json=body)
    assert r.status_code == 202, r.text
    s = _wait(api, r.json()["job"])
    assert s["status"] == "done", s
    res = s["result"]
    manifolds = np.array(res["manifolds"])
    assert res["r"] == 2 and res["complete"] and manifolds.shape == (6, 5)
    assert 0 < res["workspace_nodes"] < 30 and res["boundary_points"] > 0


@pytest.mark.parametrize(
    ("kind", "body", "field"),
    [
        ("3rrr", {"grid": {"min": [0, 0], "max": [1, 1], "counts": [401, 5]}}, "grid.counts[0]"),
        ("3rrr", {"grid": {"min": [0, 0], "max": [1, 1], "counts": [5, 1]}}, "grid.counts[1]"),
        ("stewart", {**RRR, "fixed": {"gamma": 0.1}}, "fixed.gamma"),
        ("stewart", {**RRR, "r": 2, "fixed": {"beta": 0.1}}, "fixed.beta"),
        ("3rrr", {**RRR, "r": 2}, "r"),
        ("stewart", {**RRR, "r": 3}, "r"),
        ("3rrr", {**RRR, "n_s": "many"}, "n_s"),
        ("hyrecro", {**RRR, "orientation": "upside-down"}, "orientation"),
        ("5r", RRR, "kind"),
    ],
)
def test_bad_requests_are_422_naming_the_field(api: TestClient, kind: str, body: dict, field: str) -> None:
    r = api.post(f"/api/v1/robots/{kind}/barriers", json=body)
    assert r.status_code == 422, r.text
    loc = r.json()["detail"][0]["loc"]
    assert loc[0] == "body" and ".".join(str(x) for x in loc[1:]).replace(".[", "[").startswith(
        field.split("[")[0]
    ), loc
