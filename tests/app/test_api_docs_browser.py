"""/docs and /redoc render in a real headless Chromium with every request answered by the
server itself (no CDN: a classroom network may have no internet), and the landing page and
the docs have a favicon."""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from pathlib import Path
from urllib.parse import urlparse

import pytest
import uvicorn
from conftest import free_port, wait_for

from app.api import create_app
from app.settings import Settings

pytestmark = pytest.mark.browser
#: set PAROLAB_SHOTS=<dir> to keep screenshots of the rendered pages
SHOTS = Path(os.environ["PAROLAB_SHOTS"]) if os.environ.get("PAROLAB_SHOTS") else None


@pytest.fixture(scope="module")
def api_url() -> Iterator[str]:
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(Settings()), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    assert wait_for(lambda: server.started, timeout=30)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def _offline_page(browser, requests: list[str]):
    """A page whose requests are recorded; any request off the loopback host is refused."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.set_default_timeout(60000)

    def route(r) -> None:
        requests.append(r.request.url)
        if urlparse(r.request.url).hostname == "127.0.0.1":
            r.continue_()
        else:
            r.abort()

    page.route("**/*", route)
    return page


def test_swagger_ui_renders_offline(browser, api_url):
    requests: list[str] = []
    page = _offline_page(browser, requests)
    page.goto(f"{api_url}/docs")
    page.wait_for_selector(".swagger-ui .info .title", timeout=60000)
    assert "ParoLab API" in page.inner_text(".swagger-ui .info .title")
    # the operations of the REST API are listed (the spec was fetched and rendered)
    page.wait_for_selector(".opblock-summary-path", timeout=60000)
    paths = page.locator(".opblock-summary-path").all_inner_texts()
    assert any("/api/v1/robots" in p for p in paths), paths[:5]
    assert requests and all(urlparse(u).hostname == "127.0.0.1" for u in requests), requests
    assert page.locator('link[rel="shortcut icon"]').get_attribute("href") == "/favicon.ico"
    if SHOTS:
        page.screenshot(path=str(SHOTS / "docs_offline_desktop.png"))
    page.close()


def test_redoc_renders_offline(browser, api_url):
    requests: list[str] = []
    page = _offline_page(browser, requests)
    page.goto(f"{api_url}/redoc")
    page.wait_for_selector("h1", timeout=60000)
    assert "ParoLab API" in page.inner_text("h1")
    assert all(urlparse(u).hostname == "127.0.0.1" for u in requests), requests
    if SHOTS:
        page.screenshot(path=str(SHOTS / "redoc_offline_desktop.png"))
    page.close()


def test_favicon_is_served(browser, api_url):
    page = browser.new_page()
    response = page.goto(f"{api_url}/favicon.ico")
    assert response is not None and response.status == 200
    assert response.headers["content-type"].startswith("image/svg+xml")
    assert "<svg" in response.text()
    page.goto(f"{api_url}/")
    assert page.locator('link[rel="icon"]').get_attribute("href") == "/favicon.ico"
    page.close()
