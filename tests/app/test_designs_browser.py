"""Chromium: the landing page lists the public designs and a share link reaches the lab
with the design id on the lab tab's websocket."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import uvicorn
from conftest import free_port, wait_for
from test_designs import _post, body

import app.designs as D
import robots
from app.api import create_app
from app.settings import Settings


@pytest.mark.browser
def test_landing_page_lists_designs_and_the_share_link_reaches_the_lab(browser, lab, tmp_path):
    """Chromium: the landing page lists the public designs (fetched from the API); clicking
    one follows /d/<id> to the lab page, whose viser client opens its websocket on
    /design/<id>, a path the lab server can read in Python when the tab connects."""
    ws_server = lab.server._websock_server
    paths: dict[int, str] = {}

    async def record(conn) -> None:
        connection = ws_server._live_connections.get(conn.client_id)
        if connection is not None:
            paths[conn.client_id] = connection.request.path

    ws_server._client_connect_cb.append(record)
    port = free_port()
    rest = uvicorn.Server(
        uvicorn.Config(
            create_app(Settings(data_dir=str(tmp_path), lab_port=lab.port)),
            host="127.0.0.1",
            port=port,
            log_level="warning",
        )
    )
    thread = threading.Thread(target=rest.run, daemon=True)
    thread.start()
    context = None
    try:
        assert wait_for(lambda: rest.started, 30)
        shared = _post(port, body("5r", title="<b>five</b> bar"))
        _post(port, body("3rpr", title="hidden", public=False))
        context = browser.new_context()
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{port}/")
        item = page.locator(f'li[data-id="{shared["id"]}"]')
        item.wait_for(timeout=20_000)
        assert page.locator("#designs li").count() == 1  # the private design is not listed
        assert item.locator("a.design").inner_text() == "<b>five</b> bar"  # text, not HTML
        assert "5r" in item.inner_text()
        item.locator("a.design").click()
        page.wait_for_url(f"http://127.0.0.1:{lab.port}/?websocket=*", timeout=20_000)
        assert page.url == D.lab_share_url(f"http://127.0.0.1:{lab.port}", shared["id"])
        assert wait_for(lambda: shared["id"] in map(D.design_id_from_ws_path, paths.values()), 30)
    finally:
        if context is not None:
            context.close()
        rest.should_exit = True
        thread.join(10)


@pytest.mark.browser
def test_share_link_opens_the_saved_robot_geometry_joints_and_mode(browser, lab, tmp_path):
    """A fresh browser context opens a share link: the tab comes up on the saved robot (not
    the lab's default), with the saved geometry, joints and assembly mode, and the page's
    widgets show them."""
    store = D.DesignStore(D.database_url(None, str(tmp_path / "data")))
    lab.services["designs"] = store
    r = robots.get("5r")
    g = {"l1": 1.1, "l2": 1.9, "l3": 1.9, "l4": 1.1, "d": 1.2}
    q = np.array([1.7, 1.05])
    modes = r.fk(r.geometry(g), q)
    mode = int(np.flatnonzero(modes.real)[-1])  # the last real mode, not the default first
    rec, _key = store.create(
        D.validate_design(
            D.DesignBody(title="shared", kind="5r", geometry=g, joints=r.joints_dict(q), assembly_mode=mode)
        )
    )
    before = set(lab.sessions)
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    try:
        page = context.new_page()
        page.goto(D.lab_share_url(f"http://127.0.0.1:{lab.port}", rec.id))
        assert wait_for(lambda: set(lab.sessions) - before, 60)
        (cid,) = set(lab.sessions) - before
        s = lab.sessions[cid]
        # the design is applied right after the session is built: wait for the joints, then
        # read the state under the session's lock
        assert wait_for(lambda: s.robot.kind == "5r" and np.allclose(s.q, q, atol=1e-12), 60)
        with s.lock:
            assert {k: getattr(s.g, k) for k in g} == g
            np.testing.assert_allclose(np.real(s.x), np.real(modes.pose[mode]), atol=1e-9)
        # what the student sees: the robot menu and the joint number boxes
        robot_box = page.get_by_role("combobox", name="Robot").first
        assert wait_for(lambda: robot_box.input_value() == "5r", 60)
        boxes = page.locator("input.mantine-NumberInput-input")
        assert wait_for(lambda: boxes.count() >= 2 and float(boxes.nth(0).input_value()) == 1.7, 60)
        assert float(boxes.nth(1).input_value()) == 1.05
    finally:
        context.close()
        store.close()
