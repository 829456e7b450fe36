"""Background threads of a tab survive their own errors and write nothing once the tab has
gone: the 3RRR's cusp search finishing after the tab's close writes nothing (neither the
board nor the panel's ``on_found``, which rewrites the Cusp dropdown) and its worker then
reports idle, and an unexpected error in a Dynamics
animation frame pauses the run with a notification while the animation thread lives on."""

from __future__ import annotations

import threading
import warnings

from _viser_client import raw_tab_on
from conftest import wait_for


def test_a_cusp_search_ending_after_the_close_writes_nothing_and_goes_idle(lab, monkeypatch):
    from app.lab.panels.threerrr import ThreeRRRPanel

    tab, s = raw_tab_on(lab, "3rrr")
    (panel,) = [p for p in s.panels if isinstance(p, ThreeRRRPanel)]
    board = panel.slice
    found: list[int] = []
    release, entered = threading.Event(), threading.Event()
    real = s.robot.cusps

    def slow_cusps(*args):
        entered.set()
        release.wait(30)
        return real(*args)

    monkeypatch.setattr(s.robot, "cusps", slow_cusps)
    monkeypatch.setattr(board, "_on_cusps", lambda c: found.append(len(c)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        board.finder.request()
        assert entered.wait(30)
        tab.close()
        assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
        release.set()
        # the close woke the worker's loop to end it: on the old code the job's end did not
        # count as idle then, and this waited 30 s for nothing
        assert board.finder.wait_idle(30)
    assert found == []
    assert [str(w.message)[:60] for w in caught if "closed connection" in str(w.message)] == []


def test_an_error_in_an_animation_frame_pauses_the_run_and_the_thread_lives_on(lab, monkeypatch):
    tab, s = raw_tab_on(lab, "5r")
    panel = next(p for p in s.panels if type(p).__name__ == "DynamicsPanel")
    notes: list[str] = []
    monkeypatch.setattr(s, "notify", notes.append)
    frames: list[float] = []
    real_frame = panel.frame
    fail = threading.Event()
    fail.set()

    def frame(seconds: float):
        frames.append(seconds)
        if fail.is_set():
            raise RuntimeError("boom in frame")
        return real_frame(seconds)

    monkeypatch.setattr(panel, "frame", frame)
    try:
        panel.start()
        assert wait_for(lambda: notes != [], 30)
        assert notes[0] == "Simulation stopped: boom in frame"
        assert wait_for(lambda: not panel._running.is_set(), 10)
        assert panel.run_button.label == "Start"
        assert panel._thread is not None and panel._thread.is_alive()  # old code: the thread died
        fail.clear()
        n = len(frames)
        panel.start()  # the same thread animates again
        assert wait_for(lambda: len(frames) >= n + 5, 30)
        assert len(notes) == 1
    finally:
        panel.pause()
        tab.close()
    assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
