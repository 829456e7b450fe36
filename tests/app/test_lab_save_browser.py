"""Chromium: a student saves the tab's state with the lab's "Save design" button; the share
link it shows opens that state in a fresh browser context."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import uvicorn
from _viser_client import RawTab
from conftest import free_port, slider_row, type_text, wait_for

import app.designs as D
from app.api import create_app
from app.lab.save_design import design_body
from app.settings import Settings


@pytest.mark.browser
def test_save_button_stores_the_tab_and_its_link_reopens_it(browser, open_lab, tmp_path):
    rest_port = free_port()
    settings = Settings(data_dir=str(tmp_path), lab_port=0, port=rest_port)
    api = create_app(settings)
    rest = uvicorn.Server(uvicorn.Config(api, host="127.0.0.1", port=rest_port, log_level="warning"))
    thread = threading.Thread(target=rest.run, daemon=True)
    thread.start()
    context = None
    try:
        assert wait_for(lambda: rest.started, 30)
        tab = open_lab("3rpr", (1400, 900), settings=settings, services={"designs": api.state.designs})
        settings.lab_port = tab.server.port  # the REST share route redirects to this lab
        s, page = tab.s, tab.page
        q = s.q + np.array([0.05, -0.04, 0.03])
        s.set_joints(q)
        assert len(s.real_labels) >= 2
        other = s.real_labels[-1]  # not the default (first real) assembly mode
        s.select(other)
        with s.lock:
            pose = np.real(s.x).copy()
            q = s.q.copy()

        page.get_by_text("Save design", exact=True).first.click()  # the folder opens
        type_text(page, "Title", "six modes")
        slider_row(page, "Public (listed on the home page)").locator("input").check()
        assert wait_for(lambda: s.save_controls.title.value == "six modes" and s.save_controls.public.value)
        page.get_by_role("button", name="Save design").click()
        link = page.locator("a", has_text="/d/")
        link.wait_for(timeout=60_000)
        href = link.get_attribute("href")
        assert href is not None and href.startswith(f"http://127.0.0.1:{rest_port}/d/")
        saved = s.save_controls.last
        assert saved is not None and saved.link == href
        assert page.get_by_text(saved.edit_key).count() == 1  # the key is shown to the student

        rec = api.state.designs.get(saved.id)
        assert rec.design["title"] == "six modes" and rec.design["public"] is True
        assert rec.design["kind"] == "3rpr"

        before = set(tab.server.sessions)
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        fresh = context.new_page()
        fresh.goto(href)
        fresh.wait_for_url(f"http://127.0.0.1:{tab.server.port}/?websocket=*", timeout=60_000)
        assert wait_for(lambda: set(tab.server.sessions) - before, 90)
        (cid,) = set(tab.server.sessions) - before
        opened = tab.server.sessions[cid]
        assert wait_for(lambda: np.allclose(opened.q, q, atol=1e-9), 90)
        with opened.lock:
            assert opened.robot.kind == "3rpr"
            np.testing.assert_allclose(np.real(opened.x), pose, atol=1e-9)
        boxes = fresh.locator("input.mantine-NumberInput-input")
        assert wait_for(
            lambda: boxes.count() >= 3 and abs(float(boxes.nth(0).input_value()) - q[0]) < 1e-3, 60
        )
    finally:
        if context is not None:
            context.close()
        rest.should_exit = True
        thread.join(10)


def test_save_without_a_database_says_so(lab):
    """A lab without the design store answers the button with a sentence, not a crash."""
    t = RawTab(lab.port)
    try:
        assert wait_for(lambda: len(lab.sessions) == 1, 60)
        (s,) = lab.sessions.values()
        assert s.save_controls.save() is None
        assert "design database" in s.save_controls.result.content
    finally:
        t.close()


def test_design_body_is_the_tabs_state(lab, tmp_path):
    """The saved body names the selected assembly mode by its index in ``robot.fk`` and
    validates like a REST save."""
    t = RawTab(lab.port)
    try:
        assert wait_for(lambda: len(lab.sessions) == 1, 60)
        (s,) = lab.sessions.values()
        s.select(s.real_labels[-1])
        body = design_body(s, "mine", False)
        stored = D.validate_design(body)
        fk = s.robot.fk(s.g, s.q)
        np.testing.assert_allclose(np.real(fk.pose[body.assembly_mode]), np.real(s.x), atol=1e-12)
        assert stored["kind"] == s.robot.kind and stored["public"] is False
        with pytest.raises(ValueError, match="title"):
            design_body(s, "   ", True)
    finally:
        t.close()
