"""The delta and stewart labs in a real headless Chromium, driven from the page: a joint
slider moves the drawn robot in 3D, another assembly mode is drawn from the list, a click in
the joint-space slice runs the FK (fig. 4.10d), and (Stewart) a typed pose with interfering
legs turns them red and the joint table edits the design."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import (
    board_world,
    caught_up,
    choose,
    choose_view,
    click_world,
    drawn_robot,
    expected_robot,
    set_slider,
    type_number,
    wait_for,
)

pytestmark = pytest.mark.browser

#: kind -> (first joint slider's label, boards its panels add)
ROBOTS = {
    "delta": ("theta1 [rad]", {"complex", "slice", "workspace"}),
    "stewart": ("rho1 [m]", {"complex", "slice", "workspace"}),
}


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


@pytest.mark.parametrize("kind", list(ROBOTS))
def test_slider_and_assembly_mode(open_lab, kind):
    tab = open_lab(kind)
    page, s = tab.page, tab.s
    label, boards = ROBOTS[kind]
    assert boards <= set(s.boards)
    assert not s.robot.planar
    q0 = s.q.copy()
    drawn0 = drawn_robot(s)
    lo, hi = s.robot.joint_limits(s.g)
    q_new = round(float(q0[0] + 0.02 * (hi[0] - lo[0])), 3)  # on a 0.001 slider step
    set_slider(page, label, q_new)
    assert wait_for(lambda: s.q[0] == pytest.approx(q_new), 60)
    assert np.array_equal(s.q[1:], q0[1:])
    fk = s.robot.fk(s.g, s.q)
    drawn1 = drawn_robot(s)
    assert not np.allclose(drawn1, drawn0, atol=1e-5)
    assert any(np.allclose(drawn1, expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    # another real assembly mode from the list: drawn in that posture
    real = s.real_labels
    assert len(real) >= 2
    target = next(lab_ for lab_ in real if lab_ != s.selected)
    choose(page, "Assembly mode", s.solution_label(target))
    assert wait_for(lambda: s.selected == target, 60)
    assert np.allclose(drawn_robot(s), expected_robot(s, fk.pose[s.order[target]]), atol=1e-5)
    assert not np.allclose(drawn_robot(s), drawn1, atol=1e-5)


def test_delta_slice_click_runs_the_fk(open_lab):
    tab = open_lab("delta")
    s = tab.s
    panel = _panel(s, "DeltaPanel")
    sl = panel.slice
    assert sl._drawn is None  # a hidden slice is not computed
    choose_view(tab, sl.board.title)
    assert wait_for(lambda: sl._drawn is not None, 60) and sl.worker.wait_idle(60)
    assert sl._drawn[0] == 2 and sl._drawn[1] == pytest.approx(s.q[2])
    assert panel.ws_worker.wait_idle(60)
    assert "reachable" in panel.ws_info.content
    uv = np.array([0.3, 0.9])
    span = sl.board.xrange[1] - sl.board.xrange[0]
    before = s.q.copy()
    assert click_world(tab, board_world(sl.board, uv), lambda: not np.array_equal(s.q, before))
    assert np.allclose(s.q[:2], uv, atol=0.02 * span) and s.q[2] == pytest.approx(sl.value)
    assert s.fk.real.any()
    fk = s.robot.fk(s.g, s.q)
    assert any(np.allclose(drawn_robot(s), expected_robot(s, x), atol=1e-5) for x in fk.pose[fk.real])
    # theta1 picked in the Slice tab's "Fixed joint" menu: the slice theta1 = its current value
    tab.page.get_by_role("tab", name="Slice", exact=True).click()
    name = s.robot.joint_names[0]
    choose(tab.page, "Fixed joint", name)
    assert wait_for(lambda: sl._drawn is not None and sl._drawn[0] == 0, 60), sl.info.content
    assert sl._drawn[1] == pytest.approx(s.q[0]) and sl.info.content.startswith(f"{name} = ")
    assert (sl.board.xlabel, sl.board.ylabel) == ("theta2 [rad]", "theta3 [rad]")  # the plane drawn


def _type_pose(page, s, values: dict[str, float]) -> None:
    """Type pose values one box at a time, each once the server has received the previous one
    (the page's GUI messages share one throttle that keeps only the newest), read it and
    redrawn. A Stewart pose always has its IK, so every new value redraws."""
    redraws = [0]
    s.on_change(lambda _changed: redraws.__setitem__(0, redraws[0] + 1))
    names = list(s.robot.pose_names)
    for name, v in values.items():
        i = names.index(name)
        if s.pose_numbers[i].value == v:
            continue  # the same value sends no update
        count, edits = redraws[0], s.typed_pose.edits()[i]
        type_number(page, name, v)

        def read(i: int = i, count: int = count, edits: int = edits) -> bool:
            return s.typed_pose.edits()[i] > edits and i not in s.typed_pose.pending() and redraws[0] > count

        assert wait_for(read, 90), name
        # the solve's write-back of the other boxes is queued on viser's event loop after the
        # redraw: wait until the page shows it, or the next box may be typed with the value the
        # write-back then puts there (no change, no update sent) and wait for an edit forever
        caught_up(page, s.client)


def _vector_row(page, label: str):
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class, 'mantine-Flex-root')][1]"
        "//input"
    )


def test_stewart_collisions_red_and_joint_table(open_lab):
    tab = open_lab("stewart")
    page, s = tab.page, tab.s
    panel = _panel(s, "StewartPanel")
    assert panel.slice_info.content == ""  # hidden slices are not computed
    assert not panel.slice_board.visible and not panel.ws_board.visible
    assert s.highlight == set() and "none" in panel.collision_md.content
    colors0 = {k: np.array(h.colors) for k, h in s._drawing._segments.items()}
    # the example pose of 7.3.1 (x = 0.3, alpha = 0.63) typed in the IK tab (rho1 stops at its
    # lower limit): the inner legs interfere and are drawn red
    page.get_by_role("tab", name="IK").click()
    _type_pose(page, s, {"x": 0.3, "y": -0.1, "z": 0.6, "alpha": 0.63, "beta": 0.0, "gamma": 0.0})
    assert wait_for(lambda: s.highlight == {"leg2", "leg4", "leg6"}, 60)
    assert "leg2–leg4" in panel.collision_md.content
    red = np.array((230, 20, 20))
    changed = [k for k, h in s._drawing._segments.items() if not np.array_equal(h.colors, colors0[k])]
    assert changed and any((np.asarray(s._drawing._segments[k].colors) == red).all(-1).any() for k in changed)
    # the platform pushed into the base: both discs get the red overlay, which goes away again
    _type_pose(page, s, {"x": 0.0, "y": 0.0, "alpha": 0.0, "gamma": 0.5, "z": 0.02})
    discs = {"base", "platform"}
    assert wait_for(lambda: discs <= s.highlight and set(panel._red) == discs, 60)
    # every box typed again: z = 0.02 is below the legs' limit (rho 0.35 < 0.55), so the boxes
    # show the pose solved at the clamped legs, whose assembly mode (the tracked one, or the
    # background refresh's) depends on timing; typing z alone kept those other values
    _type_pose(page, s, {"x": 0.0, "y": 0.0, "z": 0.74, "alpha": 0.0, "beta": 0.0, "gamma": 0.5})
    assert wait_for(lambda: s.highlight == set() and panel._red == {}, 60), (
        f"still red: highlight {s.highlight}, overlays {set(panel._red)}, pose {np.real(s.x).round(4)}, "
        f"joints {s.q.round(4)}, typed {[h.value for h in s.pose_numbers]}"
    )
    # the joint table edits the design: a1 moved outward by 1 cm, applied from its button
    page.get_by_role("tab", name="Joints").click()
    a1 = np.array(s.g.a[0])
    box = _vector_row(page, "a1").first
    box.fill(f"{a1[0] + 0.01:.6g}")
    box.press("Enter")
    page.get_by_role("button", name="Apply joint positions").click()
    assert wait_for(lambda: np.allclose(s.g.a[0], a1 + [0.01, 0.0, 0.0]), 60)
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-6)
    # the slices, hidden while the poses were typed (nothing computed for each value), are
    # computed once shown, at the current pose and design
    assert panel.slice_info.content == "" and panel.ws_info.content == ""
    choose_view(tab, "All")
    assert wait_for(lambda: panel.slice_info.content and panel.ws_info.content, 120)
    assert panel.slice_worker.wait_idle(120) and panel.ws_worker.wait_idle(120)
    assert "singular curve" in panel.slice_info.content
    x = np.real(s.x)
    assert "free" in panel.ws_info.content and f"x = {x[0]:+.3f}, α = {x[3]:+.3f}" in panel.ws_info.content
    # turned by gamma = 0.3 (not 0.5) the slice has poses in collision; "Forbid collisions"
    # unticked in the Workspace slice tab: they count as free
    page.get_by_role("tab", name="IK").click()
    _type_pose(page, s, {"gamma": 0.3})
    assert wait_for(lambda: "γ = +0.300: " in panel.ws_info.content, 60), panel.ws_info.content
    assert panel.ws_worker.wait_idle(60)
    free, colliding = map(int, re.search(r"(\d+) free, (\d+) colliding", panel.ws_info.content).groups())
    assert free > 0 and colliding > 0, panel.ws_info.content
    page.get_by_role("tab", name="Workspace slice").click()
    page.get_by_label("Forbid collisions", exact=True).uncheck()
    after = f"{free + colliding} free, 0 colliding"
    assert wait_for(lambda: after in panel.ws_info.content, 60), panel.ws_info.content


def test_stewart_slice_axes_are_chosen_in_the_page(open_lab):
    tab = open_lab("stewart")
    page, s = tab.page, tab.s
    panel = _panel(s, "StewartPanel")
    u, v, w = s.robot.joint_names[:3]
    info = panel.slice_info

    def sliced_along(axis: str, fixed: str) -> bool:  # the info line lists the fixed legs
        return f"{fixed} = " in info.content and f"{axis} = " not in info.content

    choose_view(tab, panel.slice_board.title)  # a shown slice is computed
    assert wait_for(lambda: sliced_along(u, w), 60)
    page.get_by_role("tab", name="Slice", exact=True).click()
    choose(page, "Horizontal", w)
    assert wait_for(lambda: sliced_along(w, u), 60), info.content
    # and rho1 in "Vertical": the plane (rho3, rho1), rho2 fixed
    choose(page, "Vertical", u)
    assert wait_for(lambda: sliced_along(u, v) and f"{w} = " not in info.content, 60), info.content
    assert (panel.slice_board.xlabel, panel.slice_board.ylabel) == (f"{w} [m]", f"{u} [m]")
