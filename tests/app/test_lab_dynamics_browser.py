"""The 5R's Dynamics tab in a real headless Chromium (thesis 4.4.7, fig. 4.14): from the
page, start the simulation at (theta1, theta2) = (0, pi), click a reference outside the
singularity locus, and watch the robot reflect at the locus: the trajectory is drawn in
both modes' colours, the mode button changes colour, the effort chart saturates, the drawn
robot is the simulated assembly mode; Pause hands the joint-space click back to the FK."""

from __future__ import annotations

import math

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

from app.lab.panels.dynamics import MODE_BUTTON, MODE_COLORS

pytestmark = pytest.mark.browser

F = np.array([2.0, 2.0 - math.pi])  # outside the region enclosed by the locus (fig. 4.14b)


def _panel(s):
    return next(p for p in s.panels if type(p).__name__ == "DynamicsPanel")


@pytest.mark.parametrize("viewport", [(1400, 900)], ids=["desktop"])
def test_outside_reference_reflects_at_the_locus(open_lab, viewport):
    tab = open_lab("5r", viewport=viewport)
    page, s = tab.page, tab.s
    set_slider(page, "theta1 [rad]", 0.0)
    set_slider(page, "theta2 [rad]", 3.141)
    assert wait_for(lambda: np.allclose(s.q, [0.0, 3.141]))
    below = next(lab for lab in s.real_labels if s.fk.pose[s.order[lab], 1].real < 0)
    choose(page, "Assembly mode", s.solution_label(below))
    assert wait_for(lambda: s.selected == below)
    joints = s.boards["joints"]
    choose_view(tab, joints.title)
    page.get_by_role("tab", name="Dynamics").click()
    panel = _panel(s)
    page.get_by_role("button", name="Start").click()
    assert wait_for(lambda: panel.sim is not None and panel._running.is_set(), 30)
    start_mode = panel.sim.model.mode(panel.sim.q)
    assert start_mode == 0  # P below B1 -> B2 (left of it): det J > 0
    assert click_world(tab, board_world(joints, F), lambda: np.allclose(panel.sim.reference, F, atol=0.05))
    # the effort chart shows the trail's last TRAIL samples: watch it while the run goes on (the
    # saturation after the click can scroll out of the chart before a Pause lands on a loaded
    # machine: the chart held 18.99 N m at Pause in a -n 2 run)
    saturated: list[float] = []

    def charted_saturation_and_two_reflections() -> bool:
        data = panel.plot.data
        if len(data) > 1:
            saturated.append(float(np.abs(np.concatenate([np.asarray(d) for d in data[1:]])).max()))
        return panel.reflections >= 2 and max(saturated, default=0.0) == pytest.approx(20.0)

    assert wait_for(charted_saturation_and_two_reflections, 120), (
        panel.reflections,
        max(saturated, default=0.0),
    )
    page.get_by_role("button", name="Pause").click()
    assert wait_for(lambda: not panel._running.is_set(), 10)
    # a frame under way when Pause arrived still lands: then the drawing is the simulation's
    sim = panel.sim
    assert wait_for(lambda: np.allclose(np.real(s.x), sim.model.pose(sim.q), atol=1e-6), 10)
    # the trail shows both assembly modes, each in its colour
    trail = joints._nodes["curve/dyn-trail"]
    colors = {tuple(int(c) for c in rgb) for rgb in np.asarray(trail.colors).reshape(-1, 3)}
    assert set(MODE_COLORS) <= colors
    # the trajectory never leaves the region the robot can be assembled in
    theta = np.array(panel._trail)[:, 1:3]
    from kinematics import fivebar as K

    b1, b2 = K.elbows(s.g.g, theta)
    assert np.hypot(*(b2 - b1).T).max() <= s.g.l2 + s.g.l3 + 1e-9  # at most on the locus
    # the mode button wears the current mode's colour; the effort chart stays within the saturation
    mode = panel.sim.model.mode(panel.sim.q)
    assert panel.mode_button.color == MODE_BUTTON[mode]
    tau = np.concatenate([np.asarray(panel.plot.data[1]), np.asarray(panel.plot.data[2])])
    assert np.abs(tau).max() <= 20.0 + 1e-9  # never beyond the saturation
    # the drawn robot is the simulated configuration (its P, its assembly mode)
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-6)
    assert "reflections" in panel.info.content and "fps" in panel.info.content
    # paused: a click in the joint space runs the FK there again
    inside = np.array([0.6, -2.4])
    assert click_world(tab, board_world(joints, inside), lambda: np.allclose(s.q, inside, atol=0.05))
    assert wait_for(lambda: panel.sim is None)  # moving the robot resets the simulation


#: a 3-joint robot's start (its home) and a step reference where it cannot be assembled
#: (the cases of tests/robots/test_robot_dynamics.py)
THREE_JOINT = {
    "3rrr": np.array([1.77776287, -2.39077509, 1.07944206]),
    "delta": np.array([-2.603, -1.654, 0.5]),
}


@pytest.mark.parametrize("kind", sorted(THREE_JOINT))
def test_a_3_joint_robot_reflects_at_its_singularity(open_lab, kind):
    """The Dynamics tab of the 3RRR and the Delta: the board of the first two joints (the
    third joint's reference is a slider), a reference clicked where the robot cannot be
    assembled, reflections with the mode colour changing, three effort series."""
    tab = open_lab(kind, viewport=(1400, 900))
    page, s = tab.page, tab.s
    panel = _panel(s)
    board = s.boards["dynamics"]
    assert board.title == "Dynamics: joint space" and "joints" not in s.boards
    choose_view(tab, board.title)
    assert wait_for(lambda: "curve/sing-parallel" in board._nodes)  # the slice's singularities
    page.get_by_role("tab", name="Dynamics").click()
    outside = THREE_JOINT[kind]
    set_slider(page, f"reference {s.robot.joint_names[2]} [rad]", float(outside[2]))
    assert wait_for(lambda: abs(panel.third.value - outside[2]) < 1e-6)
    page.get_by_role("button", name="Start").click()
    assert wait_for(lambda: panel.sim is not None and panel._running.is_set(), 30)
    assert click_world(
        tab, board_world(board, outside[:2]), lambda: np.allclose(panel.sim.reference, outside, atol=0.05)
    )
    assert wait_for(lambda: panel.reflections >= 1, 120)
    page.get_by_role("button", name="Pause").click()
    assert wait_for(lambda: not panel._running.is_set(), 10)
    trail = board._nodes["curve/dyn-trail"]
    colors = {tuple(int(c) for c in rgb) for rgb in np.asarray(trail.colors).reshape(-1, 3)}
    assert set(MODE_COLORS) <= colors
    assert len(panel.plot.data) == 4 and len(panel.plot.data[3]) > 10
    assert panel.mode_button.color == MODE_BUTTON[panel.sim.model.mode(panel.sim.q)]
    assert np.allclose(drawn_robot(s), expected_robot(s), atol=1e-6)
