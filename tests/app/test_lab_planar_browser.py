"""The 5r, 3rpr and 3rrr labs in a real headless Chromium, driven from the page: a joint
slider moves the drawn robot, the assembly-mode list draws another real solution, a click in
the joint-space slice runs the FK there, shifting joint F redraws the locus, and the 3RRR's
cusps are found from the button."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    board_world,
    choose,
    choose_view,
    click_world,
    drawn_robot,
    expected_robot,
    set_slider,
    wait_for,
)

pytestmark = pytest.mark.browser

#: kind -> (first joint slider's label, boards its panels add)
ROBOTS = {
    "5r": ("theta1 [rad]", {"joints", "real", "task", "complex"}),
    "3rpr": ("rho1 [u]", {"complex", "slice", "workspace"}),
    "3rrr": ("alpha1 [rad]", {"complex", "slice", "workspace"}),
}


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


@pytest.mark.parametrize("kind", list(ROBOTS))
def test_slider_and_assembly_mode(open_lab, kind):
    tab = open_lab(kind)
    page, s = tab.page, tab.s
    label, boards = ROBOTS[kind]
    assert boards <= set(s.boards)
    cplx = _panel(s, "ComplexPlanePanel")
    if kind == "5r":  # y is not an angle: its plain complex plane holds every FK solution
        y = s.fk.pose[:, 1]
        b = s.boards["complex"]
        assert not cplx.angular and cplx.view.options == ("Re / Im",)
        assert b.xrange[0] < y.real.min() <= y.real.max() < b.xrange[1]
        assert b.yrange[0] < y.imag.min() <= y.imag.max() < b.yrange[1] and b.yrange[0] == -b.yrange[1]
    else:
        assert cplx.angular
    # a joint slider moves the robot: only that joint changes, and the drawing follows
    q0 = s.q.copy()
    drawn0 = drawn_robot(s)
    lo, hi = s.robot.joint_limits(s.g)
    q_new = round(float(q0[0] + 0.03 * (hi[0] - lo[0])), 3)  # on a 0.001 slider step
    set_slider(page, label, q_new)
    assert wait_for(lambda: s.q[0] == pytest.approx(q_new))
    assert np.array_equal(s.q[1:], q0[1:])
    fk = s.robot.fk(s.g, s.q)
    drawn1 = drawn_robot(s)
    assert not np.allclose(drawn1, drawn0, atol=1e-5)
    assert any(np.allclose(drawn1, expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    # another real assembly mode from the list: the robot is drawn in that posture
    real = s.real_labels
    assert len(real) >= 2
    target = next(lab_ for lab_ in real if lab_ != s.selected)
    choose(page, "Assembly mode", s.solution_label(target))
    assert wait_for(lambda: s.selected == target)
    assert np.allclose(drawn_robot(s), expected_robot(s, fk.pose[s.order[target]]), atol=1e-5)
    assert not np.allclose(drawn_robot(s), drawn1, atol=1e-5)


def test_3rpr_slice_click_runs_the_fk_and_joint_f_reshapes_the_locus(open_lab):
    tab = open_lab("3rpr")
    page, s = tab.page, tab.s
    sl = _panel(s, "ThreeRPRPanel").slice
    assert sl._drawn is None  # a hidden slice is not computed
    # framed from the View menu, the slice is computed; a click on it runs the FK there
    # (fig. 4.10d)
    choose_view(tab, sl.board.title)
    assert wait_for(lambda: sl._drawn is not None, 60) and sl.worker.wait_idle(60)
    assert sl._drawn[0] == 1 and sl._drawn[1] == pytest.approx(s.q[1])
    locus0 = np.array(sl.board._nodes["curve/sing-parallel"].points)
    page.get_by_role("tab", name="Slice").click()
    uv = np.array([0.65, 0.45])
    span = sl.board.xrange[1] - sl.board.xrange[0]
    before = s.q.copy()
    assert click_world(tab, board_world(sl.board, uv), lambda: not np.array_equal(s.q, before))
    assert np.allclose(s.q[[0, 2]], uv, atol=0.02 * span) and s.q[1] == pytest.approx(sl.value)
    # shifting F (the "F: d3" slider) makes the robot non-analytic and redraws the locus
    set_slider(page, "F: d3", 0.05)
    assert wait_for(lambda: s.g.d3 == pytest.approx(0.05))
    assert not s.robot.is_analytic(s.g)
    assert wait_for(lambda: sl._drawn is not None and sl._drawn[2] is s.g, 60)
    assert sl.worker.wait_idle(60)
    locus1 = np.array(sl.board._nodes["curve/sing-parallel"].points)
    assert locus1.shape != locus0.shape or not np.allclose(locus1, locus0)


def test_3rrr_cusps_found_from_the_button(open_lab):
    tab = open_lab("3rrr")
    page, s = tab.page, tab.s
    panel = _panel(s, "ThreeRRRPanel")
    page.get_by_role("tab", name="Slice").click()
    set_slider(page, "Fixed value", -1.5)
    assert wait_for(lambda: panel.slice.value == -1.5 and s.q[0] == -1.5)
    page.get_by_role("tab", name="Cusps").click()
    page.get_by_role("button", name="Find cusps in this slice").click()
    # The search runs in a worker: the cusps array is set first, then the dropdown is filled.
    assert wait_for(lambda: len(panel.cusps) >= 1 and len(panel.pick.options) == len(panel.cusps), 120)
    assert np.all(panel.cusps[:, 0] == -1.5)
    page.get_by_label("Cusp", exact=True).click()
    first = page.get_by_role("option").first
    assert first.inner_text().startswith("1: -1.500")
    first.click()
    # the circle around the picked cusp is drawn on the slice; its radius slider redraws it
    choose_view(tab, panel.slice.board.title)
    nodes = panel.slice.board._nodes
    assert wait_for(lambda: "curve/cusp-path" in nodes and nodes["curve/cusp-path"].visible)
    before = np.array(nodes["curve/cusp-path"].points)
    set_slider(page, "Circle radius [rad]", 0.1)
    assert wait_for(lambda: not np.allclose(nodes["curve/cusp-path"].points, before, atol=1e-6))
