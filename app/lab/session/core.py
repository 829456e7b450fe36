"""One browser tab's lab: its robot, geometry, joints, chosen assembly mode and panels.

Model vs state: the :class:`robots.Robot` and its geometry are immutable models; this
:class:`Session` is the per-tab state (two students never move each other's robot). Data
flows one way: a GUI event calls ``set_joints`` / ``set_pose`` / ``set_geometry``, which ask
``robots/`` for the configuration and then redraw the robot and every panel. No maths here.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

import robots
from app.lab.boards import Board
from app.lab.draw import RobotDrawing
from app.lab.guard import TabAlive, TabClosed
from kinematics import FieldError
from robots import Primitive, Robot

if TYPE_CHECKING:
    from app.lab.panels import Panel
    from app.lab.panels.blocks import Worker

from app.lab.session.controls import Controls, _slider_scale
from app.lab.session.ghosts import Ghosts
from app.lab.session.state import Solved, Timing, TrackStats
from app.lab.session.views import Views


class Session(Controls, Ghosts, Views):
    """Per-tab state and the update pipeline; panels plug in through :mod:`app.lab.panels`."""

    def __init__(self, client: viser.ClientHandle, kind: str | None = None, *, app: Any = None):
        self.client = client
        self.app = app  # the LabServer (settings, shared services such as hardware or jobs)
        self.lock = threading.RLock()
        #: the guard of every background write to this tab (panels' workers, FK refresh)
        self.alive = TabAlive(self.connected, self.dead_writes)
        #: every background worker of the tab (panels' and the FK refresh), see add_worker
        self.workers: list[Worker] = []
        self.timing = Timing()
        self.track_stats = TrackStats()
        self._refresher = None  #: the background complete FK of a tracked move (Worker)
        self.robot: Robot = robots.get(kind) if kind else next(iter(robots.REGISTRY.values()))
        self.g: Any = self.robot.default_geometry
        self.q: np.ndarray = self.robot.home(self.g)
        self.mode: str = "FK"
        #: the FK state as one immutable snapshot (workers read it once, never a torn state)
        self.solved: Solved | None = None
        self.selected: int = 0
        self.working_mode: int = 0
        self.ik_x: np.ndarray | None = None
        self.show_ghosts = True
        self.highlight: set[str] = set()
        self.boards: dict[str, Board] = {}
        #: world pose (4 x 4) of the ``/robot`` drawing when a panel moves it, for framing
        self.T_world_robot: np.ndarray | None = None
        self.panels: list[Panel] = []
        self._prev_features: np.ndarray | None = None
        self._first_solve = True
        self._drawing: RobotDrawing | None = None
        #: the scene primitives of the drawn robot (panels read them instead of asking again)
        self.prims: list[Primitive] = []
        self._ghost_lines: viser.LineSegmentsHandle | None = None  #: every ghost's segments
        self._ghost_colors: dict[tuple[str, tuple[int, int, int]], tuple[int, int, int]] = {}
        self._ghost_handles: list[viser.IcosphereHandle] = []
        self._ghost_labels: list[int] = []  #: the mode label each ghost handle selects
        self._listeners: list[Callable[[set[str]], None]] = []
        self._slider_moves = 0  #: slider events not yet drawn (coalesced)
        self._draining = False  #: a pool thread is drawing this tab's slider moves
        self._slider_read: np.ndarray | None = None  #: the slider values being solved
        self._moves_mu = threading.Lock()  #: guards the two above
        self._closed = False
        try:
            self._build()
        except BaseException:
            for p in self.panels:  # a half-built session must not leave panel threads running
                p.close()
            raise

    # ------------------------------------------------------------------ actions

    def set_joints(self, q: np.ndarray, *, pose_hint: np.ndarray | None = None) -> None:
        """Move to joints ``q``; track labels; keep the selected assembly mode."""
        with self.lock:
            t0 = time.perf_counter()
            lo, hi = self.robot.joint_limits(self.g)
            self.q = np.clip(np.asarray(q, dtype=float), lo, hi)
            self._solve_fk(pose_hint)
            self._redraw({"q"})
            self.timing.last_ms = 1e3 * (time.perf_counter() - t0)

    def set_pose(self, x: np.ndarray, *, working_mode: int | None = None) -> None:
        """IK mode: place the end effector at ``x``. The working mode is ``working_mode`` when
        the student picks one, else the real one closest to the current joints (so typing or
        dragging a pose continues the current posture)."""
        with self.lock:
            ik = self.robot.ik(self.g, np.asarray(x, dtype=float))
            w = ik.joints.shape[-2]
            if working_mode is not None:
                self.working_mode = min(int(working_mode), w - 1)
            else:
                d = np.abs(ik.joints - self.q).max(axis=-1) + 1e9 * ~ik.real
                self.working_mode = int(np.argmin(d))
            self._show_working_modes(ik)
            if not ik.real[self.working_mode]:
                real = np.flatnonzero(ik.real)
                if len(real) == 0:
                    self.notify("Pose out of reach: no real inverse-kinematics solution.")
                    return
                self.working_mode = int(real[0])
            self.ik_x = np.asarray(x, dtype=float)
            self.ik = ik
            q = np.real(ik.joints[self.working_mode])
            if not ik.within_limits[self.working_mode]:
                self.status(f"working mode {self.working_mode + 1} violates the joint limits")
            self.set_joints(q, pose_hint=self.ik_x)

    def select(self, label: int) -> None:
        """Choose the displayed assembly mode (a real solution; complex ones are shown
        with their real parts and flagged as non-physical)."""
        with self.lock:
            self.selected = int(label)
            self._redraw({"selection"})

    def set_geometry(self, values: dict[str, Any] | Any, *, notify: bool = True) -> bool:
        """Apply a new design; returns False if invalid, the reason in words kept in
        :attr:`geometry_error` (and shown in a notice unless ``notify`` is False)."""
        with self.lock:
            try:
                g = (
                    values
                    if dataclasses.is_dataclass(values)
                    else self.robot.geometry({**dataclasses.asdict(self.g), **values})
                )
            except FieldError as exc:
                self.geometry_error = robots.field_message(exc)
                if notify:
                    self.notify(f"Invalid geometry: {self.geometry_error}")
                return False
            self.geometry_error = ""
            self.g = g
            self._prev_features = None
            self._first_solve = True
            lo, hi = self.robot.joint_limits(g)
            self.q = np.clip(self.q, lo, hi)
            for h, spec in zip(self.joint_sliders, self.robot.joint_specs(g), strict=True):
                h.min, h.max, h.step, _digits = _slider_scale(spec.min, spec.max)
            self._solve_fk(None)
            self._redraw({"geometry", "q"})
            return True

    def load_design(self, design: dict[str, Any]) -> None:
        """Open a saved design (:mod:`app.designs`, a share link): its geometry, joints, the
        assembly mode nearest the saved pose, the working mode and the saved camera."""
        with self.lock:
            if not self.set_geometry(design["geometry"]):
                return
            q = self.robot.parse_joints(design["joints"])
            try:
                hint: np.ndarray | None = np.asarray(self.robot.parse_pose(design["pose"]), dtype=float)
            except (FieldError, KeyError, TypeError, ValueError):
                hint = None
            if hint is not None and self.fk is not None and hint.shape != self.fk.pose.shape[-1:]:
                hint = None  # a pose that is not a coordinate vector (HyReCRo's T): by index
            self.mode = "FK"
            self.set_joints(q, pose_hint=hint)
            if hint is None and self.fk is not None:
                self.select(min(int(design.get("assembly_mode", 0)), self.fk.count - 1))
            self.working_mode = int(design.get("working_mode", 0))
        view = design.get("view")
        if view:
            cam = self.client.camera
            with self.client.atomic():
                cam.up_direction = tuple(view["up"])
                cam.position = tuple(view["position"])
                cam.look_at = tuple(view["look_at"])

    def set_highlight(self, names: set[str]) -> None:
        """Draw the named primitives in collision red (panels call this after a collision
        check); repaints the robot at once."""
        with self.lock:
            names = set(names)
            if names == self.highlight:
                return
            self.highlight = names
            if self._drawing is not None and self.fk is not None:
                self._drawing.update(self.robot.scene(self.g, self.q, np.real(self.x)), names)

    def on_change(self, callback: Callable[[set[str]], None]) -> None:
        """Register ``callback(changed)`` run after every redraw (panels use it)."""
        self._listeners.append(callback)

    def notify(self, message: str) -> None:
        self.client.add_notification("ParoLab", message, auto_close_seconds=6.0)

    def status(self, text: str) -> None:
        """Show ``text`` on the status line (panels' background workers call it, inside their
        :meth:`Worker.drawing`: nothing is written once the tab has gone)."""
        if self.status_md.content != text and self.alive.open:
            self.status_md.content = text

    # ------------------------------------------------------------------ internals

    def _redraw(self, changed: set[str]) -> None:
        assert self.fk is not None
        # a late slider event of a replaced session (its nodes would replace the new
        # session's nodes of the same names) or of a gone tab draws nothing: ``_closed`` is
        # set under this lock before the alive guard closes (a robot switch keeps the socket)
        if self._closed:
            return
        try:
            with self.alive.admitted(), self.client.atomic():
                self._redraw_open(changed)
        except TabClosed:
            return

    def _redraw_open(self, changed: set[str]) -> None:
        x = self.x
        prims = self.prims = self.robot.scene(self.g, self.q, np.real(x))
        if self._drawing is None:
            self._drawing = RobotDrawing(self.client.scene, "/robot", prims)
        else:
            self._drawing.update(prims, self.highlight)
        snap = self.solved
        if not (changed == {"q"} and snap is not None and snap.stale):
            # a tracked move keeps the other modes of the last complete set: the ghosts
            # drawn from it stay until the background refresh redraws them
            self._draw_ghosts()
        self._update_gui()
        for cb in self._listeners:
            cb(changed)

    def stop_background(self) -> None:
        """Stop the tab's background threads: the panels' and the complete-FK refresh (also
        when the tab has gone: the client's GUI is not touched). A background write under
        way finishes first; none starts after this."""
        self.alive.close()
        if self._refresher is not None:
            self._refresher.close()
        for p in self.panels:
            p.close()

    def close(self) -> None:
        with self.lock:  # a redraw in progress finishes first; later ones draw nothing
            self._closed = True
        cbs = self.client.camera._state.camera_cb  # viser has no "remove callback"
        if self._on_camera in cbs:
            cbs.remove(self._on_camera)
        self.stop_background()
        self.client.gui.reset()
        self.client.scene.reset()
