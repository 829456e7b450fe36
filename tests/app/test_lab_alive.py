"""The one guard of a tab's background writes (:class:`app.lab.guard.TabAlive`) and the
workers a session registers (``Session.add_worker`` / ``Session.workers``)."""

from __future__ import annotations

import threading
import time

from _viser_client import RawTab
from conftest import wait_for

from app.lab import gallery
from app.lab.guard import TabAlive
from app.lab.panels.blocks import Worker
from app.lab.panels.delta import DeltaPanel


def test_a_job_draws_nothing_once_its_tab_has_gone_and_shows_no_error():
    connected = [True]
    alive = TabAlive(lambda: connected[0])
    drawn: list[int] = []
    errors: list[Exception] = []
    go = threading.Event()

    def job() -> None:
        with w.drawing():
            drawn.append(1)
        go.wait(10)  # the tab's socket closes while the job computes
        with w.drawing():
            drawn.append(2)

    def failing() -> None:
        raise RuntimeError("late failure")

    w = Worker(job, errors.append, alive=alive)
    try:
        w.request()
        assert wait_for(lambda: drawn == [1], 10)
        connected[0] = False
        go.set()
        assert w.wait_idle(10)
        assert drawn == [1]  # the second drawing never ran
        w._job = failing
        w.request()
        assert w.wait_idle(10)
        assert errors == []  # the error of a gone tab's job is not shown
        connected[0] = True
        w.request()
        assert w.wait_idle(10)
        assert [str(e) for e in errors] == ["late failure"]  # an open tab's error is shown
    finally:
        w.close()


def test_close_waits_for_a_drawing_under_way_and_refuses_later_ones():
    alive = TabAlive()
    inside, finished = threading.Event(), threading.Event()

    def draw() -> None:
        with alive.drawing():
            inside.set()
            time.sleep(0.3)
            finished.set()

    t = threading.Thread(target=draw)
    t.start()
    assert inside.wait(10)
    alive.close()
    assert finished.is_set()  # close returned only after the drawing ended
    t.join(10)
    assert not alive.open
    entered = False
    try:
        with alive.drawing():
            entered = True
    except Exception as exc:  # TabClosed
        assert type(exc).__name__ == "TabClosed"
    assert not entered


def test_a_sessions_workers_include_those_of_nested_boards_and_settle_waits_for_them(lab):
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: len(lab.sessions) == 1, 60)
        (cid,) = lab.sessions
        lab.switch_robot(lab.sessions[cid].client, "delta")
        assert wait_for(lambda: lab.sessions[cid].robot.kind == "delta", 60)
        s = lab.sessions[cid]
        (delta,) = [p for p in s.panels if isinstance(p, DeltaPanel)]
        # the slice board's worker is an attribute of an attribute: listed all the same
        assert delta.slice.worker in s.workers and delta.ws_worker in s.workers
        gallery.settle(s, timeout=60)
        assert all(w.wait_idle(0) for w in s.workers)
        s.stop_background()
        assert not s.alive.open
    finally:
        tab.close()
