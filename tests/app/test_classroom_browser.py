"""Chromium: one teacher and two students. The teacher's page lists the tabs live, pushes a
saved 3RPR design to both, sets the goal "display all its real assembly modes", sees which
student reached it, and takes the design back; the student who kept it keeps it."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import uvicorn
from conftest import choose, free_port, wait_for

import app.designs as D
import robots
from app.api import create_app
from app.lab.classroom import Classroom
from app.lab.server import LabServer
from app.settings import Settings

TOKEN = "teacher-token-for-the-test-0123"


def _design(store: D.DesignStore) -> tuple[str, int]:
    r = robots.get("3rpr")
    q = r.home(r.default_geometry)
    rec, _ = store.create(
        D.validate_design(
            D.DesignBody.model_validate({"title": "3RPR modes", "kind": "3rpr", "joints": r.joints_dict(q)})
        )
    )
    fk = r.fk(r.default_geometry, q)
    return rec.id, int(fk.real.sum())


def _kind(lab: LabServer, client_id: int) -> str | None:
    """The robot of the tab's session (None while a robot switch replaces it)."""
    s = lab.sessions.get(client_id)
    return None if s is None else s.robot.kind


@pytest.mark.browser
def test_teacher_pushes_sets_a_goal_sees_who_reached_it_and_takes_back(browser, open_lab, tmp_path):
    rest_port = free_port()
    settings = Settings(data_dir=str(tmp_path), port=rest_port, teacher_token=TOKEN)
    api = create_app(settings)
    store = api.state.designs
    lab = LabServer("127.0.0.1", free_port(), settings=settings, kind="2rpr-pr")
    settings.lab_port = lab.port
    lab.services["designs"] = store
    api.state.classroom = Classroom(lab, store)
    rest = uvicorn.Server(uvicorn.Config(api, host="127.0.0.1", port=rest_port, log_level="warning"))
    thread = threading.Thread(target=rest.run, daemon=True)
    thread.start()
    teacher_ctx = None
    try:
        assert wait_for(lambda: rest.started, 30)
        design_id, n_real = _design(store)
        alice = open_lab("2rpr-pr", (1400, 900), server=lab)
        bob = open_lab("2rpr-pr", (1400, 900), server=lab)
        own_q = alice.s.q + np.array([0.03, -0.02])
        alice.s.set_joints(own_q)

        teacher_ctx = browser.new_context(viewport={"width": 1200, "height": 900})
        teacher = teacher_ctx.new_page()
        teacher.goto(f"http://127.0.0.1:{rest_port}/teacher")
        teacher.fill("#token", "wrong-token-but-long-enough")
        teacher.click("#signin button")
        teacher.locator("#signin-error", has_text="wrong teacher token").wait_for(timeout=30_000)
        teacher.fill("#token", TOKEN)
        teacher.click("#signin button")
        rows = teacher.locator("#students tbody tr")
        assert wait_for(lambda: rows.count() == 2, 30)
        for tab in (alice, bob):
            row = teacher.locator(f'#students tr[data-id="{tab.client_id}"]')
            assert row.locator("td").nth(1).inner_text() == "2rpr-pr"
        assert "token" not in teacher.url  # the token never goes into a URL

        teacher.fill("#design", design_id)
        teacher.click("#push button[type=submit]")
        for tab in (alice, bob):
            assert wait_for(lambda tab=tab: _kind(lab, tab.client_id) == "3rpr", 90)
            tab.page.get_by_text("The teacher is showing").first.wait_for(timeout=60_000)
            robot_box = tab.page.get_by_role("combobox", name="Robot").first
            assert wait_for(lambda box=robot_box: box.input_value() == "3rpr", 60)
        row_a = teacher.locator(f'#students tr[data-id="{alice.client_id}"]')
        assert wait_for(lambda: row_a.locator("td").nth(1).inner_text() == "3rpr", 30)
        assert design_id in row_a.locator("td").nth(2).inner_text()

        bob.page.get_by_role("button", name="Keep it as mine").click()
        row_b = teacher.locator(f'#students tr[data-id="{bob.client_id}"]')
        assert wait_for(lambda: "(kept)" in row_b.locator("td").nth(2).inner_text(), 30)

        teacher.fill("#goal-text", "find all the real assembly modes of this 3RPR")
        teacher.fill("#goal-design", design_id)
        teacher.fill("#goal-modes", str(n_real))
        teacher.click("#goal button[type=submit]")
        teacher.locator("#goal-now", has_text="0 of 2 reached").wait_for(timeout=30_000)

        s = alice.s
        for label in list(s.real_labels):
            choose(alice.page, "Assembly mode", s.solution_label(label))
            assert wait_for(lambda label=label: s.selected == label, 30)
        assert wait_for(lambda: row_a.get_attribute("data-reached") == "yes", 30)
        assert row_b.get_attribute("data-reached") == "no"
        teacher.locator("#goal-now", has_text="1 of 2 reached").wait_for(timeout=30_000)
        alice.page.get_by_text("(reached)").first.wait_for(timeout=30_000)

        teacher.click("#takeback")
        assert wait_for(lambda: _kind(lab, alice.client_id) == "2rpr-pr", 90)
        assert wait_for(lambda: np.allclose(alice.s.q, own_q, atol=1e-9), 30)
        assert bob.s.robot.kind == "3rpr"  # kept
        assert wait_for(lambda: row_a.locator("td").nth(1).inner_text() == "2rpr-pr", 30)
        teacher.locator("#pushed", has_text="Nothing pushed").wait_for(timeout=30_000)
    finally:
        if teacher_ctx is not None:
            teacher_ctx.close()
        rest.should_exit = True
        thread.join(10)
        lab.stop()
