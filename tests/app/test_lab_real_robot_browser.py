"""The lab's "Real robot" panel in a real headless Chromium, against the emulator on a
pty: lease, arm, the measured ghost, send the simulated configuration, hold-to-move jog,
PID gains, and the always-visible STOP button."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import free_port, wait_for

import robots
from app.hardware.driver import HardwareSet
from app.lab.panels.real_robot import RealRobotPanel
from app.settings import Settings

pytestmark = pytest.mark.browser
ROOT = Path(__file__).resolve().parents[2]
TOKEN = "lab-token-0123456789abc"  # the server refuses tokens under 16 characters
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
    hw = HardwareSet([f"bench={link_path}"])
    hw.start()
    settings = Settings(hardware_token=TOKEN, camera="http://127.0.0.1:9/stream.mjpg")
    lab = LabServer("127.0.0.1", free_port(), settings=settings)
    lab.services["hardware"] = hw
    try:
        assert wait_for(lambda: hw.links["bench"].state().connected, 20)
        yield lab, hw.links["bench"]
    finally:
        lab.stop()
        hw.close()
        emu.terminate()  # the emulator removes its link on SIGTERM
        emu.wait(5)


def _open(browser, lab):
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before)
    (cid,) = set(lab.sessions) - before
    first = lab.sessions[cid]
    assert wait_for(lambda: getattr(first, "panels", None) is not None)
    if first.robot.kind != KIND:
        lab.switch_robot(first.client, KIND)
    assert wait_for(lambda: lab.sessions[cid].robot.kind == KIND and lab.sessions[cid].panels)
    s = lab.sessions[cid]
    (panel,) = [p for p in s.panels if isinstance(p, RealRobotPanel)]
    page.wait_for_selector("text=STOP real robot", timeout=120000)  # the CI box is loaded
    return page, s, panel


def test_real_robot_panel(browser, rig):
    lab, link = rig
    page, s, panel = _open(browser, lab)
    # without the token nothing is controlled
    panel.toggle_lease()
    assert panel.lease is None and not link.lease_info()["held"]
    panel.token_text.value = TOKEN
    panel.toggle_lease()
    assert panel.lease is not None and link.lease_info()["held"]
    assert panel.arm()
    assert wait_for(lambda: link.state().armed, 15)
    # the measured robot is drawn as a ghost
    assert wait_for(lambda: panel._ghost is not None, 15)
    # send the simulated configuration: move one slider's joint, then send
    lo, hi = s.robot.joint_limits(s.g)
    q = s.q.copy()
    q[0] = q[0] + 0.05 * (hi[0] - lo[0]) * (1 if q[0] < 0.5 * (lo[0] + hi[0]) else -1)
    s.set_joints(q)
    assert panel.send_simulated()
    names = list(s.robot.joint_names)
    assert wait_for(lambda: abs(link.state().joints[names[0]] - s.q[0]) < 1e-3, 20)
    # hold-to-move: pressing "Jog +" moves joint 0 up while held, and it stops after release
    panel.joint_dropdown.value = names[0]
    before = link.state().joints[names[0]]
    page.get_by_text("Real robot", exact=True).first.click(timeout=120000)
    assert page.locator('img[alt="camera"][src="http://127.0.0.1:9/stream.mjpg"]').count() == 1
    button = page.get_by_role("button", name="Jog + (hold)")
    button.scroll_into_view_if_needed(timeout=120000)
    box = button.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.wait_for_timeout(800)
    page.mouse.up()
    assert wait_for(lambda: link.state().joints[names[0]] > before + 1e-3, 15)
    time.sleep(0.6)
    settled = link.state().joints[names[0]]
    time.sleep(0.5)
    assert link.state().joints[names[0]] == pytest.approx(settled, abs=1e-3)  # released = stopped
    # PID gains round-trip through the controller
    panel.kp.value, panel.ki.value, panel.kd.value = 7.5, 0.25, 0.0
    assert panel.apply_gains()
    panel.kp.value = 0.0
    panel.read_gains()
    assert panel.kp.value == pytest.approx(7.5)
    # the big STOP button works from the browser, for anyone
    page.get_by_role("button", name="STOP real robot").click(timeout=120000)
    assert wait_for(lambda: not link.state().armed and link.state().fault == "STOP", 15)
    # closing the tab releases the lease
    page.close()
    assert wait_for(lambda: not link.lease_info()["held"], 15)
    assert np.isfinite(list(link.state().joints.values())).all()
