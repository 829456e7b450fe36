"""The app's one lifespan: leaving it stops the hardware links, then the jobs' cluster."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.settings import Settings


class _Recorder:
    def __init__(self, name: str, log: list[str]) -> None:
        self.name, self.log = name, log

    def close(self) -> None:
        self.log.append(self.name)


def test_shutdown_closes_hardware_then_the_swapped_job_manager() -> None:
    app = create_app(Settings())
    log: list[str] = []
    app.state.hardware.close = _Recorder("hardware", log).close
    real_jobs = app.state.jobs
    app.state.jobs = _Recorder("jobs", log)  # swapped after create_app, as the API tests do
    with TestClient(app) as client:
        assert client.get("/api/v1/robots").status_code == 200
        assert log == []  # nothing closes while the app serves
    assert log == ["hardware", "jobs"]
    real_jobs.close()


def test_a_failing_hardware_close_still_closes_the_jobs() -> None:
    app = create_app(Settings())
    log: list[str] = []

    def broken() -> None:
        log.append("hardware")
        raise OSError("port vanished")

    app.state.hardware.close = broken
    app.state.jobs = _Recorder("jobs", log)
    with pytest.raises(OSError, match="port vanished"), TestClient(app):
        pass
    assert log == ["hardware", "jobs"]
