"""Chromium: the landing page lists the public designs and a share link reaches the lab
with the design id on the lab tab's websocket."""

from __future__ import annotations

import threading

import pytest
import uvicorn
from conftest import free_port, wait_for
from test_designs import _post, body

import app.designs as D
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
