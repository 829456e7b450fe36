"""The 3UPS-PU (Tricept) lab in a real headless Chromium, driven from the page: a leg slider
moves the mechanism, another assembly mode is drawn from the list, a pose typed in the IK
boxes moves the legs, the slice board draws the singularity surface, the special-points tab
brings the joints to an eightfold singularity, and a geometry field edited in the page
moves the base joint."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import choose, choose_view, drawn_robot, expected_robot, set_slider, type_number, wait_for

from kinematics import tricept as K

pytestmark = pytest.mark.browser


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


def test_tricept_lab_from_the_page(open_lab):
    tab = open_lab("3ups-pu")
    page, s = tab.page, tab.s
    assert {"complex", "slice"} <= set(s.boards) and not s.robot.planar
    # a leg slider: the FK runs, the drawn mechanism is one of the real solutions
    q0 = s.q.copy()
    drawn0 = drawn_robot(s)
    q_new = round(float(q0[0]) + 0.05, 3)
    set_slider(page, "l1 [u]", q_new)
    assert wait_for(lambda: s.q[0] == pytest.approx(q_new), 60)
    fk = s.robot.fk(s.g, s.q)
    assert fk.count == K.GENERIC_COUNT
    drawn1 = drawn_robot(s)
    assert not np.allclose(drawn1, drawn0, atol=1e-5)
    assert any(np.allclose(drawn1, expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    real = s.real_labels
    assert len(real) >= 2
    target = next(lab for lab in real if lab != s.selected)
    choose(page, "Assembly mode", s.solution_label(target))
    assert wait_for(lambda: s.selected == target, 60)
    assert np.allclose(drawn_robot(s), expected_robot(s, fk.pose[s.order[target]]), atol=1e-5)
    # IK by typing the pose: z typed in its box, the legs follow the closed-form IK
    page.get_by_role("tab", name="IK").click()
    x = np.real(s.x).copy()
    type_number(page, "z", round(float(x[0]) + 0.1, 3))
    assert wait_for(lambda: np.real(s.x)[0] == pytest.approx(round(float(x[0]) + 0.1, 3)), 60)
    assert np.allclose(s.q, K.inverse(s.g.g, np.real(s.x)), atol=1e-9)
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-5)
    # the drag handle sits on the platform, slides along the guide only, turns
    page.get_by_label("Drag the platform", exact=True).check()
    assert wait_for(lambda: s._drag_handle is not None)
    pos, _ = s.robot.ee_frame(s.g, np.real(s.x))
    assert np.allclose(s._drag_handle.position, pos, atol=1e-6) and pos[:2] == pytest.approx([0, 0])
    assert tuple(s._drag_handle.active_axes) == (False, False, True)
    page.get_by_label("Drag the platform", exact=True).uncheck()
    assert wait_for(lambda: s._drag_handle is None)
    # the slice of the singularity surface draws once shown
    panel = _panel(s, "TriceptPanel")
    choose_view(tab, panel.slice.board.title)
    assert wait_for(lambda: panel.slice._drawn is not None, 60) and panel.slice.worker.wait_idle(60)
    assert "parallel-singularity arcs" in panel.slice.info.content
    assert "marker/special0" in panel.slice.board._nodes
    # the special-points tab: go to λππ, eight modes coincide at z = 0
    page.get_by_role("tab", name="Special points").click()
    assert wait_for(lambda: "λππ" in panel.table.content)
    choose(page, "Special point", "λππ")
    page.get_by_role("button", name="Go to this point (FK)").click()
    sp = s.robot.special_singularities(s.g)
    assert wait_for(lambda: np.allclose(s.q, sp.joints[3]), 60)
    assert wait_for(lambda: int(s.fk.multiplicity.max()) == 8, 60)
    # geometry edited in the page: the base joint A1 moves in the scene
    page.get_by_role("tab", name="Geometry").click()
    type_number(page, "a1x [u]", 0.2)
    assert wait_for(lambda: s.g.a1x == 0.2, 60)
    assert wait_for(lambda: np.allclose(drawn_robot(s), expected_robot(s), atol=1e-5), 60)


@pytest.mark.parametrize("kind", ["4bar", "2ups-u"])
def test_drag_handle_of_the_fourbar_and_the_2upsu(open_lab, kind):
    """The "Drag the platform" box puts a turning gizmo on the four-bar's output link (at its
    pivot) and on the 2UPS-U's mobile body, turning only (what a turn does is tested in
    tests/robots/test_drag_handles.py)."""
    tab = open_lab(kind)
    page, s = tab.page, tab.s
    page.get_by_role("tab", name="IK").click()
    page.get_by_label("Drag the platform", exact=True).check()
    assert wait_for(lambda: s._drag_handle is not None, 60)
    h = s._drag_handle
    pos, wxyz = s.robot.ee_frame(s.g, np.real(s.x))
    assert np.allclose(h.position, pos, atol=1e-6) and np.allclose(h.wxyz, wxyz, atol=1e-6)
    assert tuple(h.active_axes) == (False, False, False) and not h.disable_rotations
    page.get_by_label("Drag the platform", exact=True).uncheck()
    assert wait_for(lambda: s._drag_handle is None, 60)
