"""The 2RPR-PR and 5R labs in a real headless Chromium, driven from the page: number boxes,
dropdowns, tabs and clicks in the 3D view. Assertions read what the tab draws (the scene
nodes sent to the browser) or what the page shows, never the callbacks' own bookkeeping."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from conftest import (
    choose,
    choose_view,
    click_world,
    drawn_robot,
    expected_robot,
    set_slider,
    slider_value,
    to_screen,
    type_number,
    wait_for,
)

from app.lab import gallery, layout
from kinematics import tracking

pytestmark = pytest.mark.browser


def _shot(page) -> np.ndarray:
    from PIL import Image

    page.bring_to_front()
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def _left_changes(page, before: np.ndarray, width: int, pixels: int, timeout: float = 30) -> bool:
    """Screenshots until more than ``pixels`` pixels left of ``width`` differ from ``before``
    (software WebGL on a loaded machine draws late)."""
    return wait_for(
        lambda: (np.abs(_shot(page)[:, :width] - before[:, :width]).sum(axis=-1) > 30).sum() > pixels,
        timeout,
        0.3,
    )


def _solutions(s, name: str = "complex") -> np.ndarray:
    """World positions of the FK-solution dots drawn on board ``name``."""
    return np.asarray(s.boards[name]._nodes["pick/solutions"].points, dtype=float)


def _canvas_width(page) -> int:
    return int(page.evaluate("() => [...document.querySelectorAll('canvas')].find(c => c.width > 0).width"))


def test_slider_moves_robot_and_complex_plane(open_lab):
    tab = open_lab("2rpr-pr")
    page, s = tab.page, tab.s
    width = _canvas_width(page)
    q0 = s.q.copy()
    plat0 = drawn_robot(s)
    assert "pick/solutions" not in s.boards["complex"]._nodes  # a hidden plot is not drawn
    img0 = _shot(page)
    l1 = round(float(q0[0]) + 0.12, 3)  # on a 0.001 slider step
    set_slider(page, "l1 [u]", l1)
    assert wait_for(lambda: s.q[0] == pytest.approx(l1))
    assert s.q[1] == q0[1]
    assert slider_value(page, "l1 [u]") == pytest.approx(l1)
    # the drawn platform is the model's platform of one FK solution at the new joints
    fk = s.robot.fk(s.g, s.q)
    plat1 = drawn_robot(s)
    assert not np.allclose(plat1, plat0, atol=1e-4)
    assert any(np.allclose(plat1, expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    assert _left_changes(page, img0, width, 200)
    # the View menu frames the complex plane: its board is inside the 3D view, drawn at the
    # current joints (the calls made while it was hidden, made now)
    choose_view(tab, "Complex plane of phi")
    phi = s.fk.pose[s.order, s.robot.pose_names.index("phi")]
    board = s.boards["complex"]
    np.testing.assert_allclose(
        _solutions(s)[:, :2], board.to_world(tracking.modified_polar(phi))[:, :2], atol=1e-5
    )
    u, v = to_screen(tab, s.boards["complex"].center)
    assert 0 < u < width and 0 < v < 800
    dots1 = _solutions(s)
    set_slider(page, "l1 [u]", l1 + 0.08)
    assert wait_for(lambda: s.q[0] == pytest.approx(l1 + 0.08))
    assert np.linalg.norm(_solutions(s) - dots1, axis=-1).min() > 1e-4
    # "Clear trails" (tab Complex plane) restarts every solution's trail from its current point:
    # no segment is left to draw
    with s.lock:
        trails = board._nodes["curve/trails"]
        assert trails.visible and len(trails.points) > 0
    page.get_by_role("tab", name="Complex plane").click()
    page.get_by_role("button", name="Clear trails").click()
    assert wait_for(lambda: not trails.visible)


def test_switch_assembly_mode_from_the_list_and_a_ghost_click(open_lab):
    tab = open_lab("2rpr-pr")
    page, s = tab.page, tab.s
    real = s.real_labels
    assert len(real) == 4
    first = s.selected
    target = next(lab_ for lab_ in real if lab_ != first)
    plat0 = drawn_robot(s)
    choose(page, "Assembly mode", s.solution_label(target))
    assert wait_for(lambda: s.selected == target)
    fk = s.robot.fk(s.g, s.q)
    want = fk.pose[s.order[target]]
    assert np.allclose(drawn_robot(s), expected_robot(s, want), atol=1e-6)
    assert not np.allclose(drawn_robot(s), plat0, atol=1e-4)
    # the old mode is now a ghost: clicking its ball in the 3D view selects it again
    handles = {lab: h for h, lab in zip(s._ghost_handles, s._ghost_labels, strict=True) if h.visible}
    assert set(handles) == set(real) - {target}
    ball = np.array(handles[first].position)
    assert click_world(tab, ball, lambda: s.selected == first)
    assert np.allclose(drawn_robot(s), plat0, atol=1e-6)
    shown = page.get_by_label("Assembly mode", exact=True)
    assert wait_for(lambda: shown.input_value() == s.solution_label(first))
    # unticking "Show other modes (ghosts)" in the page hides every ghost and its ball
    page.get_by_label("Show other modes (ghosts)", exact=True).uncheck()
    assert wait_for(lambda: not s._ghost_lines.visible and not any(h.visible for h in s._ghost_handles))


def test_two_tabs_are_independent(open_lab):
    a = open_lab("2rpr-pr")
    b = open_lab("2rpr-pr", server=a.server)
    assert a.s is not b.s
    qa, plat_a = a.s.q.copy(), drawn_robot(a.s)
    l2 = round(float(qa[1]) + 0.1, 3)
    set_slider(b.page, "l2 [u]", l2)
    assert wait_for(lambda: b.s.q[1] == pytest.approx(l2))
    assert not np.allclose(drawn_robot(b.s), plat_a, atol=1e-4)
    assert np.array_equal(a.s.q, qa)  # tab A did not move
    assert np.array_equal(drawn_robot(a.s), plat_a)
    assert slider_value(a.page, "l2 [u]") == pytest.approx(qa[1])


def test_phone_sheet_opens_as_a_bar_and_its_controls_work(open_lab):
    tab = open_lab("2rpr-pr", viewport=(390, 844))
    page, s = tab.page, tab.s
    # the 3D view fills the phone's width (no side panel beside it)
    assert _canvas_width(page) == 390 and s.mobile
    # at first load the control sheet is a bar: status line and one collapsed controls row,
    # no taller than the strip the layout keeps free for it
    robot_box = page.get_by_role("combobox", name="Robot").first
    assert not robot_box.is_visible()
    _canvas, sheet = gallery.dom_rects(page)
    assert sheet is not None and sheet["y"] >= 844 - layout.PHONE_SHEET_PX - 1
    # one tap opens the controls, all within the screen's width
    q0 = s.q.copy()
    page.get_by_text("Robot ·").first.click()
    robot_box.wait_for()
    top = robot_box.bounding_box()
    assert top is not None and 0 <= top["x"] and top["x"] + top["width"] <= 390
    page.get_by_role("tab", name="FK").first.click()
    l1 = round(float(q0[0]) - 0.1, 3)
    set_slider(page, "l1 [u]", l1)
    assert wait_for(lambda: s.q[0] == pytest.approx(l1))


def test_ik_mode_typed_pose_moves_joints(open_lab):
    tab = open_lab("2rpr-pr")
    page, s = tab.page, tab.s
    page.get_by_role("tab", name="IK").click()
    type_number(page, "y", 1.1)
    assert wait_for(lambda: s.mode == "IK" and s.q[1] != 0 and abs(np.real(s.x)[1] - 1.1) < 1e-6)
    # the drawn slider of the passive prismatic joint stands at y = 1.1
    assert s._drawing._boxes["slider"].position[1] == pytest.approx(1.1)
    # l1, l2 are the IK of the typed pose, and the FK sliders on the page show them
    ik = s.robot.ik(s.g, np.real(s.x)).joints[0].real
    assert np.allclose(s.q, ik, atol=1e-9)
    page.get_by_role("tab", name="FK").click()
    shown = [slider_value(page, label) for label in ("l1 [u]", "l2 [u]")]
    assert np.allclose(shown, s.q, atol=1e-3)


def test_5r_working_modes_are_selectable(open_lab):
    tab = open_lab("5r")
    page, s = tab.page, tab.s
    page.get_by_role("tab", name="IK").click()
    x_new = round(float(np.real(s.x)[0]) + 0.01, 4)
    type_number(page, "x", x_new)
    assert wait_for(lambda: s.mode == "IK" and np.real(s.x)[0] == pytest.approx(x_new, abs=1e-6))
    box = page.get_by_label("Working mode", exact=True)
    ik = s.robot.ik(s.g, np.real(s.x))
    assert ik.joints.shape[-2] == 4  # the 4 working modes of the 5R
    usable = [i for i in range(4) if ik.real[i] and ik.within_limits[i] and i != s.working_mode]
    assert usable, ik
    target = usable[0]
    elbows0 = np.array(s._drawing._joints.points)
    box.click()
    page.get_by_role("option", name=re.compile(rf"^{target + 1}\b")).click()
    assert wait_for(lambda: s.working_mode == target)
    assert np.allclose(s.q, np.real(ik.joints[target]), atol=1e-6)
    assert box.input_value().startswith(str(target + 1))
    # the same end-effector point, other elbows: the drawn joints moved
    assert np.real(s.x)[0] == pytest.approx(x_new, abs=1e-6)
    assert not np.allclose(np.array(s._drawing._joints.points), elbows0, atol=1e-4)


def test_robot_and_preset_switch_from_the_page(open_lab):
    tab = open_lab("2rpr-pr")
    page, old = tab.page, tab.s
    choose(page, "Robot", "5r")
    page.get_by_text("theta1 [rad]", exact=True).wait_for()
    s = tab.s
    assert s is not old and s.robot.kind == "5r"
    assert page.get_by_text("l1 [u]", exact=True).count() == 0
    # a design preset: the geometry, the joints at its home and the geometry boxes follow
    preset = "short-proximal"
    g = s.robot.presets[preset]
    assert g != s.g
    choose(page, "Preset", preset)
    assert wait_for(lambda: s.g == g)
    assert np.allclose(s.q, s.robot.home(g))
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-6)
    page.get_by_role("tab", name="Geometry").click()
    l1 = page.get_by_label(re.compile(r"^l1( \[.*\])?$"))
    assert float(l1.input_value()) == pytest.approx(g.l1)
    # a refused design (a negative link) keeps the preset and puts its box back
    l1.fill("-1")
    l1.press("Enter")
    page.get_by_text(re.compile("l1")).filter(has_text=re.compile("positive|invalid", re.I)).first.wait_for()
    assert s.g == g
    assert wait_for(lambda: float(l1.input_value()) == pytest.approx(g.l1))
