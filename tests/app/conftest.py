"""Fixtures for the app tests: an in-process REST client, a live lab server and a real
headless Chromium (Debian's ``/usr/bin/chromium`` driven by Playwright)."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.settings import Settings

CHROMIUM = os.environ.get("PAROLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings())) as c:
        yield c


@pytest.fixture()
def lab() -> Iterator[object]:
    from app.lab.server import LabServer

    server = LabServer("127.0.0.1", free_port())
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def lab_jobs() -> Iterator[object]:
    """An in-process Dask cluster (2 workers) for the lab's workspace jobs."""
    from app.jobs import JobManager

    manager = JobManager(n_workers=2, processes=False)
    manager.start()
    try:
        yield manager
    finally:
        manager.close()


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    if not shutil.which(CHROMIUM) and not os.path.exists(CHROMIUM):
        pytest.fail(f"Chromium not found at {CHROMIUM}: install Debian's chromium (.ci/run does)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        user_dir = tempfile.mkdtemp(prefix="parolab-chromium-")
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()
            shutil.rmtree(user_dir, ignore_errors=True)


def wait_for(predicate, timeout: float = 20.0, interval: float = 0.1) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


def open_workspace_tab(browser, lab, jobs) -> tuple[object, object, object]:
    """A page on the lab (default robot) with the "MC workspace" tab open, the tab's jobs on
    ``jobs``; returns ``(page, session, WorkspacePanel)``."""
    lab.services["jobs"] = jobs
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(90000)  # a loaded 2-core machine renders slowly
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before)
    (cid,) = set(lab.sessions) - before
    s = lab.sessions[cid]
    assert wait_for(lambda: bool(getattr(s, "panels", None)))
    page.wait_for_selector("text=MC workspace", timeout=30000)
    page.wait_for_timeout(2500)  # first frames rendered
    page.get_by_role("tab", name="MC workspace").click(timeout=90000)
    panel = next(p for p in s.panels if type(p).__name__ == "WorkspacePanel")
    return page, s, panel
