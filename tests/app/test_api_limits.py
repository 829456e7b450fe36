"""Bounded requests and jobs: body limit (413), queue caps (429 + Retry-After), results
under a memory budget (spilled to npz and read back), released futures, a dead worker
reported, and the Stewart FK batch cap."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.jobs import JobManager, QueueFull, plan_workspace, run_plan
from app.results import ResultStore, result_nbytes
from app.settings import Settings

API = "/api/v1"
BOX = {"min": [-3.2, -2.2], "max": [3.2, 2.2], "cells": [24, 20]}
UNIFORM = {"method": "uniform", "box": BOX, "points": 2000, "seed": 0}


# ----------------------------------------------------------------------------- 413


@pytest.fixture()
def small_body_api() -> TestClient:
    return TestClient(create_app(Settings(max_body_bytes=2000)), raise_server_exceptions=False)


def test_body_over_the_limit_is_413(small_body_api: TestClient) -> None:
    fk = {"joints": {"l1": [1.0] * 400, "l2": [1.2] * 400}}  # ~4 kB of JSON
    r = small_body_api.post(f"{API}/robots/2rpr-pr/fk", json=fk)
    assert r.status_code == 413, r.text[:300]
    assert r.json()["detail"][0]["loc"] == ["body"] and "2000 bytes" in r.json()["detail"][0]["msg"]
    ok = small_body_api.post(
        f"{API}/robots/2rpr-pr/fk", json={"joints": {"l1": [1.0] * 50, "l2": [1.2] * 50}}
    )
    assert ok.status_code == 200 and len(ok.json()["batch"]) == 50


def test_chunked_body_over_the_limit_is_413(small_body_api: TestClient) -> None:
    """Without a Content-Length the limit counts the chunks as they arrive."""

    def chunks() -> Iterator[bytes]:
        yield b'{"joints": {"l1": ['
        for _ in range(400):
            yield b"1.0, "
        yield b'1.0], "l2": 1.2}}'

    r = small_body_api.post(
        f"{API}/robots/2rpr-pr/fk", content=chunks(), headers={"content-type": "application/json"}
    )
    assert r.status_code == 413, r.text[:300]


# ----------------------------------------------------------------------------- Stewart FK cap


def test_stewart_fk_batch_is_capped() -> None:
    api = TestClient(create_app(Settings()))
    cap = robots.get("stewart").max_fk_batch  # about 20 ms of homotopy per row
    assert cap == 128
    q = {f"rho{i}": [1.0] * (cap + 1) for i in range(1, 7)}
    r = api.post(f"{API}/robots/stewart/fk", json={"joints": q})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "joints"], r.text
    assert f"at most {cap} rows" in r.json()["detail"][0]["msg"]


# ----------------------------------------------------------------------------- 429


class _Future:
    """Stands in for a distributed.Future that stays pending until ``finish``."""

    def __init__(self) -> None:
        self.status = "pending"
        self.released = False

    def done(self) -> bool:
        return self.status != "pending"

    def release(self) -> None:
        self.released = True

    def cancel(self) -> None:
        self.status = "cancelled"


class _Client:
    def __init__(self) -> None:
        self.futures: list[_Future] = []

    def submit(self, *args: Any, **kwargs: Any) -> _Future:
        self.futures.append(_Future())
        return self.futures[-1]

    def get_metadata(self, key: Any, default: Any = None) -> Any:
        return default

    def set_metadata(self, key: Any, value: Any) -> None:
        return None

    def close(self) -> None:
        return None


@pytest.fixture()
def capped() -> Iterator[tuple[TestClient, JobManager]]:
    manager = JobManager(max_per_client=2, max_total=3)
    manager.client = _Client()  # never starts a cluster: the caps are checked before Dask
    app = create_app(Settings())
    app.state.jobs = manager
    with TestClient(app) as c:
        yield c, manager


def test_queue_caps_per_client_and_in_total(capped: tuple[TestClient, JobManager]) -> None:
    api, manager = capped
    for _ in range(2):
        assert api.post(f"{API}/robots/2rpr-pr/workspace", json=UNIFORM).status_code == 202
    r = api.post(f"{API}/robots/2rpr-pr/workspace", json=UNIFORM)
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1, r.text
    assert "per client" in r.json()["detail"]
    # another client still has room until the total cap
    manager.submit(plan_workspace("2rpr-pr", UNIFORM), owner="10.0.0.2")
    with pytest.raises(QueueFull, match="at most 3"):
        manager.submit(plan_workspace("2rpr-pr", UNIFORM), owner="10.0.0.3")
    # a sweep counts one job per value, refused as a whole
    sweep = {**UNIFORM, "parameter": "l_max", "values": [2.0, 2.1]}
    assert api.post(f"{API}/robots/2rpr-pr/workspace-sweep", json=sweep).status_code == 429
    # a job that ends frees its slot
    manager.client.futures[0].status = "cancelled"
    assert api.post(f"{API}/robots/2rpr-pr/workspace", json=UNIFORM).status_code == 202


# ----------------------------------------------------------------------------- memory budget


def _result(seed: int) -> Any:
    return run_plan(plan_workspace("2rpr-pr", {**UNIFORM, "seed": seed}))


def test_results_over_the_budget_spill_to_npz_and_read_back(tmp_path: Path) -> None:
    results = [_result(s) for s in range(3)]
    size = result_nbytes(results[0])
    assert size > 0
    store = ResultStore(int(2.5 * size), tmp_path)
    for i, r in enumerate(results):
        store.put(f"job{i}", r)
    assert [store.where(f"job{i}") for i in range(3)] == ["disk", "memory", "memory"]
    assert store.memory_bytes <= 2.5 * size
    assert (tmp_path / "job0.npz").is_file()
    back = store.get("job0")
    assert back is not None
    np.testing.assert_array_equal(back.points, results[0].points)
    np.testing.assert_array_equal(back.counts, results[0].counts)
    assert (back.samples, back.generated, back.method, back.status) == (
        results[0].samples,
        results[0].generated,
        results[0].method,
        results[0].status,
    )
    assert back.boundary_cells == results[0].boundary_cells
    store.drop("job0")
    assert store.where("job0") is None and not (tmp_path / "job0.npz").exists()
    store.close()


# ----------------------------------------------------------------------------- real cluster


@pytest.fixture(scope="module")
def cluster() -> Iterator[JobManager]:
    manager = JobManager(n_workers=1, processes=True, results_budget_bytes=1)
    manager.start()
    try:
        yield manager
    finally:
        manager.close()


def test_finished_job_releases_its_future_and_spills(cluster: JobManager) -> None:
    job = cluster.submit_workspace("2rpr-pr", UNIFORM)
    s = cluster.wait(job, timeout=120)
    assert s["status"] == "done", s
    # budget of 1 byte: the result went to disk at once, and is still served from there
    assert s["result"]["stored"] == "disk"
    result, _ = cluster.result(job)
    assert result.points.shape[0] == s["result"]["points"] > 1000
    end = time.monotonic() + 10  # the client drops its reference on its own event loop
    while cluster.client.refcount.get(f"parolab-{job}", 0) and time.monotonic() < end:
        time.sleep(0.05)
    assert cluster.client.refcount.get(f"parolab-{job}", 0) == 0  # the future is released
    assert "attempts" not in s


def test_a_job_whose_worker_died_is_restarted_once_visibly(cluster: JobManager) -> None:
    job = cluster.submit_workspace(
        "2rpr-pr", {**UNIFORM, "points": None, "time_budget_s": 120, "method": "uniform"}
    )
    end = time.monotonic() + 60
    while cluster.status(job)["status"] != "running" and time.monotonic() < end:
        time.sleep(0.1)
    assert cluster.status(job)["status"] == "running"
    for pid in cluster.client.run(os.getpid).values():  # kill the worker; its nanny starts a new one
        os.kill(pid, signal.SIGKILL)
    end = time.monotonic() + 60
    attempts = 1
    while time.monotonic() < end:
        attempts = cluster.client.get_metadata(["parolab", job, "attempts"], default=1)
        if attempts >= 2:
            break
        time.sleep(0.2)
    assert attempts == 2
    s = cluster.cancel(job)
    s = cluster.wait(job, timeout=60)
    assert s["status"] == "cancelled", s
    assert s["attempts"] == 2 and "worker running this job died" in s["note"]


# ----------------------------------------------------------------------------- inline vs pool


def test_offload_runs_cheap_calls_inline_and_long_ones_in_the_pool() -> None:
    import asyncio
    import concurrent.futures
    import threading

    from app.api.offload import Offload, batch_rows

    off = Offload(inline_s=0.005)

    def cheap() -> int:
        return threading.get_ident()

    def busy(seconds: float) -> int:
        end = time.thread_time() + seconds
        while time.thread_time() < end:
            pass
        return threading.get_ident()

    async def scenario() -> list[bool]:
        main = threading.get_ident()  # the event loop's thread: "inline" means here
        first = await off.run("cheap", 1, cheap)  # unknown cost: the pool
        second = await off.run("cheap", 1, cheap)  # measured cheap: inline
        big = await off.run("cheap", 10**9, cheap)  # cheap per row, but a huge batch: the pool
        await off.run("busy", 1, busy, 0.02)
        slow = await off.run("busy", 1, busy, 0.02)  # measured 20 ms > 5 ms: the pool
        return [first == main, second == main, big == main, slow == main]

    # in a thread of its own: the session's Playwright (sync API) may own this thread's loop
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        assert pool.submit(asyncio.run, scenario()).result() == [False, True, False, False]
    assert batch_rows({"l1": [1, 2, 3], "l2": [1, 2, 3]}) == 3
    assert batch_rows({"l1": 1.0, "l2": 2.0}) == 1
    assert batch_rows("junk") == 1
