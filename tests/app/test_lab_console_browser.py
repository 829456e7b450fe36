"""The lab's browser console stays clean: a 2RPR-PR whose six FK solutions are all complex
draws no empty point cloud (the client logs "Invalid color buffer length, got 0"), also while
the views are switched."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import caught_up
from lab_pages import open_session

pytestmark = pytest.mark.browser


def test_all_complex_solutions_and_view_switches_log_no_buffer_error(browser, lab):
    console: list[str] = []

    def listen(page) -> None:
        page.on("console", lambda m: console.append(f"{m.type}: {m.text}"))

    page, s = open_session(browser, lab, "2rpr-pr", on_page=listen)
    assert s.robot.kind == "2rpr-pr"
    s.set_joints(np.array([0.05, 0.05]))  # both actuators at their shortest: no real posture
    assert s.fk.count == 6 and not s.fk.real.any()
    for view in [*s.view_dropdown.options, "Robot"]:
        s.view_dropdown.value = view
        caught_up(page, s.client)
    s.set_joints(s.robot.home(s.g))  # back to real postures: the solution markers return
    assert s.fk.real.any()
    caught_up(page, s.client)
    bad = [m for m in console if "Invalid color buffer" in m or "buffer length" in m]
    assert not bad, bad
    page.close()
