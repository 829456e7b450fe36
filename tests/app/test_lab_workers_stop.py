"""``LabWorkers.stop`` while the monitor thread is restarting a killed worker: it returns
within a few seconds (it waited for the restart, up to 120 s), ends the process the restart
had started, leaves no worker process behind, and a second stop is a no-op. The worker
processes are stand-ins (:mod:`_fake_lab_worker`: the pipe protocol without a lab), so a
pool starts in about a second; the monitor, the restart and the stop are the real ones.
The monitor also survives any error of a restart (a failing ``on_restart`` callback, a
spawn that fails): a later dead worker is still replaced."""

from __future__ import annotations

import multiprocessing
import threading
import time
from collections.abc import Iterator
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

import _fake_lab_worker
import pytest
from conftest import free_port, wait_for

from app.lab import workers
from app.lab.workers import LabWorkers, _Worker
from app.settings import Settings

#: what "bounded" means here: the old stop waited START_TIMEOUT_S (120 s) for the restart
STOP_BOUND_S = 6.0


class Spawner:
    """``LabWorkers._spawn`` replaced: each new process is a stand-in of the next mode in
    ``modes`` (``serve`` once they run out; ``fail``: the spawn raises OSError instead);
    every process started is in ``started``."""

    def __init__(self) -> None:
        self.ctx = multiprocessing.get_context("spawn")
        self.started: list[BaseProcess] = []
        self.modes: list[str] = []

    def spawn(self) -> tuple[BaseProcess, Connection]:
        ours, theirs = self.ctx.Pipe()
        mode = self.modes.pop(0) if self.modes else "serve"
        if mode == "fail":
            ours.close()
            theirs.close()
            raise OSError(24, "Too many open files")  # as a spawn on a worn-out machine
        proc = self.ctx.Process(target=_fake_lab_worker.main, args=(theirs, mode), daemon=True)
        proc.start()
        theirs.close()
        self.started.append(proc)
        return proc, ours


@pytest.fixture
def spawner(monkeypatch: pytest.MonkeyPatch) -> Iterator[Spawner]:
    sp = Spawner()
    monkeypatch.setattr(LabWorkers, "_spawn", lambda _lab: sp.spawn())
    yield sp
    for p in sp.started:  # never left running, whatever the test did
        if p.is_alive():
            p.kill()
        p.join(timeout=5)


@pytest.mark.parametrize("stuck", ["starting", "in-on-restart"])
def test_stop_during_a_restart_is_bounded_and_ends_every_process(spawner: Spawner, stuck: str) -> None:
    lab = LabWorkers("127.0.0.1", free_port(), 2, settings=Settings())
    called = threading.Event()
    try:
        assert [w.process for w in lab.workers] == spawner.started
        if stuck == "in-on-restart":

            def resend(w: _Worker) -> None:  # as ClassroomFront._resend: a call to the new worker
                called.set()
                w.call("roster")  # the mute stand-in never answers (ANSWER_TIMEOUT_S = 60 s)

            lab.on_restart.append(resend)
        spawner.modes.append("hang" if stuck == "starting" else "mute")
        spawner.started[0].kill()
        # the monitor is restarting slot 0: its new process runs and is not ready (or not
        # answering its on_restart call)
        assert wait_for(lambda: len(spawner.started) == 3 and spawner.started[2].is_alive(), 30)
        assert wait_for(lambda: lab._starting is not None, 30)  # the restart's process
        if stuck == "in-on-restart":
            assert called.wait(30)
        t0 = time.monotonic()
        lab.stop()
        took = time.monotonic() - t0
        t0 = time.monotonic()
        lab.stop()  # idempotent: nothing left to stop
        again = time.monotonic() - t0
    finally:
        lab.stop()
    assert took < STOP_BOUND_S, f"stop took {took:.1f} s during a restart"
    assert again < 1.0
    assert lab.restarts == 0  # the restart was abandoned, not installed
    assert not lab._monitor.is_alive()
    assert len(spawner.started) == 3  # no restart was retried after the stop
    alive = [p.pid for p in spawner.started if p.is_alive()]
    assert alive == [], f"processes left running: {alive}"
    assert not set(multiprocessing.active_children()) & set(spawner.started)


def test_stop_without_a_restart_stops_the_workers_gracefully(spawner: Spawner) -> None:
    """The serving stand-ins leave on the "stop" message (exit code 0, not killed)."""
    lab = LabWorkers("127.0.0.1", free_port(), 2, settings=Settings())
    lab.stop()
    assert [p.exitcode for p in spawner.started] == [0, 0]


def test_a_failing_on_restart_callback_does_not_kill_the_monitor(spawner: Spawner, capfd) -> None:
    """A callback raising something else than WorkerError (a bug in it) is logged; the
    restarted worker is installed all the same, and the monitor still replaces the next
    dead worker (on the old code the monitor thread died and worker 1 stayed dead)."""
    lab = LabWorkers("127.0.0.1", free_port(), 2, settings=Settings())
    called: list[int | None] = []

    def flaky(w: _Worker) -> None:
        called.append(w.process.pid)
        if len(called) == 1:
            raise RuntimeError("a bug in an on_restart callback")

    try:
        lab.on_restart.append(flaky)
        spawner.started[0].kill()
        assert wait_for(lambda: lab.restarts == 1, 30)
        assert lab._monitor.is_alive()
        spawner.started[1].kill()
        assert wait_for(lambda: lab.restarts == 2, 30), "the second dead worker was not restarted"
        assert [w.process for w in lab.workers] == spawner.started[2:4]
        assert all(w.process.is_alive() for w in lab.workers)
        assert called == [p.pid for p in spawner.started[2:4]]  # both restarts ran the callback
        assert lab._monitor.is_alive()
    finally:
        lab.stop()
    assert "RuntimeError: a bug in an on_restart callback" in capfd.readouterr().err


def test_a_spawn_that_fails_is_retried_and_the_monitor_lives_on(
    spawner: Spawner, monkeypatch: pytest.MonkeyPatch, capfd
) -> None:
    """The restart's spawn raises OSError (on the old code the error ended the monitor):
    logged, tried again after RETRY_S, and the slot is replaced; so is a later dead one."""
    monkeypatch.setattr(workers, "RETRY_S", 0.05)
    lab = LabWorkers("127.0.0.1", free_port(), 2, settings=Settings())
    try:
        spawner.modes.append("fail")
        spawner.started[0].kill()
        assert wait_for(lambda: lab.restarts == 1, 30), "the slot was not restarted after a failed spawn"
        assert spawner.modes == []  # the failed spawn was the one tried first
        spawner.started[1].kill()
        assert wait_for(lambda: lab.restarts == 2, 30)
        assert [w.process for w in lab.workers] == spawner.started[2:4]
        assert lab._monitor.is_alive()
    finally:
        lab.stop()
    assert "OSError: [Errno 24] Too many open files" in capfd.readouterr().err
