"""Fixtures for the app tests: an in-process REST client, a live lab server and a real
headless Chromium (Debian's ``/usr/bin/chromium`` driven by Playwright)."""

from __future__ import annotations

import os
import shutil
import socket
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.lab import gallery
from app.settings import Settings

CHROMIUM = os.environ.get("PAROLAB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = gallery.CHROMIUM_ARGS  # one list: the gallery script launches the same browser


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


def wait_for(predicate, timeout: float = 20.0, interval: float = 0.05) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


def jobs_client() -> Iterator[TestClient]:
    """A REST client whose job verbs run on an in-process Dask cluster of one worker (for a
    module fixture: ``yield from jobs_client()``)."""
    from app.jobs import JobManager

    jobs = JobManager(n_workers=1, processes=False)
    app = create_app(Settings())
    app.state.jobs = jobs
    with TestClient(app) as c:
        yield c
    jobs.close()


def run_job(
    api: TestClient, path: str, body: dict[str, Any], timeout: float = 120.0
) -> tuple[dict[str, Any], str]:
    """POST ``body`` to the job verb ``path`` (202), poll the job until it ends, and return
    its result and id (a job that failed or was cancelled, or outran ``timeout``, fails)."""
    r = api.post(path, json=body)
    assert r.status_code == 202, r.text
    job = r.json()["job"]
    end = time.monotonic() + timeout
    while True:
        s = api.get(f"/api/v1/jobs/{job}").json()
        if s["status"] in ("done", "failed", "cancelled"):
            break
        assert time.monotonic() < end, s
        time.sleep(0.1)
    assert s["status"] == "done", s
    return s["result"], job


# ---------------------------------------------------------------------------- the lab in a page

#: a loaded 2-core machine renders software WebGL slowly: Playwright waits up to this (ms)
PAGE_TIMEOUT_MS = 90_000


@dataclass
class LabTab:
    """One browser tab on a lab server: the page, the server and the tab's client id."""

    page: Any
    server: Any
    client_id: int

    @property
    def s(self) -> Any:
        """The tab's current :class:`app.lab.session.Session` (a robot switch replaces it)."""
        return self.server.sessions[self.client_id]


def switch_robot(lab: Any, tab: Any, kind: str) -> Any:
    """Pick robot ``kind`` in a raw tab's Robot menu (once its first session is built: a
    change sent earlier is lost) and return the new session when its panels are built."""
    robot = tab.wait_dropdown("Robot")
    one = lambda ok: len(lab.sessions) == 1 and all(ok(s) for s in lab.sessions.values())  # noqa: E731
    assert wait_for(lambda: one(lambda s: s.panels), 60)
    tab.set_gui_value(robot, kind)
    assert wait_for(lambda: one(lambda s: s.robot.kind == kind and s.panels), 60)
    (s,) = lab.sessions.values()
    return s


@pytest.fixture()
def open_lab(browser) -> Iterator[Callable[..., LabTab]]:
    """``open_lab(kind, viewport=(w, h), server=None, settings=None, services=None)``: a new
    page on a lab whose tabs open directly on robot ``kind`` (a new :class:`LabServer` unless
    ``server`` is given, e.g. for a second tab), returned once the session is built and its
    first joint slider is on the page. Pages and servers are closed after the test."""
    from app.lab.server import LabServer

    servers: list[Any] = []
    pages: list[Any] = []

    def _open(
        kind: str = "2rpr-pr",
        viewport: tuple[int, int] = (1280, 800),
        *,
        server: Any = None,
        settings: Any = None,
        services: dict[str, Any] | None = None,
    ) -> LabTab:
        if server is None:
            server = LabServer("127.0.0.1", free_port(), settings=settings, kind=kind)
            servers.append(server)
        server.services.update(services or {})
        page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
        pages.append(page)
        page.set_default_timeout(PAGE_TIMEOUT_MS)
        before = set(server.sessions)
        page.goto(f"http://127.0.0.1:{server.port}/")
        page.bring_to_front()  # background pages throttle requestAnimationFrame
        # a session appears once built: a cold robot beside a warming Dask cluster took > 90 s
        # at load 16
        assert wait_for(lambda: set(server.sessions) - before, 180)
        (cid,) = set(server.sessions) - before
        tab = LabTab(page, server, cid)
        assert tab.s.robot.kind == kind
        if viewport[0] < 576:  # a phone: the controls start collapsed in the sheet's bar
            page.get_by_text("Robot ·").first.wait_for()
        else:
            page.get_by_role("slider").first.wait_for()
        return tab

    try:
        yield _open
    finally:
        for page in pages:
            if not page.is_closed():
                page.close()
        for server in servers:
            server.stop()


def caught_up(page: Any, client: Any, timeout: float = 60.0) -> None:
    """Wait until the page has handled every message the server sent ``client`` so far and
    drawn the result (instead of a fixed sleep, too short on a loaded machine): a
    localStorage read the page answers (viser handles a tab's messages in order), then two
    animation frames; the evaluate's round trip also delivers the console events logged
    before it."""
    assert client.local_storage.get_item("parolab-test-caught-up", timeout=timeout) is None
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label``, as a student does."""
    page.get_by_label(label, exact=True).click()
    page.get_by_role("option", name=option, exact=True).click()


def choose_view(tab: LabTab, view: str) -> None:
    """Pick ``view`` in the View menu and wait until the camera the browser reports has moved
    and come to rest (a click sent before would land on the previous view)."""
    s = tab.s
    choose(tab.page, "View", view)
    # two views can share a camera (the robot beside one plot or beside another): wait for the
    # view's own layout -- its boards shown, the reported camera on its look-at point
    tol = 1e-3 * s.extent

    def laid_out() -> bool:
        if s.view_dropdown.value != view or not all(b.visible for b in s.view_boards(view)):
            return False
        return bool(np.allclose(s.client.camera.look_at, s.view_layout(view).look_at, atol=tol))

    assert wait_for(laid_out)
    last: list[Any] = [np.array(tab.s.client.camera.position), 0]

    def still() -> bool:
        now = np.array(tab.s.client.camera.position)
        last[1] = last[1] + 1 if np.allclose(now, last[0], atol=1e-9) else 0
        last[0] = now
        return last[1] >= 3

    assert wait_for(still, 20, 0.1)


def type_number(page, label: str, value: float, handle: Any = None) -> None:
    """Type ``value`` into the number box labelled ``label`` and press Enter; with the box's
    server-side ``handle``, return once the server holds the value (:func:`received`)."""
    box = page.get_by_label(label, exact=True)
    text = f"{value:.10g}"
    box.fill(text)
    box.press("Enter")
    if handle is not None:
        assert received(handle, text), (label, text, handle.value)


def received(handle: Any, text: str, tol: float = 0.0, timeout: float = 30.0) -> bool:
    """Whether the server holds the value ``text`` typed into ``handle``'s box, to ``tol``
    (waits up to ``timeout`` s). viser's page sends every GUI edit through one shared 50 ms
    throttle that keeps only the newest message, so a box typed before the previous edit
    reached the server can drop that edit: type the next box once this is true."""
    want = float(text)
    return wait_for(lambda: abs(float(handle.value) - want) <= tol, timeout)


def slider_row(page, label: str) -> Any:
    """The GUI row whose label reads ``label`` (e.g. a slider's label, track and number box;
    viser ties a slider's or a hinted field's label to no input, so rows are found by text)."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class, 'mantine-Flex-root')][1]"
    )


def set_slider(page, label: str, value: float) -> None:
    """Type ``value`` into the number box beside the slider labelled ``label``."""
    box = slider_row(page, label).locator("input.mantine-NumberInput-input")
    box.fill(f"{value:.10g}")
    box.press("Enter")


def type_text(page, label: str, text: str) -> None:
    """Type ``text`` into the text field in the row labelled ``label`` and press Enter."""
    box = slider_row(page, label).locator("input")
    box.fill(text)
    box.press("Enter")


def slider_value(page, label: str) -> float:
    """The value the page shows on the slider labelled ``label``."""
    return float(slider_row(page, label).get_by_role("slider").get_attribute("aria-valuenow"))


def drawn_robot(s) -> np.ndarray:
    """Every vertex of the selected robot as sent to the scene (what the browser draws): the
    line nodes' end points role by role, the joint balls, the polygons' vertices and the
    boxes' centres. Read under the session's lock, so an update under way is finished."""
    with s.lock:
        d = s._drawing
        pts = [np.asarray(h.points, dtype=float) for h in d._segments.values()]
        pts += [np.asarray(d._joints.points, dtype=float)] if d._joints is not None else []
        pts += [np.asarray(h.vertices, dtype=float) for h in d._polys.values()]
        pts += [np.array([h.position], dtype=float) for h in d._boxes.values()]
    return np.concatenate([p.reshape(-1, 3) for p in pts])


def expected_robot(s, x: np.ndarray | None = None) -> np.ndarray:
    """The same vertices, in the same order, from the robot model for pose ``x`` (default:
    the selected assembly mode's) at the tab's current joints and design."""
    from robots import Box, Polygon, Segment, Sphere

    with s.lock:
        prims = s.robot.scene(s.g, s.q, np.real(s.x if x is None else x))
    by_role: dict[str, list] = {}
    for p in prims:
        if isinstance(p, Segment):
            by_role.setdefault(p.role, []).append([p.start, p.end])
    pts = [np.array(v, dtype=float) for v in by_role.values()]
    pts.append(np.array([p.center for p in prims if isinstance(p, Sphere)], dtype=float))
    pts += [np.asarray(p.points, dtype=float) for p in prims if isinstance(p, Polygon)]
    pts += [np.array([p.center], dtype=float) for p in prims if isinstance(p, Box)]
    return np.concatenate([p.reshape(-1, 3) for p in pts])


def board_world(board: Any, uv: np.ndarray) -> np.ndarray:
    """World position of data point ``uv`` on ``board`` (boards placed by a frame map their
    board-frame point through it)."""
    p = board.to_world(np.asarray(uv, dtype=float))
    if hasattr(board, "_R"):
        p = board._t + board._R @ p
    return p


def to_screen(tab: LabTab, world: np.ndarray) -> tuple[float, float]:
    """Page pixel of world point ``world`` through the camera the browser reported (viser's
    OpenCV convention: +z forward, +y down; ``fov`` is vertical) on the 3D canvas."""
    cam = tab.s.client.camera
    w, x, y, z = (float(v) for v in cam.wxyz)
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    p = R.T @ (np.asarray(world, dtype=float) - np.asarray(cam.position, dtype=float))
    rect = tab.page.evaluate(
        "() => { const c = [...document.querySelectorAll('canvas')].filter(c => c.width > 0)[0];"
        " const r = c.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; }"
    )
    f = 0.5 * rect[3] / np.tan(0.5 * float(cam.fov))
    return rect[0] + 0.5 * rect[2] + f * p[0] / p[2], rect[1] + 0.5 * rect[3] + f * p[1] / p[2]


def click_world(tab: LabTab, world: np.ndarray, done: Callable[[], bool], tries: int = 20) -> bool:
    """Click the 3D view at world point ``world`` until ``done()`` (the first clicks may land
    before the node is on the GPU)."""
    for _ in range(tries):
        u, v = to_screen(tab, world)
        tab.page.mouse.click(u, v)
        if wait_for(done, 1.5):
            return True
    return False


def open_workspace_tab(open_lab, jobs) -> tuple[object, object, object]:
    """A page on the 2RPR-PR lab with the "MC workspace" tab open, the tab's jobs on
    ``jobs``; returns ``(page, session, WorkspacePanel)``."""
    tab = open_lab("2rpr-pr", services={"jobs": jobs})
    s = tab.s
    tab.page.get_by_role("tab", name="MC workspace").click()
    panel = next(p for p in s.panels if type(p).__name__ == "WorkspacePanel")
    return tab.page, s, panel
