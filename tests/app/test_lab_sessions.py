"""Lab tabs never leak: sessions, panel threads and per-tab records return to the baseline
after many tabs open, switch robot and close quickly, in every order the callbacks can run.

The tabs are raw websocket clients (``_viser_client.RawTab``), which speak viser's protocol
like the browser, so 50 of them take seconds rather than 50 Chromium pages."""

from __future__ import annotations

import logging
import random
import threading
import time
import warnings

import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for

from app.hardware.driver import HardwareSet
from app.lab.server import LabServer

KINDS = ["2rpr-pr", "5r", "3rpr", "3rrr"]


def _app_threads() -> list[str]:
    """Threads other than viser's bounded callback pool (it keeps up to 32 idle workers)."""
    return sorted(t.name for t in threading.enumerate() if not t.name.startswith("ThreadPoolExecutor"))


@pytest.fixture
def lab_with_panel_threads(tmp_path):
    """A lab whose every tab runs a real-robot panel thread: the configured controller is
    absent, so its robot is unknown and the panel applies to every robot."""
    hw = HardwareSet([f"ghost={tmp_path / 'absent'}"])
    hw.start()
    lab = LabServer("127.0.0.1", free_port())
    lab.services["hardware"] = hw
    try:
        yield lab
    finally:
        lab.stop()
        hw.close()


def _churn(port: int, n_tabs: int, n_workers: int, seed: int) -> dict[str, int]:
    """Open, switch and close ``n_tabs`` tabs from ``n_workers`` threads; each tab switches
    robot as soon as its dropdown arrives (often before its session is built) and closes
    0-0.3 s later (often before the new session is built)."""
    rng = random.Random(seed)
    plans = [(rng.choice(KINDS), rng.uniform(0.0, 0.3), rng.random() < 0.3) for _ in range(n_tabs)]
    counts = {"switched": 0, "closed": 0}
    mu = threading.Lock()

    def worker(chunk: list[tuple[str, float, bool]]) -> None:
        for kind, delay, twice in chunk:
            tab = RawTab(port)
            uuid = tab.wait_dropdown("Robot")
            assert uuid is not None, "no robot dropdown"
            tab.set_gui_value(uuid, kind)
            if twice:  # a second switch racing the first
                tab.set_gui_value(uuid, KINDS[(KINDS.index(kind) + 1) % len(KINDS)])
            time.sleep(delay)
            tab.close()
            with mu:
                counts["switched"] += 1
                counts["closed"] += 1

    threads = [threading.Thread(target=worker, args=(plans[i::n_workers],)) for i in range(n_workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not any(t.is_alive() for t in threads), "a tab worker hung"
    return counts


def test_fifty_tabs_switching_and_closing_leave_nothing_behind(lab_with_panel_threads):
    lab = lab_with_panel_threads
    baseline = _app_threads()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        counts = _churn(lab.port, n_tabs=50, n_workers=10, seed=0)
        assert counts == {"switched": 50, "closed": 50}
        settled = wait_for(lambda: not lab.sessions and not lab._tabs and _app_threads() == baseline, 60)
    print(
        f"after 50 tabs: {len(lab.sessions)} sessions, {len(lab._tabs)} tab records, "
        f"{len(_app_threads()) - len(baseline)} extra threads"
    )
    assert settled, (lab.sessions, lab._tabs, sorted(set(_app_threads()) - set(baseline)))
    assert lab.sessions == {} and lab._tabs == {} and lab.peers == {}
    assert _app_threads() == baseline
    pool = [t for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor")]
    assert len(pool) <= 32  # viser's callback pool is bounded
    dead_writes = [w for w in caught if "closed connection" in str(w.message)]
    assert dead_writes == [], sorted({(str(w.message)[:40], w.filename, w.lineno) for w in dead_writes})


def test_a_tab_closed_during_its_first_build_gets_no_session(lab_with_panel_threads):
    """Disconnect before the connect callback finished: the session built is closed at once."""
    lab = lab_with_panel_threads
    baseline = _app_threads()
    tabs = [RawTab(lab.port) for _ in range(8)]
    for tab in tabs:
        tab.close()  # within milliseconds of the camera message that starts the build
    assert wait_for(lambda: not lab.sessions and not lab._tabs and _app_threads() == baseline, 60)


def test_switch_robot_of_a_gone_tab_is_ignored(lab_with_panel_threads):
    lab = lab_with_panel_threads
    tab = RawTab(lab.port)
    assert wait_for(lambda: len(lab.sessions) == 1, 60)
    (session,) = lab.sessions.values()
    client = session.client
    tab.close()
    assert wait_for(lambda: not lab._tabs, 30)
    lab.switch_robot(client, "5r")  # a GUI callback that arrives after the disconnect
    assert lab.sessions == {} and lab._tabs == {}


def test_a_live_tab_keeps_its_session_and_switches(lab_with_panel_threads):
    lab = lab_with_panel_threads
    tab = RawTab(lab.port)
    try:
        uuid = tab.wait_dropdown("Robot")
        assert wait_for(lambda: len(lab.sessions) == 1, 60)
        tab.set_gui_value(uuid, "5r")
        assert wait_for(lambda: [s.robot.kind for s in lab.sessions.values()] == ["5r"], 60)
        (session,) = lab.sessions.values()
        assert lab.alive(session.client)
    finally:
        tab.close()
    assert wait_for(lambda: not lab.sessions, 30)
    assert not lab.alive(session.client)


def test_a_gui_value_of_the_wrong_type_is_refused_in_one_line(lab_with_panel_threads, caplog):
    """A tab sending "" for a slider (viser's cast raises): one warning, no traceback, the
    tab keeps working."""
    lab = lab_with_panel_threads
    tab = RawTab(lab.port)
    try:
        robot = tab.wait_dropdown("Robot")
        assert robot is not None and wait_for(lambda: len(lab.sessions) == 1, 60)
        assert wait_for(lambda: bool(tab.numbers), 30)
        label, uuid = next(iter(tab.numbers.items()))
        with caplog.at_level(logging.WARNING, logger="parolab.lab"):
            tab.set_gui_value(uuid, "")
            assert wait_for(lambda: any("refused" in r.getMessage() for r in caplog.records), 30), label
        tab.set_gui_value(robot, "5r")
        assert wait_for(lambda: [s.robot.kind for s in lab.sessions.values()] == ["5r"], 60)
        assert tab.close_code is None
    finally:
        tab.close()
