"""Shared building blocks of the lab panels: a background recomputation worker, trajectory
playback through the FK, and the colours and keys every plot uses for the same things."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, suppress
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import viser

from app.lab.guard import TabAlive, TabClosed, set_progress
from robots import Robot

if TYPE_CHECKING:
    from app.lab.boards import Board
    from app.lab.session import Session

_R = TypeVar("_R", bound=Robot[Any])


def robot_as(session: Session, cls: type[_R]) -> _R:
    """The session's robot as ``cls``: the robot a robot-specific panel is registered for
    (TypeError on any other; a session keeps its robot for its whole life)."""
    robot = session.robot
    if not isinstance(robot, cls):
        raise TypeError(f"a {cls.__name__} panel cannot show the {robot.kind} robot")
    return robot


def under_lock(session: Session, draw: Callable[[], None]) -> Callable[[], None]:
    """``draw`` run under the session's lock: for a board's :meth:`Board.on_show` callback,
    which runs on the GUI thread that changed the view, while moves may be drawing."""

    def run() -> None:
        with session.lock:
            draw()

    return run


SING_COLORS = {"parallel": (20, 20, 20), "serial": (200, 30, 160)}
PATH_COLOR = (150, 150, 150)
BOUNDARY_COLOR = (40, 60, 90)
CONIC_COLOR = (40, 80, 220)
CUSP_COLOR = (230, 120, 20)
#: key entries every plot with FK-solution balls or a draggable joint point shares
SOLUTIONS_ENTRY = ("real FK solutions (click)", (40, 110, 200), "dot")
CURRENT_JOINTS_ENTRY = ("current joints (drag)", (230, 30, 30), "dot")
SING_KEY = [
    ("parallel singularity", SING_COLORS["parallel"], "line"),
    ("serial singularity", SING_COLORS["serial"], "line"),
]


class Worker:
    """Runs ``job()`` in a daemon thread whenever :meth:`request` is called, coalescing
    requests that arrive while a job runs (so a dragged slider never queues up work).

    With a ``board``, a request made while the board is hidden waits until it is shown (a
    plot nobody sees costs nothing on each move); ``min_interval_s`` spaces the jobs out
    (requests in between coalesce into one run at the end of the interval).

    A job writes to the tab only inside ``with worker.drawing():``, under the session's
    :class:`app.lab.guard.TabAlive` (a panel makes its workers with ``session.add_worker``,
    which passes ``alive=session.alive`` and lists the worker in ``session.workers``): once
    the tab has gone the ``with`` raises :class:`app.lab.guard.TabClosed`, which ends the job quietly (and an
    error of a gone tab's job is not shown). Without ``alive`` the worker's own close is
    the only guard."""

    def __init__(
        self,
        job: Callable[[], None],
        on_error: Callable[[Exception], None],
        *,
        board: Board | None = None,
        min_interval_s: float = 0.0,
        alive: TabAlive | None = None,
    ) -> None:
        self._job, self._on_error = job, on_error
        self._own_alive = alive is None
        self.alive = TabAlive() if alive is None else alive
        self._board = board
        self._min_interval_s = float(min_interval_s)
        self._pending = False
        if board is not None:
            board.on_show(self._on_board_shown)
        self._wake = threading.Event()
        self._closed = False
        self._idle = threading.Event()
        self._idle.set()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def request(self) -> None:
        if self._board is not None and not self._board.visible:
            self._pending = True
            return
        self._idle.clear()
        self._wake.set()

    def _on_board_shown(self) -> None:
        if self._pending:
            self._pending = False
            self.request()

    def wait_idle(self, timeout: float) -> bool:
        return self._idle.wait(timeout)

    def drawing(self) -> AbstractContextManager[None]:
        """The guard a job writes to the tab under (see the class docstring)."""
        return self.alive.drawing()

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            if self._closed:
                return
            self._wake.clear()
            started = time.monotonic()
            try:
                self._job()
            except TabClosed:  # the tab went while the job ran: nothing to draw on
                pass
            except Exception as exc:  # shown to the student, never kills the worker
                if self.alive.open:
                    self._on_error(exc)
            rest = self._min_interval_s - (time.monotonic() - started)
            if rest > 0 and not self._closed:
                time.sleep(rest)
            if self._closed or not self._wake.is_set():  # a close wakes the loop to end it
                self._idle.set()

    def close(self, wait_s: float = 1.0) -> None:
        """Stop the worker; a job under way may finish for up to ``wait_s`` first, so that
        the tab's widgets are not reset under its last writes (called from another thread)."""
        self._closed = True
        if self._own_alive:
            self.alive.close()
        self._wake.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=wait_s)


class Playback:
    """Plays a joint path ``(steps, n)`` through ``session.set_joints`` (FK mode) in a
    thread, with play/stop buttons and a progress bar added to the current GUI container."""

    def __init__(
        self,
        session: Session,
        label: str,
        path: Callable[[], np.ndarray],
        *,
        speed_label: str | None = None,
    ) -> None:
        """``speed_label`` adds a slider for the playing time (seconds for the whole path)."""
        gui = session.client.gui
        self.s, self.path = session, path
        self.play = gui.add_button(label, icon=viser.Icon.PLAYER_PLAY)
        self.stop = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, visible=False)
        self.speed = gui.add_slider(speed_label, 2.0, 30.0, 0.5, 8.0) if speed_label else None
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.seconds = 8.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.play.on_click(lambda _e: self.start())
        self.stop.on_click(lambda _e: self._stop.set())

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        if self.running:
            return
        self._stop.clear()
        self.play.visible, self.stop.visible, self.progress.visible = False, True, True
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        s = self.s
        try:
            path = self.path()
            for k, q in enumerate(path):
                if self._stop.is_set():
                    break
                with s.alive.drawing():  # TabClosed ends the playback once the tab has gone
                    s.mode = "FK"
                    s.set_joints(q)
                    set_progress(self.progress, 100.0 * (k + 1) / len(path))
                seconds = float(self.speed.value) if self.speed is not None else self.seconds
                self._stop.wait(seconds / len(path))
        except TabClosed:
            return
        except Exception as exc:  # e.g. a FieldError from the robot: tell the student
            if s.alive.open:
                s.notify(f"Playback stopped: {exc}")
        with suppress(TabClosed), s.alive.drawing():
            self.play.visible, self.stop.visible, self.progress.visible = True, False, False

    def close(self) -> None:
        self._stop.set()
