"""The Planning tab's first view shows a plan (thesis 4.4.6, fig. 4.13): the default goal of
the 3RRR and the 3RPR (a slice, one joint fixed) is moved from the diagonal guess to the
nearest goal A* joins to the start in its assembly mode. A raw viser tab picks the robot and
the planning view; no browser."""

from __future__ import annotations

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import switch_robot, wait_for

from robots import EndpointSpec


def _planning_view(lab, tab, kind):
    """The tab on ``kind``'s Planning view, its first plan drawn: (session, panel)."""
    s = switch_robot(lab, tab, kind)
    panel = next(p for p in s.panels if type(p).__name__ == "PlanningPanel")
    tab.set_gui_value(tab.wait_dropdown("View"), s.boards["planning"].title)
    assert wait_for(lambda: panel.astar is not None, 120) and panel.worker.wait_idle(120)
    return s, panel


def _click_plane(tab, s, origin, direction):
    """The viser click message a browser sends for a click on the task plane."""
    tab.send(
        {
            "type": "SceneNodeClickMessage",
            "name": "/planning/task_plane",
            "instance_index": None,
            "ray_origin": origin,
            "ray_direction": direction,
            "screen_pos": (0.5, 0.5),
            "modifier": None,
            "owner": str(s.client.client_id),  # the tab's own scene holds the plane
        }
    )


@pytest.mark.parametrize("kind", ["3rrr", "3rpr"])
def test_the_default_goal_is_joined_to_the_start(lab, kind):
    tab = RawTab(lab.port)
    try:
        s = switch_robot(lab, tab, kind)
        panel = next(p for p in s.panels if type(p).__name__ == "PlanningPanel")
        guess = panel.goal.copy()
        assert panel.astar is None  # nothing is planned before the view is shown
        tab.set_gui_value(tab.wait_dropdown("View"), s.boards["planning"].title)
        assert wait_for(lambda: panel.astar is not None, 120) and panel.worker.wait_idle(120)
        astar, naive = panel.astar, panel.naive
        assert astar.feasible and astar.reason is None and astar.min_det >= astar.clearance
        # the plan runs in the slice, from the start to the (moved) goal, in the start's mode
        f = panel.fixed
        assert np.allclose(astar.joints[:, f], panel.start[f])
        assert np.allclose(astar.joints[0], panel.start)
        assert np.allclose(s.robot.wrap_joints(s.g, astar.joints[-1]), s.robot.wrap_joints(s.g, panel.goal))
        assert np.sign(astar.goal.det) == np.sign(astar.start.det)
        assert abs(astar.goal.det) >= 4 * astar.clearance
        lo, hi = s.robot.joint_limits(s.g)
        free = panel.free
        assert np.linalg.norm((panel.goal - panel.start)[free] / (hi - lo)[free]) > 0.05  # a real move
        # on the 3RRR the guess itself is not joinable (the tab opened on "A* found no path")
        start = EndpointSpec(joints=panel.start, assembly_mode=panel.start_mode)
        fixed = s.robot.joint_names[f]
        to_guess = s.robot.plan(s.g, start, EndpointSpec(joints=guess), fixed=fixed)
        assert to_guess.feasible == (kind == "3rpr")
        assert naive is not None and np.allclose(naive.joints[-1], panel.goal)
    finally:
        tab.close()


def test_3rrr_task_plane_click_sets_the_goal_on_the_slice(lab):
    """A click on the task plane (the viser click message a browser sends) moves the goal to
    the clicked point on the slice: the fixed joint keeps the start's value, the platform
    turns instead; a point out of reach leaves the goal where it was."""
    tab = RawTab(lab.port)
    try:
        s, panel = _planning_view(lab, tab, "3rrr")
        assert panel.click_sets.value == "goal" and panel._task_plane is not None
        x0 = panel._pose("start")
        point = np.array([x0[0] + 0.02, x0[1] - 0.01])

        def click(p: np.ndarray) -> None:
            _click_plane(tab, s, (float(p[0]), float(p[1]), 1.0), (0.0, 0.0, -1.0))

        old = panel.astar
        click(point)
        assert wait_for(lambda: panel.astar is not old, 60) and panel.worker.wait_idle(120)
        f = panel.fixed
        assert panel.goal[f] == panel.start[f]
        goal = panel.astar.goal
        assert np.allclose(goal.pose[:2], point, atol=1e-9) and np.allclose(goal.joints, panel.goal)
        assert abs(goal.pose[2] - x0[2]) > 1e-3  # turned to stay on the slice
        before = panel.goal.copy()
        click(np.array([x0[0] + 5.0, x0[1] + 5.0]))
        assert wait_for(lambda: "no orientation puts the goal there" in s.status_md.content, 30)
        assert np.array_equal(panel.goal, before)
    finally:
        tab.close()


def test_delta_pick_plane_click_sets_the_goal_at_the_end_effector_height(lab):
    """The Delta translates in x, y, z: a click on its pick plane (the horizontal plane
    through the goal's end effector, the viser click message a browser sends) moves the goal
    to the clicked (x, y) at the same height; the goal leaves the board's slice, so A* plans
    on the whole 3-joint lattice, and reaches it. The gizmos drag in all three axes."""
    tab = RawTab(lab.port)
    try:
        s, panel = _planning_view(lab, tab, "delta")
        plane = panel._task_plane
        assert panel.click_sets.value == "goal" and plane is not None and plane.visible
        assert all(h.active_axes == (True, True, True) for h in panel._handles.values())
        z = float(s.robot.ee_frame(s.g, panel._pose("goal"))[0][2])
        assert abs(plane.position[2] - z) < 0.01 * s.extent  # the plane is at the goal's height
        point = np.array([0.05, -0.03, z])
        old = panel.astar
        _click_plane(tab, s, (float(point[0]) - 0.1, float(point[1]), z + 1.0), (0.1, 0.0, -1.0))
        assert wait_for(lambda: panel.astar is not old, 60) and panel.worker.wait_idle(120)
        astar = panel.astar
        ee = s.robot.ee_frame(s.g, astar.goal.pose)[0]
        assert np.allclose(ee, point, atol=1e-9) and np.allclose(astar.goal.joints, panel.goal)
        assert panel.goal[panel.fixed] != panel.start[panel.fixed] and astar.fixed is None
        assert astar.feasible and astar.min_det >= astar.clearance
        assert np.allclose(astar.joints[-1], panel.goal) and "whole 3-joint lattice" in panel.result.content
        assert np.allclose(panel._handles["goal"].position, point, atol=1e-6)
        # a drag of the goal's gizmo along z (the message a browser sends) changes the height
        lifted = point + np.array([0.0, 0.0, 0.05])
        old = panel.astar
        tab.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/planning/goal_handle",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": tuple(float(v) for v in lifted),
                "owner": str(s.client.client_id),
            }
        )
        assert wait_for(lambda: panel.astar is not old, 60) and panel.worker.wait_idle(120)
        assert np.allclose(s.robot.ee_frame(s.g, panel.astar.goal.pose)[0], lifted, atol=1e-9)
        assert abs(plane.position[2] - lifted[2]) < 0.01 * s.extent  # the plane follows the goal
    finally:
        tab.close()
