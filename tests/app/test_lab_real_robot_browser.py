"""The lab's "Real robot" panel in a real headless Chromium, against the emulator on a
pty: lease, arm, the measured ghost, send the simulated configuration, hold-to-move jog,
PID gains, and the always-visible STOP button."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import choose, free_port, set_slider, type_number, type_text, wait_for

import robots
from app.hardware.driver import HardwareSet
from app.lab.panels.real_robot import RealRobotPanel
from app.settings import Settings

pytestmark = pytest.mark.browser
ROOT = Path(__file__).resolve().parents[2]
TOKEN = "lab-token-of-16-chars-or-more"
KIND = "5r" if "5r" in robots.REGISTRY else next(iter(robots.REGISTRY))


@pytest.fixture
def rig(tmp_path):
    """Emulator on a pty + a connected link + a lab server that knows about it."""
    from app.lab.server import LabServer

    link_path = tmp_path / "robot"
    emu = subprocess.Popen(
        [sys.executable, "-m", "app.hardware.emulator", "--robot", KIND, "--link", str(link_path)],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert emu.stdout.readline().startswith("PTY ")
    hw = HardwareSet([f"bench={link_path}"], token=TOKEN)
    hw.start()
    settings = Settings(hardware_token=TOKEN, camera="http://127.0.0.1:9/stream.mjpg")
    lab = LabServer("127.0.0.1", free_port(), settings=settings, kind=KIND)
    lab.services["hardware"] = hw
    try:
        assert wait_for(lambda: hw.links["bench"].state().connected, 20)
        yield lab, hw.links["bench"]
    finally:
        lab.stop()
        hw.close()
        emu.terminate()  # the emulator removes its link on SIGTERM
        emu.wait(5)


def _fresh_states(link, n: int = 3) -> bool:
    """Wait until the controller has reported ``n`` new states (about 0.1 s apart)."""
    seen = [link.state().updated]

    def more() -> bool:
        u = link.state().updated
        if u != seen[-1]:
            seen.append(u)
        return len(seen) > n

    return wait_for(more, 15, 0.02)


def test_real_robot_panel(open_lab, rig):
    lab, link = rig
    tab = open_lab(KIND, (1280, 900), server=lab)
    page, s = tab.page, tab.s
    (panel,) = [p for p in s.panels if isinstance(p, RealRobotPanel)]
    page.get_by_role("button", name="STOP real robot").wait_for()
    page.get_by_role("tab", name="Real robot").click()
    assert page.locator('img[alt="camera"][src="http://127.0.0.1:9/stream.mjpg"]').count() == 1
    # without the token nothing is controlled
    page.get_by_role("button", name="Take lease").click()
    page.get_by_text("Control needs the server's hardware token").first.wait_for()
    assert panel.lease is None and not link.lease_info()["held"]
    type_text(page, "Token", TOKEN)
    assert wait_for(lambda: panel.token_text.value == TOKEN)
    page.get_by_role("button", name="Take lease").click()
    page.get_by_role("button", name="Release lease").wait_for()
    assert panel.lease is not None and link.lease_info()["held"]
    page.get_by_role("button", name="Arm (clear the stop)").click()
    assert wait_for(lambda: link.state().armed, 15)
    # the measured robot is drawn as a ghost
    assert wait_for(lambda: panel._ghost is not None, 15)
    # send the simulated configuration: move the first joint's slider, then send
    names = list(s.robot.joint_names)
    lo, hi = s.robot.joint_limits(s.g)
    q0 = float(s.q[0])
    q_new = round(q0 + 0.05 * (hi[0] - lo[0]) * (1 if q0 < 0.5 * (lo[0] + hi[0]) else -1), 3)
    page.get_by_role("tab", name="FK").click()
    set_slider(page, s.joint_sliders[0].label, q_new)
    assert wait_for(lambda: s.q[0] == pytest.approx(q_new))
    page.get_by_role("tab", name="Real robot").click()
    page.get_by_role("button", name="Send simulated configuration").click()
    assert wait_for(lambda: abs(link.state().joints[names[0]] - q_new) < 1e-3, 20)
    # hold-to-move: pressing "Jog +" moves joint 0 up while held, and it stops after release
    choose(page, "Joint (jog, PID)", names[0])
    before = link.state().joints[names[0]]
    button = page.get_by_role("button", name="Jog + (hold)")
    button.scroll_into_view_if_needed()
    box = button.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    assert wait_for(lambda: link.state().joints[names[0]] > before + 1e-3, 15)
    page.mouse.up()
    # released = stopped: the joint reaches the last jog target, which then stays put
    assert wait_for(lambda: abs(link.state().joints[names[0]] - link.state().target[names[0]]) < 1e-3, 15), (
        link.state(),
        before,
    )
    target = link.state().target[names[0]]
    assert _fresh_states(link)
    assert link.state().target[names[0]] == target
    assert link.state().joints[names[0]] == pytest.approx(target, abs=1e-3)
    # PID gains round-trip through the controller, typed and read back on the page
    for label, v in (("kp", 7.5), ("ki", 0.25), ("kd", 0.0)):
        type_number(page, label, v)
    assert wait_for(lambda: (panel.kp.value, panel.ki.value, panel.kd.value) == (7.5, 0.25, 0.0))
    page.get_by_role("button", name="Apply gains").click()
    assert wait_for(lambda: link.pid(0) == pytest.approx((7.5, 0.25, 0.0)), 15)
    type_number(page, "kp", 0.0)
    assert wait_for(lambda: panel.kp.value == 0.0)
    page.get_by_role("button", name="Read gains").click()
    assert wait_for(lambda: page.get_by_label("kp", exact=True).input_value() == "7.5", 15)
    # the big STOP button works from the browser, for anyone
    page.get_by_role("button", name="STOP real robot").click()
    assert wait_for(lambda: not link.state().armed and link.state().fault == "STOP", 15)
    # closing the tab releases the lease
    page.close()
    assert wait_for(lambda: not link.lease_info()["held"], 15)
    assert np.isfinite(list(link.state().joints.values())).all()
