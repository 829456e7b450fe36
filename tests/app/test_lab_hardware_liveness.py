"""The lab's lease follows the browser: it is renewed only by round trips that the tab itself
answers, so a frozen or closed tab loses the lease and the robot is stopped; the lab's
control uses the REST token gate; the lab websocket refuses other sites' pages.

The tab is a raw viser client (``_viser_client.RawTab``) that answers viser's localStorage
reads like the browser's JavaScript does, and can stop answering (a frozen tab) on cue."""

from __future__ import annotations

import time
import warnings

import pytest
from _emulator import KIND, TOKEN, start_emulator, stop_emulator
from _viser_client import RawTab
from conftest import free_port, wait_for

from app.hardware.driver import HardwareSet
from app.lab.panels.real_robot import RealRobotPanel
from app.lab.server import LabServer
from app.settings import Settings


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    link = tmp_path_factory.mktemp("lab-emu") / "robot"
    emu = start_emulator(link)
    hw = HardwareSet([f"bench={link}"], token=TOKEN)
    hw.start()
    lab = LabServer("127.0.0.1", free_port(), settings=Settings(hardware_token=TOKEN))
    lab.services["hardware"] = hw
    # the lease tests time the tab's 0.5 s answers: the full collection that follows a
    # closed tab (Reclaimer) is tens of ms in a lab process, but in this test process, after
    # the whole suite's objects, it stalled the GIL past the lease (failed twice in CI
    # in the suite, never alone); it is delayed past each test here
    lab._reclaim.delay_s = 3600.0
    try:
        assert wait_for(lambda: hw.links["bench"].state().connected, 20)
        yield lab, hw.links["bench"]
    finally:
        lab.stop()
        hw.close()
        stop_emulator(emu)


def open_panel(lab: LabServer) -> tuple[RawTab, RealRobotPanel]:
    before = set(lab.sessions)
    tab = RawTab(lab.port)
    uuid = tab.wait_dropdown("Robot")
    assert uuid is not None
    assert wait_for(lambda: set(lab.sessions) - before, 60)
    (cid,) = set(lab.sessions) - before
    tab.set_gui_value(uuid, KIND)
    assert wait_for(lambda: cid in lab.sessions and lab.sessions[cid].robot.kind == KIND, 60)
    (panel,) = [p for p in lab.sessions[cid].panels if isinstance(p, RealRobotPanel)]
    return tab, panel


def test_lab_control_uses_the_rest_gate(rig):
    lab, link = rig
    tab, panel = open_panel(lab)
    try:
        for typed in ("", " ", "wrong-but-long-enough-token"):
            panel.token_text.value = typed
            panel.toggle_lease()
            assert panel.lease is None and not link.lease_info()["held"], typed
        gate = lab.services["hardware"].gate
        peer = lab.peer(panel.s.client)
        assert peer.startswith("127.0.0.1:")
        assert gate.failures(f"lab {peer}") == 3  # counted (and logged) like REST attempts
        panel.token_text.value = TOKEN
        panel.toggle_lease()
        assert panel.lease is not None and link.lease_info()["held"]
        panel.release()
        assert not link.lease_info()["held"]
    finally:
        tab.close()


def test_frozen_tab_loses_the_lease_and_the_robot_stops(rig):
    lab, link = rig
    tab, panel = open_panel(lab)
    try:
        panel.token_text.value = TOKEN
        panel.toggle_lease()
        assert panel.arm(), "arm"
        reads0 = tab.storage_reads
        time.sleep(2.5)  # two and a half lease periods: only the tab's answers keep it
        assert link.lease_info()["held"] and link.state().armed
        assert tab.storage_reads > reads0  # the lease was renewed by the tab's round trips
        tab.answer_storage = False  # the tab freezes: its websocket stays open
        t0 = time.monotonic()
        assert wait_for(lambda: not link.lease_info()["held"] and not link.state().armed, 15.0)
        lost = time.monotonic() - t0
        print(f"frozen tab: lease lost and robot stopped {lost:.2f} s after the tab froze")
        # STOP from the lease expiry (WATCHDOG if a loaded machine starved the poll first)
        assert link.state().fault in ("STOP", "WATCHDOG"), link.state().fault
        assert wait_for(lambda: panel.lease is None, 5.0)
    finally:
        tab.close()


def test_closed_tab_releases_the_lease_and_stops(rig):
    lab, link = rig
    tab, panel = open_panel(lab)
    panel.token_text.value = TOKEN
    panel.toggle_lease()
    assert panel.arm()
    assert link.state().armed
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        tab.close()
        assert wait_for(lambda: not link.state().armed and not link.lease_info()["held"], 15.0)
        assert wait_for(lambda: not lab.sessions, 15.0)
    # the lease went back without redrawing the gone tab's panel (viser warns of such writes)
    assert [str(w.message) for w in seen if "closed connection" in str(w.message)] == []


@pytest.mark.parametrize(
    "origin, allowed",
    [
        (None, True),  # not a browser
        ("http://127.0.0.1:{port}", True),  # the lab's own page
        ("http://localhost:{port}", False),  # a different host than the one connected to
        ("http://evil.example:{port}", False),
        ("http://203.0.113.9", False),  # another site by IP
        ("null", False),
    ],
)
def test_lab_websocket_checks_the_origin(origin, allowed, monkeypatch):
    import app.lab.server as server_module

    built: list[int] = []

    class CountingSession(server_module.Session):
        def __init__(self, client, *args, **kwargs):
            built.append(client.client_id)
            super().__init__(client, *args, **kwargs)

    monkeypatch.setattr(server_module, "Session", CountingSession)
    lab = LabServer("127.0.0.1", free_port())
    try:
        before = len(lab.sessions)
        tab = RawTab(lab.port, origin=origin.format(port=lab.port) if origin else None)
        if allowed:
            assert wait_for(lambda: len(lab.sessions) == before + 1, 60)
            tab.close()
        else:
            assert wait_for(lambda: tab.close_code is not None, 30)
            assert tab.close_code == 1008, tab.close_code
            time.sleep(1.0)  # its camera message, delivered after the close, builds nothing
            assert built == [] and lab.sessions == {} and lab._tabs == {}, (built, lab._tabs)
        assert len(built) == (1 if allowed else 0)
    finally:
        lab.stop()
