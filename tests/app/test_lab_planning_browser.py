"""The Planning tab in a real headless Chromium (thesis 4.4.6, figs. 4.12-4.13): on the 5R,
clicks on the planning board set the start and the goal of fig. 4.12, the naive path is
drawn broken where the robot cannot be assembled and Play shows the robot broken (red), the
A* path plays through without a break; on the 3RRR the nonsingular mode change is planned
around a cusp, marked on the board, and playing it leaves the robot in the other mode."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import board_world, choose, choose_view, click_world, wait_for

from app.lab.panels import planning
from app.lab.panels.planning import BROKEN, CUSP_COLOR

pytestmark = pytest.mark.browser

START = np.array([0.27410391, 2.73364066])
GOAL = np.array([1.98456641, -3.12438615])
SHOTS = os.environ.get("PAROLAB_PLANNING_SHOTS")  # a directory: save the screenshots there


def _panel(s):
    return next(p for p in s.panels if type(p).__name__ == "PlanningPanel")


def _idle(panel) -> bool:
    return panel.worker.wait_idle(120)


def _spy_frames(s) -> tuple[list[bool], list[bool]]:
    """Per frame the session is asked to draw from now on (every frame of a playback, none
    missed between two polls; the player sets the joints, then the highlight, then resets
    the highlight once at the end): whether it is drawn broken (red), and whether the
    session's own FK has the selected solution real."""
    broken: list[bool] = []
    assembled: list[bool] = []
    draw = s.set_highlight

    def spy(names: set[str]) -> None:
        broken.append(bool(names))
        assembled.append(bool(s.fk.real[s.order[s.selected]]))
        draw(names)

    s.set_highlight = spy
    return broken, assembled


@pytest.mark.timeout(300)  # two playbacks on a loaded 2-core machine
def test_5r_naive_breaks_astar_plays_through(open_lab, monkeypatch):
    tab = open_lab("5r", viewport=(1400, 900))
    page, s = tab.page, tab.s
    panel = _panel(s)
    assert "planning" in s.boards and _idle(panel)
    board = s.boards["planning"]
    choose_view(tab, board.title)
    page.get_by_role("tab", name="Planning").click()
    span = board.xrange[1] - board.xrange[0]
    # click the start, then the goal, of fig. 4.12 on the joint plane
    choose(page, "Click sets", "start")
    assert wait_for(lambda: panel.click_sets.value == "start")
    assert click_world(
        tab, board_world(board, START), lambda: np.allclose(panel.start, START, atol=0.02 * span)
    )
    choose(page, "Click sets", "goal")
    assert wait_for(lambda: panel.click_sets.value == "goal")
    assert click_world(tab, board_world(board, GOAL), lambda: np.allclose(panel.goal, GOAL, atol=0.02 * span))
    assert wait_for(lambda: panel.naive is not None and np.allclose(panel.naive.joints[-1], panel.goal), 60)
    assert _idle(panel)
    naive, astar = panel.naive, panel.astar
    assert naive.unassemblable_fraction > 0.05 and not naive.feasible
    assert astar.feasible and astar.min_det >= astar.clearance
    # the board draws the naive path partly in red (broken) and the A* path
    colors = np.asarray(board._nodes["curve/naive"].colors).reshape(-1, 3)
    assert (colors == BROKEN).all(axis=-1).any() and not (colors == BROKEN).all(axis=-1).all()
    assert board._nodes["curve/astar"].visible
    assert "| feasible | no | yes |" in panel.result.content
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, "5r-planning-desktop.png"))
    # Play the naive path (in 2 s, not the student's 8: every frame shown is checked, here and
    # for the A* path): the robot is drawn broken (all red) while it cannot be assembled
    monkeypatch.setattr(planning, "PLAY_SECONDS", 2.0)
    frames, assembled = _spy_frames(s)
    page.get_by_role("button", name="Play naive path").click()

    def broken_seen() -> bool:
        if SHOTS and s.highlight and not os.path.exists(os.path.join(SHOTS, "5r-planning-broken.png")):
            page.screenshot(path=os.path.join(SHOTS, "5r-planning-broken.png"))
        return any(frames)

    assert wait_for(broken_seen, 60, 0.02)
    assert wait_for(lambda: not panel._player.is_alive(), 60)
    assert not s.highlight and not all(frames[:-1])  # broken only part of the way
    # Play the A* path (its own clearance is asserted above): never broken, ends at the goal in
    # the start's mode
    frames.clear()
    assembled.clear()
    page.get_by_role("button", name="Play A* path").click()
    assert wait_for(lambda: bool(frames) and not panel._player.is_alive(), 60)
    assert len(frames) > 10 and not any(frames)
    assert all(assembled)
    assert np.allclose(s.q, s.robot.wrap_joints(s.g, panel.goal), atol=1e-6)
    assert np.allclose(np.real(s.x), astar.goal.pose, atol=1e-6)


@pytest.mark.timeout(300)  # two cold 128^2 lattices of the 3RRR sextic and its cusps
def test_3rrr_nonsingular_mode_change_around_a_cusp(open_lab, monkeypatch):
    tab = open_lab("3rrr", viewport=(1400, 900))
    page, s = tab.page, tab.s
    panel = _panel(s)
    assert _idle(panel)
    q0 = np.array([0.0, 2.77950245, -0.78917059])
    s.set_joints(q0)
    s.select(int(np.flatnonzero(s.order == 0)[0]))  # the FK solution 0 at q0
    assert wait_for(lambda: s.order[s.selected] == 0)
    choose_view(tab, panel.board.title)  # the panel plans (and draws) while its board is shown
    page.get_by_role("tab", name="Planning").click()
    page.get_by_role("button", name="Start = current robot").click()
    assert wait_for(lambda: np.allclose(panel.start, q0) and panel.start_mode == 0)
    page.get_by_label("Nonsingular mode change (around a cusp)").check()
    assert wait_for(lambda: panel.goal_mode is not None and np.allclose(panel.goal, q0))
    assert wait_for(lambda: panel.astar is not None and panel.astar.mode_changed, 180)
    assert _idle(panel)
    astar = panel.astar
    assert astar.feasible and astar.fixed == "alpha1" and len(astar.cusps) == 1
    assert np.allclose(astar.cusps[0], [0.0, 2.5769026, -1.01042453], atol=1e-6)
    assert wait_for(lambda: "marker/cusp0" in panel.board._nodes)
    cusp = panel.board._nodes["marker/cusp0"]
    assert cusp.visible and tuple(cusp.color) == CUSP_COLOR
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, "3rrr-planning-mode-change.png"))
    start_pose = np.real(s.x).copy()
    monkeypatch.setattr(planning, "PLAY_SECONDS", 2.0)  # the end state is what is checked
    frames, _ = _spy_frames(s)
    page.get_by_role("button", name="Play A* path").click()
    assert wait_for(lambda: bool(frames) and not panel._player.is_alive(), 120)
    assert len(frames) > 10 and not any(frames)  # never broken on the way
    # back at the start's joints, in another assembly mode, never broken on the way
    assert np.allclose(s.q, q0, atol=1e-6)
    assert np.allclose(np.real(s.x), astar.goal.pose, atol=1e-6)
    assert not np.allclose(np.real(s.x), start_pose, atol=1e-3)


@pytest.mark.parametrize("viewport", [(1400, 900), (390, 844)], ids=["desktop", "phone"])
def test_planning_view_passes_the_gallery_checks(open_lab, viewport):
    from app.lab import gallery

    tab = open_lab("5r", viewport=viewport)
    page, s = tab.page, tab.s
    panel = _panel(s)
    assert _idle(panel)
    gallery.dismiss_notices(page)
    title = s.boards["planning"].title
    gallery.show(page, s, title)
    assert s.boards["planning"].visible
    assert gallery.check_view(s, *gallery.dom_rects(page)) == []
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, f"5r-planning-{viewport[0]}x{viewport[1]}.png"))


def _ik_nearest(s, point, q_ref):
    """The real IK solution inside the limits at task point ``point`` nearest ``q_ref``."""
    ik = s.robot.ik(s.g, np.asarray(point, dtype=float))
    sols = np.real(ik.joints[ik.within_limits])
    return sols[np.argmin(np.abs(np.angle(np.exp(1j * (sols - q_ref)))).max(axis=-1))]


@pytest.mark.timeout(240)
@pytest.mark.parametrize("viewport", [(1400, 900), (390, 844)], ids=["desktop", "phone"])
def test_5r_clicks_in_the_task_plane_set_start_and_goal_by_ik(open_lab, viewport):
    tab = open_lab("5r", viewport=viewport)
    page, s = tab.page, tab.s
    panel = _panel(s)
    from app.lab import gallery

    gallery.dismiss_notices(page)
    assert panel._task_plane is not None and not panel._task_plane.visible  # not in the Robot view
    gallery.show(page, s, panel.board.title)  # the Planning view
    assert _idle(panel) and panel._task_plane.visible and panel._handles["goal"].visible
    clicks = [("goal", (0.2, 0.5))]  # the phone: the sheet stays collapsed, clicks set the goal
    if not s.mobile:
        page.get_by_role("tab", name="Planning").click()
        clicks.insert(0, ("start", (0.2, 0.7)))
    tol = 0.01 * s.extent  # a pixel of the canvas is ~ 0.003 extent on the phone
    for which, point in clicks:
        if not s.mobile:
            choose(page, "Click sets", which)
        assert wait_for(lambda w=which: panel.click_sets.value == w)
        before = (panel.start if which == "start" else panel.goal).copy()

        def placed(w=which, p=point) -> bool:
            q, mode = (panel.start, panel.start_mode) if w == "start" else (panel.goal, panel.goal_mode)
            if mode is None:
                return False
            fk = s.robot.fk(s.g, q)
            return bool(fk.real[mode] and np.linalg.norm(np.real(fk.pose[mode]) - p) < tol)

        assert click_world(tab, np.array([point[0], point[1], 0.0]), placed)
        q = panel.start if which == "start" else panel.goal
        assert np.allclose(q, _ik_nearest(s, point, before), atol=0.05)  # the working mode kept
    assert _idle(panel)
    # the plan joins the two clicked configurations and its ends sit under the gizmos
    assert np.allclose(panel.astar.start.joints, panel.start) and np.allclose(
        panel.astar.goal.joints, panel.goal
    )
    for which, point in clicks:
        ep = panel.astar.start if which == "start" else panel.astar.goal
        # the plan's end effector is at the clicked point (its assembly mode, not the other)
        assert np.allclose(ep.pose, point, atol=tol)
        assert np.allclose(panel._handles[which].position[:2], ep.pose, atol=1e-6)
    if not s.mobile:  # fig. 4.12 in the task plane: the straight joint line breaks, A* goes round
        assert panel.astar.feasible and not panel.naive.feasible
        assert panel.naive.unassemblable_fraction > 0.3
    if SHOTS:
        page.screenshot(path=os.path.join(SHOTS, f"5r-planning-task-{viewport[0]}x{viewport[1]}.png"))
