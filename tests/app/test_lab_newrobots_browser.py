"""The four-bar, the 2UPS-U and the Taylor research panel in a real headless Chromium,
driven from the page: the input slider moves the mechanism, another assembly mode is drawn
from the list, the input angle and the design are chosen in the page and the Grashof class
and configuration-space branches follow, the handle slides the four-bar along its curve,
the 2UPS-U's real plane follows its legs, and the Taylor tab analyses the thesis examples."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import choose, choose_view, drawn_robot, expected_robot, set_slider, type_number, wait_for

pytestmark = pytest.mark.browser


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


def _slider_moves_robot_and_modes(tab, label):
    page, s = tab.page, tab.s
    q0 = s.q.copy()
    drawn0 = drawn_robot(s)
    lo, hi = s.robot.joint_limits(s.g)
    q_new = round(float(q0[0] + 0.03 * (hi[0] - lo[0])), 3)
    set_slider(page, label, q_new)
    assert wait_for(lambda: s.q[0] == pytest.approx(q_new))
    fk = s.robot.fk(s.g, s.q)
    drawn1 = drawn_robot(s)
    assert not np.allclose(drawn1, drawn0, atol=1e-5)
    assert any(np.allclose(drawn1, expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    real = s.real_labels
    assert len(real) >= 2
    target = next(lab for lab in real if lab != s.selected)
    choose(page, "Assembly mode", s.solution_label(target))
    assert wait_for(lambda: s.selected == target)
    assert np.allclose(drawn_robot(s), expected_robot(s, fk.pose[s.order[target]]), atol=1e-5)


def test_fourbar_input_grashof_and_sliding_along_the_curve(open_lab):
    tab = open_lab("4bar")
    page, s = tab.page, tab.s
    assert {"cspace", "complex"} <= set(s.boards)
    _slider_moves_robot_and_modes(tab, "theta_in [rad]")
    fb = _panel(s, "FourBarPanel")
    page.get_by_role("tab", name="Four-bar").click()
    assert wait_for(lambda: "triple rocker" in fb.grashof_md.content)
    # the input angle is chosen in the page: theta3 drives, its dead points replace theta1's
    choose(page, "Input angle", "θ3 (rocker)")
    assert wait_for(lambda: s.g.input == 3)
    assert np.real(s.x)[2] == pytest.approx(s.q[0])
    # a Grashof design from the presets: two branches, the crank turns
    choose(page, "Preset", "crank-rocker")
    assert wait_for(lambda: "crank-rocker" in fb.grashof_md.content and len(fb.branches) == 2)
    # editing the geometry reclassifies it live: l1 = 1.5 makes s + l > p + q
    page.get_by_role("tab", name="Geometry").click()
    type_number(page, "l1 [u]", 1.5)
    assert wait_for(lambda: s.g.l1 == 1.5 and "non-Grashof" in fb.grashof_md.content)
    assert len(fb.branches) == 1
    # the handle slides the mechanism to the nearest configuration of the curve
    page.get_by_role("tab", name="Four-bar").click()
    choose_view(tab, fb.board.title)
    target = np.angle(np.exp(1j * fb.branches[0][len(fb.branches[0]) // 3]))
    fb._dragged(fb._project(target)[0])
    assert wait_for(lambda: np.abs(np.angle(np.exp(1j * (np.real(s.x) - target)))).max() < 0.05)
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-5)
    # the view sliders turn the drawn (theta1, theta2, theta3) cube: its edges are redrawn
    cube = fb.board._nodes["curve/cube"]
    for label in ("View azimuth [°]", "View elevation [°]"):
        before = np.array(cube.points)
        set_slider(page, label, 60.0)
        assert wait_for(lambda b=before: not np.allclose(cube.points, b, atol=1e-6)), label


def test_2upsu_slider_and_real_plane(open_lab):
    tab = open_lab("2ups-u")
    s = tab.s
    assert {"real", "joints", "complex"} <= set(s.boards)
    _slider_moves_robot_and_modes(tab, "d1 [u]")
    choose_view(tab, s.boards["real"].title)  # the real plane draws once it is shown
    assert wait_for(lambda: "curve/constraints" in s.boards["real"]._nodes)
    node = s.boards["real"]._nodes["curve/constraints"]
    before = np.array(node.points)
    set_slider(tab.page, "d2 [u]", round(float(s.q[1]) + 0.05, 3))
    assert wait_for(
        lambda: not np.array_equal(np.array(s.boards["real"]._nodes["curve/constraints"].points), before)
    )


def test_taylor_panel_on_the_thesis_examples(open_lab):
    tab = open_lab("3rpr")
    page, s = tab.page, tab.s
    tp = _panel(s, "TaylorPanel")
    page.get_by_role("tab", name="Taylor").click()
    assert wait_for(lambda: "bicuspid" in str(tp.result.content), 60)  # the lips, first
    assert "1206.22" in str(tp.result.content)
    choose(page, "Singular point", "isolated quadruple f4 (3.6.3), d3 and β")
    assert wait_for(
        lambda: "deltoid" in str(tp.result.content) and "every direction" in str(tp.result.content), 60
    )
    page.get_by_role("button", name="Open the Taylor plots (sign map, locus)").click()
    assert wait_for(lambda: tp.sign is not None and s.view_dropdown.value == "All")
    assert wait_for(lambda: "**3** cusps" in str(tp.live.content), 60)
    # drag the perturbation: the exact locus and the prediction follow
    assert wait_for(lambda: "curve/exact" in tp.image._nodes and "points/map" in tp.sign._nodes, 60)
    assert tp.worker.wait_idle(60)
    before = np.array(tp.image._nodes["curve/exact"].points)
    tp._dragged(np.array([0.004, 0.002]))
    assert wait_for(lambda: "Δd3 = +0.004" in str(tp.live.content), 60)
    assert wait_for(lambda: not np.array_equal(np.array(tp.image._nodes["curve/exact"].points), before))
    # omega < 0 everywhere but at the origin (3.77): the sign map is blue but for one cell
    colors = np.array(tp.sign._nodes["points/map"].colors)
    assert (colors == (70, 120, 220)).all(axis=-1).sum() == len(colors) - 1
