"""The Planning tab's first view shows a plan (thesis 4.4.6, fig. 4.13): the default goal of
the 3RRR and the 3RPR (a slice, one joint fixed) is moved from the diagonal guess to the
nearest goal A* joins to the start in its assembly mode. A raw viser tab picks the robot and
the planning view; no browser."""

from __future__ import annotations

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import wait_for

from robots import EndpointSpec


@pytest.mark.parametrize("kind", ["3rrr", "3rpr"])
def test_the_default_goal_is_joined_to_the_start(lab, kind):
    tab = RawTab(lab.port)
    try:
        robot = tab.wait_dropdown("Robot")
        assert wait_for(lambda: len(lab.sessions) == 1 and all(x.panels for x in lab.sessions.values()), 60)
        tab.set_gui_value(robot, kind)
        assert wait_for(
            lambda: (
                len(lab.sessions) == 1
                and all(x.robot.kind == kind and x.panels for x in lab.sessions.values())
            ),
            60,
        )
        (s,) = lab.sessions.values()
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
