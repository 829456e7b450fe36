"""A lab session's state: the immutable FK snapshot (:class:`Solved`), the timing read by
the benchmark, and the solved-state views every part of the session reads."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import viser

from app.lab import layout
from app.lab.boards import Board
from app.lab.guard import SyncGuard
from kinematics import tracking
from robots import FKSolutions, Robot

if TYPE_CHECKING:
    from app.lab.draw import RobotDrawing
    from app.lab.panels import Panel
    from app.lab.session import Session


@dataclasses.dataclass(frozen=True)
class Solved:
    """The session's FK state at one instant: geometry, joints, every FK solution and the
    tracked label order (label i is solution ``order[i]``). Replaced whole, never mutated."""

    g: Any
    q: np.ndarray
    fk: FKSolutions
    order: np.ndarray

    def pose(self, label: int) -> np.ndarray:
        return self.fk.pose[self.order[min(label, self.fk.count - 1)]]


@dataclasses.dataclass
class Timing:
    """Server time of the last update (ms), read by the benchmark and the status line."""

    last_ms: float = 0.0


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
    extent: float
    mobile: bool
    geometry_error: str
    _prev_features: np.ndarray | None
    _first_solve: bool
    _real_labels: list[int]
    _closed: bool
    _slider_moves: int
    _draining: bool
    _moves_mu: threading.Lock
    _syncing: SyncGuard
    view_dropdown: viser.GuiDropdownHandle[str]
    _ghosts: list[RobotDrawing]
    _ghost_handles: list[viser.IcosphereHandle]
    _ghost_labels: list[int]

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

    def solution_label(self, label: int) -> str:
        assert self.fk is not None
        idx = self.order[label]
        kind = "real" if self.fk.real[idx] else "complex"
        m = int(self.fk.multiplicity[idx])
        mult = f", x{m}" if m > 1 else ""
        return f"σ{label + 1} ({kind}{mult})"

    # ------------------------------------------------------------------ internals

    def _solve_fk(self, pose_hint: np.ndarray | None) -> None:
        fk = self.robot.fk(self.g, self.q)
        feats = tracking.features(fk.pose, np.array(self.robot.pose_angular))
        if self._prev_features is not None and len(self._prev_features) == len(feats):
            order = tracking.match(self._prev_features, feats)
        else:
            order = np.arange(fk.count)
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


def xyz(v: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """A 3-vector as a tuple of floats (viser skips re-sending an unchanged tuple)."""
    return float(v[0]), float(v[1]), float(v[2])
