"""The Geometry tab in a real headless Chromium: every design entry has a box with its unit
and meaning, a 3RRR distal-link edit redraws the robot, and a negative length is refused in
words with its box put back."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import wait_for
from lab_pages import open_session

from robots import geometry_entries

pytestmark = pytest.mark.browser


def _open_robot(browser, lab, kind: str):
    page, s = open_session(browser, lab, kind)
    page.get_by_role("tab", name="Geometry").click()
    return page, s


def _type(page, label: str, value: float) -> None:
    box = page.get_by_label(label, exact=True)
    box.fill(f"{value:g}")
    box.press("Enter")


def _drawn_lengths(s) -> np.ndarray:
    """Lengths of every line segment of the robot as sent to the browser."""
    pts = np.concatenate([h.points for h in s._drawing._segments.values()])
    return np.linalg.norm(pts[:, 1] - pts[:, 0], axis=-1)


def test_3rrr_link_edit_redraws_and_a_negative_length_is_refused(browser, lab):
    page, s = _open_robot(browser, lab, "3rrr")
    tab = s.geometry_tab
    # every design number of the 3RRR, a_j and b_j included, with unit and meaning
    assert [e.label for e in tab.entries] == ["a1", "a2", "a3", "b1", "b2", "b3", "h", "c2x", "c3x", "c3y"]
    for label in ("a1 [m]", "b3 [m]", "c3y [m]"):
        assert page.get_by_label(label, exact=True).count() == 1
    assert "proximal link length a1 of leg 1" in tab.handles["a1"].hint
    assert "metres (m)" in page.inner_text("body")

    assert not np.any(np.isclose(_drawn_lengths(s), 0.25, atol=1e-5))
    joints_before = np.array(s._drawing._joints.points)
    _type(page, "b1 [m]", 0.25)
    assert wait_for(lambda: s.g.b == (0.25, 0.22, 0.22), timeout=30)
    # the drawing follows: one distal link is now 0.25 m long and the platform moved
    assert wait_for(lambda: np.isclose(_drawn_lengths(s), 0.25, atol=1e-5).sum() == 1, timeout=30)
    assert not np.allclose(np.array(s._drawing._joints.points), joints_before)

    _type(page, "b1 [m]", -0.1)
    page.wait_for_selector("text=Invalid geometry: b1 must be positive", timeout=30000)
    assert s.g.b == (0.25, 0.22, 0.22)  # the design in force is unchanged
    assert tab.message() == "b1 must be positive"
    assert "geometry." not in page.inner_text("body")
    # the box shows the value in force again
    assert wait_for(lambda: page.get_by_label("b1 [m]", exact=True).input_value() == "0.25", timeout=30)
    page.close()


@pytest.mark.parametrize("kind", ["stewart", "hyrecro"])
def test_every_design_entry_has_a_box_that_follows_presets(browser, lab, kind):
    page, s = _open_robot(browser, lab, kind)
    entries = geometry_entries(s.g)
    assert [e.label for e in s.geometry_tab.entries] == [e.label for e in entries]
    for e in entries:
        assert e.unit and e.doc, e
        assert page.get_by_label(f"{e.label} [{e.unit}]", exact=True).count() >= 1, e.label
    # another preset: every box (the Stewart's point rows included) shows the new design
    name = list(s.robot.presets)[-1]
    s.preset_dropdown.value = name
    g = s.robot.presets[name]
    assert wait_for(lambda: s.g == g, timeout=30)
    for e in entries:
        shown = np.asarray(s.geometry_tab.handles[e.label].value, dtype=float)
        assert np.allclose(shown, np.asarray(e.value(g), dtype=float)), e.label
    page.close()
