"""A simulation longer than the synchronous bound runs as a job on a real (in-process) Dask
cluster: 202, then ``GET /jobs/{job}`` gives the time series and ``/points`` its CSV."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.jobs import JobManager
from app.settings import Settings


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    m = JobManager(n_workers=1, processes=False, data_dir=str(tmp_path_factory.mktemp("r")))
    m.start()
    app = create_app(Settings())
    app.state.jobs = m
    try:
        yield TestClient(app, base_url="http://127.0.0.1")
    finally:
        m.close()


def test_a_long_simulation_is_a_job(api: TestClient) -> None:
    body = {
        "start": {"joints": {"theta1": 0.0, "theta2": math.pi}, "assembly_mode": 0},
        "references": [{"t": 0.0, "joints": {"theta1": 2.0, "theta2": 2.0 - math.pi}}],
        "gains": {"kp": 20.0, "kd": 5.0},
        "inertia": {"b": 0.1, "b_passive": 0.02},
        "duration": 25.0,
        "samples": 500,
    }
    r = api.post("/api/v1/robots/5r/simulate", json=body)
    assert r.status_code == 202, r.text
    job = r.json()["job"]
    end = time.monotonic() + 120
    while (s := api.get(f"/api/v1/jobs/{job}").json())["status"] not in ("done", "failed", "cancelled"):
        assert time.monotonic() < end, s
        time.sleep(0.2)
    assert s["status"] == "done", s
    res = s["result"]
    assert res["steps"] == 25000 and len(res["t"]) == 501 and res["t"][-1] == pytest.approx(25.0)
    assert len(res["mode_changes"]) >= 6  # fig. 4.14c: repeated reflections
    assert abs(res["det_j"][-1]) < 1e-3
    csv = api.get(f"/api/v1/jobs/{job}/points", params={"format": "csv"})
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    rows = np.loadtxt(csv.text.splitlines()[1:], delimiter=",")
    assert rows.shape == (501, 9) and np.allclose(rows[:, 0], res["t"])
