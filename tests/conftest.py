"""Suite-wide hooks and settings. With ``CI=true`` (set by ``.ci/run``) a skipped test is a
failure: CI installs every tool the tests need, so a skip there means a check silently did
not run. Starlette's TestClient reaches the app as ``Host: testserver``, a name the
trusted-hosts check refuses unless it is configured (as an operator would configure a lab's
host name). Idle OpenMP threads sleep, and the lab lights its scene without the HDRI
(below)."""

from __future__ import annotations

import os

os.environ.setdefault("PAROLAB_TRUSTED_HOSTS", '["testserver"]')
# numba's OpenMP layer: idle threads sleep instead of spinning after each parallel loop. With
# two test processes (pytest-xdist), each with its lab, Dask and Chromium threads, on 2 cores,
# the spinning threads stole the cores: a parallel kernel launched for 5 points took 3.5 ms
# (1.1 ms of CPU) a call at load 9, 0.05 ms with PASSIVE. Set before numba starts its pool;
# child processes (Dask workers, the lab CLI) inherit it.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# The lab tests' Chromium renders WebGL in software: the default image-based lighting (viser's
# HDRI, decoded and prefiltered in each page) cost 14-17 s of CPU and ~5 s of wall time per
# page open. The tests run the hemisphere-light choice (app/lab/lighting.py); the gallery's
# 2RPR-PR case and test_lab_lighting.py run the default one. Child processes inherit it.
os.environ.setdefault("PAROLAB_LAB_LIGHTING", "lights")

import pytest


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() == "true"


def _as_failure(report: pytest.TestReport | pytest.CollectReport) -> None:
    reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
    report.outcome = "failed"
    report.longrepr = f"skipped in CI (CI=true), which counts as a failure: {reason}"


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if _in_ci() and report.skipped and not hasattr(report, "wasxfail"):
        _as_failure(report)
    return report


@pytest.hookimpl(wrapper=True)
def pytest_make_collect_report(collector):
    report = yield
    if _in_ci() and report.skipped:
        _as_failure(report)
    return report


#: a browser test drives Chromium through several page loads; on a loaded 2-core machine one
#: may legitimately take longer than the default 120 s (pyproject ``timeout``)
BROWSER_TIMEOUT_S = 300


#: fixtures that start Chromium: a test using one is a browser test, marked or not (``make
#: test`` runs the browser tests in one process, the others on several: ``-m browser``)
BROWSER_FIXTURES = frozenset({"browser", "open_lab"})


@pytest.hookimpl(tryfirst=True)  # before ``-m`` selects by marker
def pytest_collection_modifyitems(config, items):
    for item in items:
        uses_chromium = BROWSER_FIXTURES & set(getattr(item, "fixturenames", ()))
        if uses_chromium and not item.get_closest_marker("browser"):
            item.add_marker(pytest.mark.browser)
        if item.get_closest_marker("browser") and not item.get_closest_marker("timeout"):
            item.add_marker(pytest.mark.timeout(BROWSER_TIMEOUT_S))
