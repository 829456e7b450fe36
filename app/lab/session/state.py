"""A lab session's state: the immutable FK snapshot (:class:`Solved`), the timing read by
the benchmark, and the solved-state views every part of the session reads."""

from __future__ import annotations

import collections
import dataclasses
import threading
import time
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager, nullcontext
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import viser

from app.lab import layout
from app.lab.boards import Board
from app.lab.guard import SyncGuard, TabAlive
from kinematics import tracking
from robots import FKSolutions, ModeTracking, Primitive, Robot

if TYPE_CHECKING:
    from app.lab.panels import Panel
    from app.lab.panels.blocks import Worker
    from app.lab.session import Session


@dataclasses.dataclass(frozen=True)
class Solved:
    """The session's FK state at one instant: geometry, joints, every FK solution and the
    tracked label order (label i is solution ``order[i]``). Replaced whole, never mutated.

    ``tracked`` >= 0: a snapshot drawn from the checked continuation of one mode
    (:class:`robots.ModeTracking`): only label ``tracked`` is solved at ``q``, the other
    solutions are those of an earlier complete FK until the background refresh replaces the
    snapshot; -1: every solution is at ``q``."""

    g: Any
    q: np.ndarray
    fk: FKSolutions
    order: np.ndarray
    tracked: int = -1
    #: ``time.perf_counter()`` when a tracked snapshot was published (0 for the others)
    at: float = 0.0

    @property
    def stale(self) -> bool:
        """Whether the solutions other than the tracked one are of an earlier ``q``."""
        return self.tracked >= 0

    def pose(self, label: int) -> np.ndarray:
        return self.fk.pose[self.order[min(label, self.fk.count - 1)]]


@dataclasses.dataclass
class Timing:
    """Server time of the last update (ms), read by the benchmark and the status line."""

    last_ms: float = 0.0
    #: of which the FK (the checked continuation, or the complete FK when it gave up)
    solve_ms: float = 0.0


#: A tracked pose and its complete-FK member agree to this (max over the pose coordinates,
#: angles modulo 2 pi): both are Newton-polished roots, so the same root agrees to ~1e-12.
TRACK_AGREE = 1e-8

#: The background complete FK of a tracked move starts at most this often (seconds apart):
#: while a slider is dragged (5 moves per second in a class) the moves in between are
#: drawn from the tracked mode alone and one refresh follows the last of them. The Stewart
#: FK (a 40-path homotopy, ~15 ms) refreshed after every move was half the CPU of a
#: Stewart tab's slider move (``bench_classroom.py --per-robot``).
REFRESH_INTERVAL_S = 0.5


@dataclasses.dataclass(frozen=True)
class TrackRecord:
    """One slider move of a robot with :class:`robots.ModeTracking`: joints ``q``, the
    continued ``pose`` of the displayed mode, ``success`` (drawn from it; else the complete
    FK ran on the event path) and ``reason`` (why it was given up), ``ms`` the time taken."""

    q: np.ndarray
    pose: np.ndarray
    success: bool
    reason: str
    ms: float


@dataclasses.dataclass
class TrackStats:
    """How a tab's FK moves were solved: ``tracked`` moves drawn from the checked
    continuation of the displayed mode, ``gave_up`` continuations given up (the complete FK
    ran on the event path instead), ``refreshed`` complete sets published by the background
    refresh, of which ``disagreed`` did not contain the tracked pose (the labels then follow
    the complete set); ``history`` the last moves and ``refresh_ms`` the last refreshes'
    latencies (from the tracked move's publication to the complete set's, drawing included)."""

    tracked: int = 0
    gave_up: int = 0
    refreshed: int = 0
    disagreed: int = 0
    history: collections.deque[TrackRecord] = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=512)
    )
    refresh_ms: collections.deque[float] = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=512)
    )


class SessionState:
    """The per-tab state a session holds, and the read-only views of its FK snapshot shared
    by the ghost, control and view parts of :class:`app.lab.session.Session`."""

    client: viser.ClientHandle
    app: Any
    lock: threading.RLock
    timing: Timing
    robot: Robot
    g: Any
    q: np.ndarray
    mode: str
    solved: Solved | None
    selected: int
    working_mode: int
    ik_x: np.ndarray | None
    show_ghosts: bool
    highlight: set[str]
    boards: dict[str, Board]
    T_world_robot: np.ndarray | None
    panels: list[Panel]
    prims: list[Primitive]
    extent: float
    mobile: bool
    geometry_error: str
    _prev_features: np.ndarray | None
    _first_solve: bool
    _real_labels: list[int]
    _closed: bool
    _slider_moves: int
    _draining: bool
    _slider_read: np.ndarray | None
    _moves_mu: threading.Lock
    _syncing: SyncGuard
    view_dropdown: viser.GuiDropdownHandle[str]
    _ghost_lines: viser.LineSegmentsHandle | None
    _ghost_colors: dict[tuple[str, tuple[int, int, int]], tuple[int, int, int]]
    _ghost_handles: list[viser.IcosphereHandle]
    _ghost_labels: list[int]
    track_stats: TrackStats
    _refresher: Worker | None
    alive: TabAlive
    #: every background worker of the tab (panels' and the FK refresh), see :meth:`add_worker`
    workers: list[Worker]

    if TYPE_CHECKING:  # provided by the other parts of Session (each part type-checks alone)

        def _redraw(self, changed: set[str]) -> None: ...
        def select(self, label: int) -> None: ...
        def set_joints(self, q: np.ndarray, *, pose_hint: np.ndarray | None = None) -> None: ...
        def set_pose(self, x: np.ndarray, *, working_mode: int | None = None) -> None: ...
        def set_geometry(self, values: dict[str, Any] | Any, *, notify: bool = True) -> bool: ...
        def notify(self, message: str) -> None: ...
        def status(self, text: str) -> None: ...
        def viewport(self) -> layout.Viewport: ...
        def _apply_view(self) -> None: ...
        def _measure_extent(self) -> float: ...
        def _on_camera(self, _cam: object) -> None: ...

    def as_session(self) -> Session:
        """This part as the whole :class:`app.lab.session.Session` it is mixed into (what
        the panels, the geometry tab and the save controls are built on)."""
        return cast("Session", self)

    # ------------------------------------------------------------------ public state

    def add_worker(
        self,
        job: Callable[[], None],
        on_error: Callable[[Exception], None],
        *,
        board: Board | None = None,
        min_interval_s: float = 0.0,
    ) -> Worker:
        """A background :class:`app.lab.panels.blocks.Worker` of this tab: its drawing runs
        under the tab's :attr:`alive` guard, and it is listed in :attr:`workers` (what the
        gallery waits for before a screenshot)."""
        from app.lab.panels.blocks import Worker

        worker = Worker(job, on_error, board=board, min_interval_s=min_interval_s, alive=self.alive)
        self.workers.append(worker)
        return worker

    def connected(self) -> bool:
        """Whether the tab's websocket is still open. viser marks the client's message
        buffer done as soon as the socket closes, before the lab's disconnect callback
        closes the session: a background worker checks this before it writes."""
        if self._closed:
            return False
        buffer = getattr(self.client.gui, "_websock_interface", None)
        try:
            return not buffer.get_message_buffer().done  # type: ignore[union-attr]
        except AttributeError:  # viser's internals changed: assume open
            return True

    def dead_writes(self) -> AbstractContextManager[object]:
        """viser's scope for writes that may land after the socket closed without its
        "closed connection" warning: the rest of a write admitted while the tab was open
        (:class:`app.lab.guard.TabAlive`)."""
        buffer = getattr(self.client.gui, "_websock_interface", None)
        try:
            return buffer.get_message_buffer().sanctioned_dead_writes()  # type: ignore[union-attr]
        except AttributeError:  # viser's internals changed: no scope
            return nullcontext()

    @property
    def fk(self) -> FKSolutions | None:
        """Every FK solution at the current joints (of the latest snapshot)."""
        return None if self.solved is None else self.solved.fk

    @property
    def order(self) -> np.ndarray:
        """order[i] = index in ``fk`` of the solution carrying label i (tracking, 3.2.1)."""
        return np.arange(0) if self.solved is None else self.solved.order

    @property
    def x(self) -> np.ndarray:
        """Pose (complex) of the selected assembly mode."""
        snap = self.solved
        assert snap is not None
        return snap.pose(self.selected)

    @property
    def real_labels(self) -> list[int]:
        """Labels of the real solutions, one per distinct pose (multiple ones listed once)."""
        return self._real_labels

    def _distinct_real_labels(self) -> list[int]:
        assert self.fk is not None
        pose = np.real(self.fk.pose[self.order])
        real = self.fk.real[self.order]
        out: list[int] = []
        for lab in np.flatnonzero(real):
            if not out or np.abs(pose[out] - pose[lab]).max(axis=-1).min() > 1e-7:
                out.append(int(lab))
        return out

    def solution_labels(self) -> list[str]:
        """:meth:`solution_label` of every label (the assembly-mode menu), remembered while
        the labels' solutions keep their kinds and multiplicities (the Stewart's 40)."""
        assert self.fk is not None
        fk, order = self.fk, self.order
        key = (order.tobytes(), fk.real[order].tobytes(), np.asarray(fk.multiplicity)[order].tobytes())
        cached = getattr(self, "_labels_cache", None)
        if cached is None or cached[0] != key:
            cached = self._labels_cache = (key, [self.solution_label(i) for i in range(fk.count)])
        return cached[1]

    def solution_label(self, label: int) -> str:
        assert self.fk is not None
        idx = self.order[label]
        kind = "real" if self.fk.real[idx] else "complex"
        m = int(self.fk.multiplicity[idx])
        mult = f", x{m}" if m > 1 else ""
        return f"σ{label + 1} ({kind}{mult})"

    # ------------------------------------------------------------------ internals

    def _solve_fk(self, pose_hint: np.ndarray | None) -> None:
        """Solve the FK at ``self.q``: the displayed mode continued (checked) when the robot
        can (:meth:`_track_displayed_mode`, the complete set refreshed in the background),
        else the complete FK."""
        if self._track_displayed_mode(pose_hint):
            return
        t0 = time.perf_counter()
        fk = self.robot.fk(self.g, self.q)
        self.timing.solve_ms = 1e3 * (time.perf_counter() - t0)
        self._publish(fk, pose_hint)

    def _publish(self, fk: FKSolutions, pose_hint: np.ndarray | None, tracked: Solved | None = None) -> None:
        """Publish the complete solution set ``fk`` at ``self.q``, its labels continuing the
        previous ones; ``tracked``: the snapshot it refreshes, whose tracked label must stay
        on the same pose (the drawn robot does not move)."""
        feats = tracking.features(fk.pose, np.array(self.robot.pose_angular))
        if self._prev_features is not None and len(self._prev_features) == len(feats):
            order = tracking.match(self._prev_features, feats)
        else:
            order = np.arange(fk.count)
        if tracked is not None:
            order = self._keep_tracked_label(fk, order, tracked)
        order.setflags(write=False)
        selected = min(self.selected, fk.count - 1)
        if pose_hint is not None:
            d = np.abs(fk.pose[order] - pose_hint)
            ang = np.array(self.robot.pose_angular)
            d[:, ang] = np.abs(np.angle(np.exp(1j * (fk.pose[order][:, ang] - pose_hint[ang]))))
            selected = int(np.argmin(d.sum(axis=-1) + 1e3 * ~fk.real[order]))
        if not fk.real[order[selected]] and fk.real.any() and pose_hint is None and self._first_solve:
            selected = int(np.flatnonzero(fk.real[order])[0])
        # one assignment publishes the new state: a worker sees the old one or the new one
        self.solved = Solved(self.g, self.q.copy(), fk, order)
        self.selected = selected
        self._prev_features = feats[order]
        self._real_labels = self._distinct_real_labels()
        self._first_solve = False

    def _keep_tracked_label(self, fk: FKSolutions, order: np.ndarray, tracked: Solved) -> np.ndarray:
        """``order`` with the tracked label of ``tracked`` moved to the member of ``fk`` equal
        to its pose (:data:`TRACK_AGREE`); unchanged, and counted in ``disagreed``, when no
        real member is."""
        label = tracked.tracked
        d = _pose_distance(np.real(fk.pose), np.real(tracked.pose(label)), self.robot.pose_angular)
        d = np.where(fk.real, d, np.inf)
        j = int(np.argmin(d))
        if d[j] > TRACK_AGREE:
            self.track_stats.disagreed += 1
            return order
        order = order.copy()
        k = int(np.flatnonzero(order == j)[0])
        order[k], order[label] = order[label], j
        return order

    def _track_displayed_mode(self, pose_hint: np.ndarray | None = None) -> bool:
        """Continue the displayed real mode to ``self.q`` (:class:`robots.ModeTracking`) and
        publish it, the other solutions kept from the last snapshot until the background
        refresh; False (nothing published) when the robot cannot, the mode is not real, the
        continuation is not certain to have stayed on the mode, or (IK: ``pose_hint``, the
        pose the joints came from) it did not arrive at the hinted pose."""
        snap, robot = self.solved, self.robot
        if not isinstance(robot, ModeTracking) or snap is None or self._first_solve or snap.g is not self.g:
            return False
        label = min(self.selected, snap.fk.count - 1)
        idx = int(snap.order[label])
        if not snap.fk.real[idx]:
            return False
        t0 = time.perf_counter()
        t = robot.track_mode(self.g, np.real(snap.fk.pose[idx]), self.q)
        ms = 1e3 * (time.perf_counter() - t0)
        self.track_stats.history.append(TrackRecord(self.q.copy(), t.pose, t.success, t.reason, ms))
        if not t.success:
            self.track_stats.gave_up += 1
            return False
        if pose_hint is not None and _pose_distance(t.pose, pose_hint, robot.pose_angular) > TRACK_AGREE:
            return False  # the hinted pose is another mode: the complete FK finds its label
        pose = snap.fk.pose.copy()
        pose[idx] = t.pose
        fk = dataclasses.replace(snap.fk, pose=pose)
        self.solved = Solved(self.g, self.q.copy(), fk, snap.order, label, time.perf_counter())
        self.selected = label
        self._prev_features = tracking.features(pose[snap.order], np.array(robot.pose_angular))
        self.track_stats.tracked += 1
        self.timing.solve_ms = ms
        self._request_refresh()
        return True

    def _request_refresh(self) -> None:
        """Ask the tab's refresh worker (created on first use) for the complete FK."""
        if self._refresher is None:
            self._refresher = self.add_worker(
                self._refresh_solutions, lambda e: self.notify(f"FK: {e}"), min_interval_s=REFRESH_INTERVAL_S
            )
        self._refresher.request()

    def _refresh_solutions(self) -> None:
        """The background job: the complete FK at a tracked snapshot's joints, published (and
        drawn) unless a newer move replaced the snapshot meanwhile (it asked for its own)."""
        snap = self.solved
        if snap is None or not snap.stale or not self.alive.open:
            return
        fk = self.robot.fk(snap.g, snap.q)
        # the tab may have gone during the FK: then the guard ends the job, nothing is drawn
        with self.alive.drawing(), self.lock:
            if self.solved is not snap:
                return
            self._publish(fk, None, tracked=snap)
            self.track_stats.refreshed += 1
            self._redraw({"q"})
            self.track_stats.refresh_ms.append(1e3 * (time.perf_counter() - snap.at))


def _pose_distance(P: np.ndarray, x: np.ndarray, angular: Sequence[bool]) -> np.ndarray:
    """Max coordinate distance of real poses ``P (..., k)`` to ``x (k,)``, the ``angular``
    coordinates modulo 2 pi; shape ``P.shape[:-1]``."""
    d = np.abs(P - x)
    ang = np.array(angular, dtype=bool)
    d[..., ang] = np.abs(np.angle(np.exp(1j * d[..., ang])))
    return np.asarray(d.max(axis=-1))


def xyz(v: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """A 3-vector as a tuple of floats (viser skips re-sending an unchanged tuple)."""
    return float(v[0]), float(v[1]), float(v[2])
