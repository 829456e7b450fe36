"""A second kind of job runs through the unchanged JobManager once its plan type is
registered (the :class:`app.jobs.JobPlan` protocol), and an unregistered plan is refused."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from app.jobs import JOB_KINDS, JobManager, export, register_plan
from kinematics import FieldError


@dataclass(frozen=True)
class _SeriesResult:
    """Partial sums of 1/k^2 (converging to pi^2/6)."""

    sums: np.ndarray
    stopped: str


class _SeriesCodec:
    def nbytes(self, result: _SeriesResult) -> int:
        return int(result.sums.nbytes)

    def save(self, result: _SeriesResult, path: Path) -> None:
        np.savez(path, sums=result.sums, stopped=np.array(result.stopped))

    def load(self, path: Path) -> _SeriesResult:
        with np.load(path) as f:
            return _SeriesResult(f["sums"], str(f["stopped"]))


@register_plan
@dataclass(frozen=True)
class SeriesPlan:
    """A toy job kind: ``terms`` partial sums of the Basel series, cancellable."""

    job_kind: ClassVar[str] = "test-series"
    export_formats: ClassVar[tuple[str, ...]] = ("json",)
    codec: ClassVar[_SeriesCodec] = _SeriesCodec()
    terms: int
    time_budget_s: float = 30.0
    deadline: float | None = None

    def run(self, progress: Any, cancel: Any) -> _SeriesResult:
        k = np.arange(1, self.terms + 1, dtype=float)
        sums = np.cumsum(1.0 / k**2)
        if progress is not None:
            progress(1.0)
        return _SeriesResult(sums, "cancelled" if cancel is not None and cancel() else "done")

    def result_json(self, result: _SeriesResult) -> dict[str, Any]:
        return {"last": float(result.sums[-1]), "stopped": result.stopped}

    def fraction(self, result: _SeriesResult) -> float:
        return len(result.sums) / self.terms

    def export(self, result: _SeriesResult, fmt: str, subset: str) -> tuple[bytes, str]:
        return json.dumps([float(s) for s in result.sums]).encode(), "application/json"


@pytest.fixture(scope="module")
def manager(tmp_path_factory: pytest.TempPathFactory) -> Iterator[JobManager]:
    m = JobManager(
        n_workers=1, processes=False, results_budget_bytes=1, data_dir=str(tmp_path_factory.mktemp("r"))
    )
    m.start()
    try:
        yield m
    finally:
        m.close()


def test_a_registered_kind_runs_through_the_manager(manager: JobManager) -> None:
    assert JOB_KINDS["test-series"] is SeriesPlan
    job = manager.submit(SeriesPlan(terms=2000))
    s = manager.wait(job, timeout=60)
    assert s["status"] == "done", s
    assert s["result"]["last"] == pytest.approx(np.pi**2 / 6, abs=1e-3)
    assert s["result"]["stored"] == "disk"  # a 1-byte budget spills it through the plan's codec
    result, plan = manager.result(job)
    assert isinstance(result, _SeriesResult) and plan == SeriesPlan(terms=2000, deadline=plan.deadline)
    data, media = export(result, plan, "json")
    assert media == "application/json" and json.loads(data)[0] == 1.0 and len(json.loads(data)) == 2000
    with pytest.raises(FieldError) as err:
        export(result, plan, "ply")
    assert err.value.field == "format"


def test_an_unregistered_plan_is_refused(manager: JobManager) -> None:
    @dataclass(frozen=True)
    class Stray:
        time_budget_s: float = 1.0
        deadline: float | None = None

    with pytest.raises(TypeError, match="not a registered job plan"):
        manager.submit(Stray())  # type: ignore[arg-type]


def test_register_plan_checks_the_protocol() -> None:
    @dataclass
    class Mutable:
        time_budget_s: float = 1.0
        deadline: float | None = None

    with pytest.raises(TypeError, match="frozen dataclass"):
        register_plan(Mutable)

    @dataclass(frozen=True)
    class NoRun:
        job_kind: ClassVar[str] = "test-norun"
        export_formats: ClassVar[tuple[str, ...]] = ()
        codec: ClassVar[_SeriesCodec] = _SeriesCodec()
        time_budget_s: float = 1.0
        deadline: float | None = None

    with pytest.raises(TypeError, match="run"):
        register_plan(NoRun)

    @dataclass(frozen=True)
    class Taken(SeriesPlan):
        pass

    with pytest.raises(TypeError, match="already registered"):
        register_plan(Taken)
    assert "test-norun" not in JOB_KINDS
