"""The lab served by several worker processes behind one port (``--lab-workers N``).

Each worker is a spawned process running its own :class:`app.lab.server.LabServer` on a
127.0.0.1 port, so N workers use N cores (one process is held to one core by the GIL). The
:class:`app.lab.front.LabFront` on the public lab port sends each tab to one worker; a
student's session lives, isolated, in that worker. Workers open the same design database
(share links and "Save design" work in each) and hold a :class:`app.lab.classroom.Classroom`
of their own tabs.

The teacher's state (the pushed design and the goal) lives in the main process, in
:class:`ClassroomFront`: it sends each change to every worker over the worker's pipe and
merges their rosters, so a push reaches the tabs of every worker and a tab that connects
later opens on the pushed design. A worker whose pipe closes (the main process died) stops.

Workers serve no hardware (one process owns a serial port: ``--hardware`` runs the lab in
the main process) and run the lab's workspace jobs on their own in-process Dask cluster.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable
from multiprocessing import connection as mp_connection
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

from app.lab.classroom import Goal, Pushed, StudentRow, make_goal, pushed_design
from app.lab.front import LabFront
from app.settings import Settings

#: a row id in the merged roster is worker * ROW_STRIDE + the tab's client id in its worker
ROW_STRIDE = 1_000_000
#: seconds a worker may take to start (imports, the design database) or to answer
START_TIMEOUT_S = 120.0
ANSWER_TIMEOUT_S = 60.0
#: seconds between the monitor's checks that it should stop (it wakes at once for a death)
WATCH_S = 0.5
#: seconds before a worker that failed to restart is tried again
RETRY_S = 5.0
#: seconds :meth:`LabWorkers.stop` waits for the monitor (a restart under way is abandoned:
#: its new process is ended) and for the workers to stop before they are killed
STOP_MONITOR_S = 2.0
STOP_WORKERS_S = 10.0


def default_workers(settings: Settings) -> int:
    """One worker per core (at most 8); 1 (the lab in the main process) with ``--hardware``."""
    if settings.hardware:
        return 1
    return max(1, min(8, os.cpu_count() or 1))


class WorkerError(RuntimeError):
    """A worker did not start, or did not answer."""


def _worker_main(conn: Connection, settings: dict[str, Any], kind: str | None) -> None:
    """A worker process: a LabServer on a free 127.0.0.1 port, serving its pipe until the
    main process says stop or goes away."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the main process, which stops us
    from app.designs import DesignStore, database_url
    from app.lab.classroom import Classroom
    from app.lab.server import LabServer

    s = Settings(**settings)
    store = DesignStore(database_url(s.database_url, s.data_dir), s.max_designs)
    store.open()
    lab = LabServer("127.0.0.1", 0, settings=s, kind=kind)
    lab.services["designs"] = store
    # this process's first Stewart tab would otherwise wait for the FK kernels and start system
    threading.Thread(target=_warm_up_stewart, name="stewart-warm-up", daemon=True).start()
    classroom = Classroom(lab, store)
    conn.send(("ready", lab.port))
    try:
        while True:
            try:
                cmd, arg = conn.recv()
            except (EOFError, OSError):
                break
            if cmd == "stop":
                break
            try:
                conn.send(("ok", _answer(classroom, cmd, arg)))
            except Exception as exc:  # reported to the main process, which raises it
                conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        lab.stop()
        store.close()
    conn.close()


def _warm_up_stewart() -> None:
    """Load (or compile) the Stewart FK's kernels and compute its start system in this worker."""
    from app.warmup import warm_up_stewart

    warm_up_stewart()


def _answer(classroom: Any, cmd: str, arg: Any) -> Any:
    if cmd == "roster":
        return classroom.roster()
    if cmd == "show":
        return classroom.show(arg)
    if cmd == "take_back":
        return classroom.take_back()
    if cmd == "goal":
        return classroom.apply_goal(arg)
    if cmd == "tabs":
        return sorted(classroom.lab.sessions)
    raise ValueError(f"unknown worker command {cmd!r}")


@dataclasses.dataclass
class _Worker:
    process: BaseProcess
    conn: Connection
    port: int
    mu: threading.Lock = dataclasses.field(default_factory=threading.Lock)

    def call(self, cmd: str, arg: Any = None) -> Any:
        with self.mu:
            try:
                self.conn.send((cmd, arg))
                if not self.conn.poll(ANSWER_TIMEOUT_S):
                    raise WorkerError(f"lab worker {self.process.pid} did not answer {cmd!r}")
                status, value = self.conn.recv()
            except (EOFError, OSError) as exc:
                raise WorkerError(f"lab worker {self.process.pid} has gone: {exc}") from None
        if status != "ok":
            raise WorkerError(f"lab worker {self.process.pid}: {value}")
        return value


class LabWorkers:
    """N lab worker processes and the front on the public lab port. A worker process that
    dies (killed, out of memory) is replaced by a new one on the same slot: the front sends
    new tabs to it, and the ``on_restart`` callbacks (the teacher's state) are run for it.
    The tabs the dead process served are lost: their pages reconnect as new tabs."""

    def __init__(self, host: str, port: int, n: int, *, settings: Settings, kind: str | None = None) -> None:
        if n < 2:
            raise ValueError("n: a worker pool has at least 2 workers (1 runs the lab in-process)")
        if settings.hardware:
            raise ValueError("--lab-workers: the hardware link lives in one process; use 1 with --hardware")
        self._ctx = multiprocessing.get_context("spawn")
        self._settings = settings.model_dump()
        self._kind = kind
        self.workers: list[_Worker] = []
        #: worker processes started in place of dead ones
        self.restarts = 0
        #: ``callback(worker)`` run for each restarted worker, before its slot is reused
        self.on_restart: list[Callable[[_Worker], None]] = []
        self._stopping = threading.Event()
        #: guards the slots against stop(): a restarted worker is installed only while the
        #: pool is not stopping, and ``_starting`` is the process a restart is waiting for
        self._mu = threading.Lock()
        self._starting: tuple[BaseProcess, Connection] | None = None
        pending = [self._spawn() for _ in range(n)]
        try:
            for proc, ours in pending:
                self.workers.append(self._await_ready(proc, ours))
            self.front = LabFront(host, port, [w.port for w in self.workers])
        except BaseException:
            for proc, ours in pending:
                _end(proc, ours)
            raise
        self._monitor = threading.Thread(target=self._watch, name="lab-workers-monitor", daemon=True)
        self._monitor.start()

    def _spawn(self) -> tuple[BaseProcess, Connection]:
        ours, theirs = self._ctx.Pipe()
        proc = self._ctx.Process(
            target=_worker_main, args=(theirs, self._settings, self._kind), name="parolab-lab", daemon=True
        )
        proc.start()
        theirs.close()
        return proc, ours

    def _await_ready(self, proc: BaseProcess, ours: Connection) -> _Worker:
        """The started worker once it says ready; WorkerError if it dies, does not start
        within :data:`START_TIMEOUT_S` or the pool stops meanwhile (checked every
        :data:`WATCH_S`)."""
        try:
            waited = 0.0
            while not ours.poll(WATCH_S):
                waited += WATCH_S
                if self._stopping.is_set():
                    raise WorkerError(f"lab worker {proc.pid}: the pool is stopping")
                if waited >= START_TIMEOUT_S:
                    raise WorkerError(f"lab worker {proc.pid} did not start")
            _status, worker_port = ours.recv()
        except (EOFError, OSError) as exc:
            raise WorkerError(f"lab worker {proc.pid} died while starting: {exc}") from None
        return _Worker(proc, ours, int(worker_port))

    def _watch(self) -> None:
        """Wait for a worker process to end; replace it unless the pool is stopping. Any
        error of a restart is logged and the watch goes on (a dead monitor would never
        replace a later dead worker): the slot still dead is tried again after
        :data:`RETRY_S`."""
        while not self._stopping.is_set():
            sentinels = {w.process.sentinel: i for i, w in enumerate(self.workers)}
            ended = mp_connection.wait(list(sentinels), timeout=WATCH_S)
            if self._stopping.is_set():
                return
            for sentinel in ended:
                assert isinstance(sentinel, int)  # a process sentinel is a file descriptor
                try:
                    self._restart(sentinels[sentinel])
                except Exception:
                    print("ParoLab: restarting a lab worker failed; retrying", file=sys.stderr)
                    traceback.print_exc(file=sys.stderr)
                    self._stopping.wait(RETRY_S)

    def _restart(self, i: int) -> None:
        old = self.workers[i]
        while not self._stopping.is_set():
            with self._mu:
                if self._stopping.is_set():
                    return
                proc, ours = self._starting = self._spawn()
            try:
                new = self._await_ready(proc, ours)
                for cb in self.on_restart:
                    try:
                        cb(new)
                    except WorkerError as exc:  # the new worker died again: the watch sees it
                        print(f"ParoLab: a restarted lab worker: {exc}", file=sys.stderr)
                    except Exception:  # a callback's own error: the worker serves all the same
                        print(f"ParoLab: on_restart {cb!r} failed for a restarted worker:", file=sys.stderr)
                        traceback.print_exc(file=sys.stderr)
            except Exception as exc:  # WorkerError, or a garbled ready message: start another
                self._abandon(proc, ours)
                if self._stopping.is_set():
                    return
                why = exc if isinstance(exc, WorkerError) else f"{type(exc).__name__}: {exc}"
                print(f"ParoLab: a lab worker could not be restarted ({why}); retrying", file=sys.stderr)
                self._stopping.wait(RETRY_S)
                continue
            with self._mu:
                self._starting = None
                if self._stopping.is_set():  # stop() has already ended the slots it saw
                    installed = False
                else:
                    with old.mu:
                        self.workers[i] = new
                    installed = True
            if not installed:
                _end(proc, ours)
                return
            self.front.replace(i, new.port)
            self.restarts += 1
            old.conn.close()
            old.process.join(timeout=1)
            print(f"ParoLab: lab worker {old.process.pid} ended; restarted as {proc.pid}", file=sys.stderr)
            return

    def _abandon(self, proc: BaseProcess, ours: Connection) -> None:
        """End a worker that a restart started and gave up on. It stays the restart's
        process until it has ended, so that a stop meanwhile kills it at once instead of
        waiting for its graceful end."""
        _end(proc, ours)
        with self._mu:
            if self._starting is not None and self._starting[0] is proc:
                self._starting = None

    @property
    def port(self) -> int:
        return self.front.port

    def call_all(self, cmd: str, arg: Any = None) -> list[Any]:
        """Send ``cmd`` to every worker (in turn) and return their answers in worker order."""
        return [w.call(cmd, arg) for w in list(self.workers)]

    def stop(self) -> None:
        """Stop the front and every worker; bounded (about :data:`STOP_MONITOR_S` +
        :data:`STOP_WORKERS_S` at most) also while the monitor is restarting a worker: the
        restart is abandoned and the process it started is ended. Idempotent."""
        with self._mu:
            self._stopping.set()
            starting, self._starting = self._starting, None
        if starting is not None:  # a restart under way: its process is ours to end now
            # (it may be importing, or hung in an on_restart call: no courtesy); its pipe
            # then ends, which wakes the monitor if it waits on it. The monitor closes the
            # pipe (closing it here too could close a reused descriptor).
            starting[0].kill()
            starting[0].join(timeout=STOP_MONITOR_S)
        self._monitor.join(timeout=STOP_MONITOR_S)
        self.front.stop()
        workers = list(self.workers)
        for w in workers:
            # a teacher's call to a worker that hangs holds its lock (up to ANSWER_TIMEOUT_S):
            # then the stop message is skipped and the process is killed below
            if not w.mu.acquire(timeout=0.5):
                continue
            try:
                w.conn.send(("stop", None))
            except OSError:
                pass
            finally:
                w.mu.release()
        deadline = time.monotonic() + STOP_WORKERS_S
        for w in workers:
            w.process.join(timeout=max(0.0, deadline - time.monotonic()))
            if w.process.is_alive():
                w.process.kill()
                w.process.join(timeout=STOP_MONITOR_S)
            w.conn.close()


def _end(proc: BaseProcess, conn: Connection) -> None:
    """Close a worker's pipe and end its process (it stops when its pipe closes)."""
    conn.close()
    proc.join(timeout=10)
    if proc.is_alive():
        proc.kill()
        proc.join()


class ClassroomFront:
    """The teacher's view of every worker's tabs: the pushed design and the goal are kept
    here and sent to each worker; rosters are merged (row ids ``worker * ROW_STRIDE + id``)."""

    def __init__(self, lab: LabWorkers, store: Any) -> None:
        self.lab = lab
        self.store = store
        self._pushed: Pushed | None = None
        self._goal: Goal | None = None
        self._mu = threading.Lock()  # one teacher action at a time
        lab.on_restart.append(self._resend)

    def _resend(self, worker: _Worker) -> None:
        """A restarted worker gets the pushed design and the goal (its tabs open on them)."""
        with self._mu:
            if self._pushed is not None:
                worker.call("show", self._pushed)
            if self._goal is not None:
                worker.call("goal", self._goal)

    @property
    def pushed(self) -> Pushed | None:
        return self._pushed

    @property
    def goal(self) -> Goal | None:
        return self._goal

    def roster(self) -> list[StudentRow]:
        rows = []
        for w, part in enumerate(self.lab.call_all("roster")):
            rows += [dataclasses.replace(r, id=w * ROW_STRIDE + r.id) for r in part]
        return rows

    def push(self, design_id: str) -> Pushed:
        pushed = pushed_design(self.store, design_id)
        with self._mu:
            self._pushed = pushed
            self.lab.call_all("show", pushed)
        return pushed

    def take_back(self) -> None:
        with self._mu:
            self._pushed = None
            self.lab.call_all("take_back")

    def set_goal(self, text: str, kind: str | None, modes: int, design_id: str | None = None) -> Goal:
        goal = make_goal(self.store, text, kind, modes, design_id)
        with self._mu:
            self._goal = goal
            self.lab.call_all("goal", goal)
        return goal

    def clear_goal(self) -> None:
        with self._mu:
            self._goal = None
            self.lab.call_all("goal", None)
