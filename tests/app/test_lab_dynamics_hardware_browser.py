"""The Dynamics tab with a real robot connected (the emulator on a pty): with the lease taken
and the robot armed in the Real robot tab, a step reference set in the Dynamics tab is also
sent to the robot, and its measured joints are drawn in the joint plane over the simulated
trajectory."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import choose_view, type_text, wait_for
from test_lab_real_robot_browser import KIND, TOKEN, rig  # noqa: F401 (the fixture)

from app.lab.panels.dynamics import MEASURED_COLOR
from app.lab.panels.real_robot import RealRobotPanel

pytestmark = pytest.mark.browser


def test_references_go_to_the_real_robot(open_lab, rig):  # noqa: F811
    assert KIND == "5r"  # the emulated robot is the 5R, whose joint plane the tab uses
    lab, link = rig
    tab = open_lab(KIND, (1400, 900), server=lab)
    page, s = tab.page, tab.s
    (real,) = [p for p in s.panels if isinstance(p, RealRobotPanel)]
    dyn = next(p for p in s.panels if type(p).__name__ == "DynamicsPanel")
    notices: list[str] = []
    shown = s.notify
    s.notify = lambda m: (notices.append(m), shown(m))
    assert dyn.real is real and dyn.to_robot.visible
    page.get_by_role("tab", name="Real robot").click()
    type_text(page, "Token", TOKEN)
    assert wait_for(lambda: real.token_text.value == TOKEN)
    page.get_by_role("button", name="Take lease").click()
    page.get_by_role("button", name="Release lease").wait_for()
    page.get_by_role("button", name="Arm (clear the stop)").click()
    assert wait_for(lambda: link.state().armed, 15)
    page.get_by_role("tab", name="Dynamics").click()
    page.get_by_text("Send the references to the real robot").click()
    assert wait_for(lambda: dyn.to_robot.value)
    page.get_by_role("button", name="Start").click()
    assert wait_for(lambda: dyn._running.is_set(), 30)
    ref = np.array(s.q) + np.array([0.1, -0.1])
    dyn.set_reference(ref)  # what a click in the joint plane calls (clicked in test_lab_dynamics_browser)
    names = list(s.robot.joint_names)
    assert wait_for(lambda: np.allclose([link.state().target[n] for n in names], ref, atol=1e-6), 15), (
        notices,
        link.state(),
        real.lease,
    )
    assert wait_for(lambda: np.allclose([link.state().joints[n] for n in names], ref, atol=1e-3), 30)
    # the measured joints are drawn over the simulated trajectory, in their own colour (on the
    # joint-space board, which draws once it is shown)
    choose_view(tab, "Joint space")
    assert wait_for(lambda: "curve/dyn-measured" in s.boards["joints"]._nodes, 15)
    node = s.boards["joints"]._nodes["curve/dyn-measured"]
    assert tuple(int(c) for c in np.asarray(node.colors).reshape(-1, 3)[0]) == MEASURED_COLOR
    assert wait_for(lambda: np.abs(np.array(dyn._measured)[-1] - ref).max() < 2e-3, 15)
    page.get_by_role("button", name="Pause").click()
