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
from app.lab import layout
from app.lab.boards import Board
from app.lab.draw import RobotDrawing, label_color
from app.lab.geometry_tab import GeometryTab
from app.lab.guard import SyncGuard
from kinematics import FieldError, tracking
from robots import Box, FKSolutions, Polygon, Primitive, Robot, Segment

if TYPE_CHECKING:
    from app.lab.panels import Panel

GHOST_TINT = (255, 255, 255)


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


class Session:
    """Per-tab state and the update pipeline; panels plug in through :mod:`app.lab.panels`."""

    def __init__(self, client: viser.ClientHandle, kind: str | None = None, *, app: Any = None):
        self.client = client
        self.app = app  # the LabServer (settings, shared services such as hardware or jobs)
        self.lock = threading.RLock()
        self.timing = Timing()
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
        self._ghosts: list[RobotDrawing] = []
        self._ghost_handles: list[viser.IcosphereHandle] = []
        self._listeners: list[Callable[[set[str]], None]] = []
        self._slider_moves = 0  #: slider events not yet drawn (coalesced under the lock)
        try:
            self._build()
        except BaseException:
            for p in self.panels:  # a half-built session must not leave panel threads running
                p.close()
            raise

    # ------------------------------------------------------------------ public state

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

    def _show_working_modes(self, ik: Any) -> None:
        labels = []
        for i in range(ik.joints.shape[-2]):
            tag = "" if ik.real[i] else " (complex)"
            if ik.real[i] and not ik.within_limits[i]:
                tag = " (outside limits)"
            labels.append(f"{i + 1}{tag}")
        with self._syncing:
            if tuple(self.wm_dropdown.options) != tuple(labels):
                self.wm_dropdown.options = labels
            self.wm_dropdown.value = labels[self.working_mode]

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
        if self.status_md.content != text:
            self.status_md.content = text

    # ------------------------------------------------------------------ boards

    def board(self, name: str, **kwargs: Any) -> Board:
        """The board ``name`` (created hidden; the current view places the boards it shows)."""
        if name in self.boards:
            return self.boards[name]
        b = Board(self.client.scene, name, self.extent * 2.0, **kwargs)
        b.visible = False
        self.boards[name] = b
        self._refresh_views()
        return b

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

    def _redraw(self, changed: set[str]) -> None:
        assert self.fk is not None
        with self.client.atomic():
            x = self.x
            prims = self.robot.scene(self.g, self.q, np.real(x))
            if self._drawing is None:
                self._drawing = RobotDrawing(self.client.scene, "/robot", prims)
            else:
                self._drawing.update(prims, self.highlight)
            self._draw_ghosts()
            self._update_gui()
            for cb in self._listeners:
                cb(changed)

    def _draw_ghosts(self) -> None:
        assert self.fk is not None
        labels = [lab for lab in self.real_labels if lab != self.selected] if self.show_ghosts else []
        for i, lab in enumerate(labels):
            prims = self.robot.scene(self.g, self.q, np.real(self.fk.pose[self.order[lab]]))
            tint = label_color(lab)
            if i < len(self._ghosts):
                self._ghosts[i].tint = tint
                self._ghosts[i].update(prims)
                self._ghosts[i].set_visible(True)
            else:
                self._ghosts.append(
                    RobotDrawing(self.client.scene, f"/ghosts/{i}", prims, tint=tint, line_scale=0.45)
                )
            self._ghost_handle(i, lab, _anchor(prims))
        for j in range(len(labels), len(self._ghosts)):
            self._ghosts[j].set_visible(False)
            if j < len(self._ghost_handles):
                self._ghost_handles[j].visible = False

    def _ghost_handle(self, i: int, label: int, position: np.ndarray) -> None:
        """The small clickable ball on a ghost's platform: click it to choose that mode
        (PaRoLa's "small circle", 4.4.1)."""
        if i >= len(self._ghost_handles):
            h = self.client.scene.add_icosphere(
                f"/ghost_handles/{i}",
                radius=0.06 * self.extent,
                color=label_color(label),
                subdivisions=2,
            )
            h._label = label  # type: ignore[attr-defined]

            @h.on_click
            def _(_e: object, h: viser.IcosphereHandle = h) -> None:
                self.select(h._label)  # type: ignore[attr-defined]

            self._ghost_handles.append(h)
        h = self._ghost_handles[i]
        h._label = label  # type: ignore[attr-defined]
        h.color = label_color(label)
        h.position = tuple(float(v) for v in position)
        h.visible = True

    def _update_gui(self) -> None:
        assert self.fk is not None
        with self._syncing:
            for h, v in zip(self.joint_sliders, self.q, strict=True):
                if abs(h.value - v) > 1e-12:
                    h.value = float(v)
            options = [self.solution_label(i) for i in range(self.fk.count)]
            if tuple(self.mode_dropdown.options) != tuple(options):
                self.mode_dropdown.options = options
            self.mode_dropdown.value = options[self.selected]
            x = self.x
            for h, v in zip(self.pose_numbers, np.real(x), strict=True):
                h.value = round(float(v), 4)
            real = bool(self.fk.real[self.order[self.selected]])
            n_real = len(self.real_labels)
            warn = "" if real else " — **complex: no physical posture (real parts drawn)**"
            self.status(
                f"{n_real} real assembly mode(s) of {self.fk.count}; showing "
                f"{self.solution_label(self.selected)}{warn}"
            )

    # ------------------------------------------------------------------ GUI

    def _build(self) -> None:
        from app.lab.panels import panels_for

        gui = self.client.gui
        self._syncing = SyncGuard()  # true while the server itself writes widget values
        self.extent = self._measure_extent()
        # On a phone (viser's bottom sheet below 576 CSS px) the controls go into a standalone
        # panel, which the sheet shows as one collapsed row: the sheet opens as a bar with the
        # status line, and the robot and plots are framed above it.
        self.mobile = self.viewport().width < layout.MOBILE_MAX_PX
        if self.mobile:
            self.tabs = gui.add_panel()
            self.status_md = gui.add_markdown("")
            top = self.tabs.add_tab("Robot")
        else:
            top = gui.add_folder("Robot", order=0)
        with top:
            self.robot_dropdown = gui.add_dropdown(
                "Robot", [r.kind for r in robots.REGISTRY.values()], initial_value=self.robot.kind
            )
            self.preset_dropdown = gui.add_dropdown("Preset", list(self.robot.presets))
            self.view_dropdown = gui.add_dropdown("View", ["Robot"])
            if not self.mobile:
                self.status_md = gui.add_markdown("")
        if not self.mobile:
            self.tabs = gui.add_tab_group(order=1)
        fk_tab = self.tabs.add_tab("FK")
        with fk_tab:
            self.joint_sliders = []
            for spec, v in zip(self.robot.joint_specs(self.g), self.q, strict=True):
                lo, hi, step, digits = _slider_scale(spec.min, spec.max)
                h = gui.add_slider(
                    f"{spec.name} [{spec.unit}]",
                    lo,
                    hi,
                    step,
                    float(np.clip(round(float(v), digits), lo, hi)),
                    marks=((lo, f"{spec.min:.4g}"), (hi, f"{spec.max:.4g}")),
                )
                h.on_update(self._on_joint_slider)
                self.joint_sliders.append(h)
            self.mode_dropdown = gui.add_dropdown("Assembly mode", ["σ1"])
            self.ghost_checkbox = gui.add_checkbox("Show other modes (ghosts)", True)
        ik_tab = self.tabs.add_tab("IK")
        with ik_tab:
            self.pose_numbers = []
            for name in self.robot.pose_names:
                h = gui.add_number(name, 0.0, step=0.001)
                h.on_update(self._on_pose_number)
                self.pose_numbers.append(h)
            self.wm_dropdown = gui.add_dropdown("Working mode", ["1"])
            self.drag_checkbox = gui.add_checkbox("Drag the platform", False)
        self.geometry_error = ""  #: why the last design was refused, in words
        with self.tabs.add_tab("Geometry"):
            self.geometry_tab = GeometryTab(self)
            self.geometry_numbers = self.geometry_tab.scalar_handles

        self.robot_dropdown.on_update(self._on_robot)
        self.preset_dropdown.on_update(self._on_preset)
        self.view_dropdown.on_update(lambda _e: self._apply_view())
        self.mode_dropdown.on_update(self._on_mode_dropdown)
        self.ghost_checkbox.on_update(self._on_ghost_checkbox)
        self.wm_dropdown.on_update(self._on_working_mode)
        self.drag_checkbox.on_update(self._on_drag_checkbox)
        self._drag_handle: viser.TransformControlsHandle | None = None

        self._solve_fk(None)
        self._redraw({"q", "geometry"})
        self.panels = [factory(self) for factory in panels_for(self.robot)]
        self._redraw({"q", "geometry"})
        self._closed = False
        self.client.camera.on_update(self._on_camera)
        # A new tab starts from the server's initial camera (LabServer sets it to this
        # view); after a robot switch the LabServer calls ``apply_view``.

    def _measure_extent(self) -> float:
        """Half-size of the robot drawing at home (sets board sizes and camera distance); also
        keeps the drawing's bounding box for framing."""
        fk = self.robot.fk(self.g, self.q)
        real = np.flatnonzero(fk.real)
        x = np.real(fk.pose[real[0] if len(real) else 0])
        prims = self.robot.scene(self.g, self.q, x)
        self._robot_box = _bbox(prims)
        return _extent(prims)

    def _refresh_views(self) -> None:
        names = ["Robot", *[b.title for b in self.boards.values()], "All"]
        if tuple(self.view_dropdown.options) != tuple(names):
            self.view_dropdown.options = names

    def viewport(self) -> layout.Viewport:
        """The tab's canvas in CSS pixels as last reported (a 1076 x 900 desktop canvas until
        then); a change of viser's render resolution alone keeps the same viewport."""
        try:
            cam = self.client.camera
            size = (int(cam.image_width), int(cam.image_height))
        except (AttributeError, AssertionError, TypeError, ValueError):
            return layout.Viewport(1076.0, 900.0)
        if size[0] <= 0 or size[1] <= 0:
            return layout.Viewport(1076.0, 900.0)
        last = getattr(self, "_canvas", None)
        if last is None:
            dpr = layout.guess_dpr(*size)
        else:
            dpr = layout.canvas_dpr(last[0], size, last[1])
        self._canvas = (size, dpr)
        return layout.Viewport.from_canvas(*size, dpr=dpr)

    def view_boards(self, view: str) -> list[Board]:
        """The boards that ``view`` shows beside the robot."""
        if view == "All":
            return list(self.boards.values())
        return [b for b in self.boards.values() if b.title == view]

    def view_layout(self, view: str, vp: layout.Viewport | None = None) -> layout.ViewLayout:
        """Camera and board placement for ``view`` ("Robot", a board's title, or "All"): the
        robot and the boards in a grid filling the free canvas, boards face-on
        (:mod:`app.lab.layout`). Planar robots are seen from above, spatial ones obliquely."""
        vp = vp or self.viewport()
        if self.robot.planar:
            plane = layout.ScreenPlane.looking(np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]))
        else:
            plane = layout.ScreenPlane.looking(np.array([1.8, -2.2, 1.4]), np.array([0.0, 0.0, 1.0]))
        lo, hi = self._robot_box
        corners = np.array(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij")).reshape(3, -1).T
        if self.T_world_robot is not None:  # a panel has moved the drawing (HyReCRo climbing)
            T = self.T_world_robot
            corners = corners @ T[:3, :3].T + T[:3, 3]
            lo, hi = corners.min(axis=0), corners.max(axis=0)
        span = max(np.ptp(corners @ plane.right), np.ptp(corners @ plane.up), 1e-3)
        if not self.robot.planar:  # the near half of a 3D robot looks larger in perspective
            span *= 1.12
        boards = self.view_boards(view)
        try:
            fov = float(self.client.camera.fov)
        except (AttributeError, AssertionError, TypeError, ValueError):
            fov = np.deg2rad(50.0)
        args = (vp, plane, (lo + hi) / 2, 1.08 * span, 2.0 * self.extent, len(boards), fov)
        lay = layout.solve(*args, max((b.key_rows(2) for b in boards), default=0))
        if boards and 2.0 * self.extent / lay.world_per_px < layout.KEY_TWO_COLUMNS_PX:
            lay = layout.solve(*args, max(b.key_rows(1) for b in boards))  # narrow: one column
            lay = dataclasses.replace(lay, key_columns=1)
        return lay

    def view_camera(self, view: str) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float]] | None:
        """Camera (position, look_at, up) framing ``view``."""
        if view not in ("Robot", "All") and not self.view_boards(view):
            return None
        lay = self.view_layout(view)
        return lay.position, lay.look_at, tuple(float(v) for v in lay.up)  # type: ignore[return-value]

    def _apply_view(self) -> None:
        """Lay the chosen view out: place its boards, hide the others, move the camera."""
        view = self.view_dropdown.value
        if view not in ("Robot", "All") and not self.view_boards(view):
            return
        lay = self.view_layout(view)
        shown = self.view_boards(view)
        with self.client.atomic():
            for b in self.boards.values():
                if b not in shown:
                    b.visible = False
            for b, origin in zip(shown, lay.board_origins, strict=True):
                b.place(origin, lay.rotation, lay.world_per_px, lay.key_columns)
            self._send_camera(lay)
        self._laid_out_for = self.viewport()
        self._last_layout = lay

    def _send_camera(self, lay: layout.ViewLayout) -> None:
        cam = self.client.camera
        # viser keeps look_at - position when the position is set: position first.
        cam.up_direction = tuple(float(v) for v in lay.up)
        cam.position = tuple(float(v) for v in lay.position)
        cam.look_at = tuple(float(v) for v in lay.look_at)

    def _reverted_to_initial_camera(self) -> bool:
        """A tab still starting up applies the server's initial camera (which framed the first
        tab's robot) after the camera this session sent: it then reports that camera."""
        lay = getattr(self, "_last_layout", None)
        server = getattr(self.app, "server", None)
        if lay is None or server is None:
            return False
        initial = np.asarray(server.initial_camera.look_at, dtype=float)
        reported = np.asarray(self.client.camera.look_at, dtype=float)
        tol = 1e-6 * max(self.extent, 1e-9)
        elsewhere = not np.allclose(initial, lay.look_at, atol=tol)
        return bool(elsewhere and np.allclose(reported, initial, atol=tol))

    def _on_camera(self, _cam: object) -> None:
        """Re-lay the view out when the canvas changes size (window resized, phone turned)."""
        if self._closed:
            return
        if self._reverted_to_initial_camera():
            with self.client.atomic():
                self._send_camera(self._last_layout)  # type: ignore[arg-type]
            return
        if self.viewport() != getattr(self, "_laid_out_for", None):
            self._apply_view()

    # -- callbacks ----------------------------------------------------------------

    def _on_joint_slider(self, _e: object) -> None:
        """Slider events arrive on viser's thread pool, possibly out of order: the first to
        get the lock reads the sliders' latest values, and events it has made stale return at
        once (only the newest position matters; a burst costs one FK, not one per event)."""
        if self._syncing:
            return
        self._slider_moves += 1
        with self.lock:
            if self._slider_moves == 0:
                return  # a move that came after this event has already been drawn
            self._slider_moves = 0
            self.mode = "FK"
            self.set_joints(np.array([h.value for h in self.joint_sliders]))

    def _on_pose_number(self, _e: object) -> None:
        if self._syncing:
            return
        self.mode = "IK"
        self.set_pose(np.array([h.value for h in self.pose_numbers]))

    def _on_mode_dropdown(self, _e: object) -> None:
        if self._syncing or self.fk is None:
            return
        options = list(self.mode_dropdown.options)
        if self.mode_dropdown.value in options:
            self.select(options.index(self.mode_dropdown.value))

    def _on_ghost_checkbox(self, _e: object) -> None:
        self.show_ghosts = bool(self.ghost_checkbox.value)
        with self.lock:
            self._redraw({"selection"})

    def _on_working_mode(self, _e: object) -> None:
        if self._syncing:
            return
        options = list(self.wm_dropdown.options)
        if self.wm_dropdown.value in options:
            self.set_pose(np.real(self.x), working_mode=options.index(self.wm_dropdown.value))

    def _on_drag_checkbox(self, _e: object) -> None:
        if self.drag_checkbox.value:
            frame = self.robot.ee_frame(self.g, np.real(self.x))
            if frame is None:
                self.notify("This robot has no draggable end effector; type the pose instead.")
                self.drag_checkbox.value = False
                return
            pos, wxyz = frame
            axes, rot = self.robot.ee_dofs
            h = self.client.scene.add_transform_controls(
                "/ik_handle",
                scale=0.5 * self.extent,
                position=pos,
                wxyz=wxyz,
                active_axes=axes,
                disable_rotations=not rot,
                depth_test=False,
            )

            @h.on_update
            def _(e: object) -> None:
                x = self.robot.pose_from_frame(self.g, np.array(h.position), np.array(h.wxyz))
                self.mode = "IK"
                self.set_pose(x)
                if getattr(e, "phase", "end") == "end":
                    # the gizmo's free axes turn with the platform (2RPR-PR: y turned by phi)
                    # while the pose keeps only its free coordinates: put the gizmo back on
                    # the platform the IK solved for
                    frame = self.robot.ee_frame(self.g, np.real(self.x))
                    if frame is not None:
                        h.position, h.wxyz = (tuple(float(v) for v in a) for a in frame)

            self._drag_handle = h
        elif self._drag_handle is not None:
            self._drag_handle.remove()
            self._drag_handle = None

    def _on_preset(self, _e: object) -> None:
        g = self.robot.presets[self.preset_dropdown.value]
        with self._syncing:
            for k, h in self.geometry_numbers.items():
                h.value = float(getattr(g, k))
        self.q = self.robot.home(g)
        self.set_geometry(g)
        self.set_joints(self.robot.home(g))

    def _on_robot(self, _e: object) -> None:
        kind = self.robot_dropdown.value
        if kind == self.robot.kind:
            return
        if self.app is not None:
            self.app.switch_robot(self.client, kind)

    def close(self) -> None:
        self._closed = True
        cbs = self.client.camera._state.camera_cb  # viser has no "remove callback"
        if self._on_camera in cbs:
            cbs.remove(self._on_camera)
        for p in self.panels:
            p.close()
        self.client.gui.reset()
        self.client.scene.reset()


def _extent(prims: list[Primitive]) -> float:
    pts = []
    for p in prims:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Box | Polygon):
            pts += [p.center] if isinstance(p, Box) else list(p.points)
        else:
            pts.append(p.center)
    a = np.abs(np.array(pts, dtype=float))
    return float(max(a.max(), 1e-3)) * 1.15


def _slider_scale(lo: float, hi: float) -> tuple[float, float, float, int]:
    """A joint slider's (min, max, step, decimals): the step shows four significant digits of
    the largest value (0.001 for lengths up to 10 and for angles in radians), and the ends are
    rounded inward to it, because viser shows as many decimals as the finest of the value,
    the ends and the step (0.022000000000000002 would show seven)."""
    digits = max(0, 3 - int(np.floor(np.log10(max(abs(lo), abs(hi), 1e-12)))))
    scale = 10.0**digits
    lo_r = round(float(np.ceil(lo * scale - 1e-6)) / scale, digits)
    hi_r = round(float(np.floor(hi * scale + 1e-6)) / scale, digits)
    return lo_r, hi_r, round(1.0 / scale, digits), digits


def _bbox(prims: list[Primitive]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (lo, hi) of a drawing's points, padded by the ball radii."""
    pts = []
    for p in prims:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Box):
            c, h = np.asarray(p.center, float), np.asarray(p.size, float) / 2
            pts += [c - h, c + h]
        elif isinstance(p, Polygon):
            pts += list(p.points)
        else:
            r = float(getattr(p, "radius", 0.0))
            c = np.asarray(p.center, float)
            pts += [c - r, c + r]
    a = np.array(pts, dtype=float).reshape(-1, 3)
    return a.min(axis=0), a.max(axis=0)


def _anchor(prims: list[Primitive]) -> np.ndarray:
    """Where a ghost's handle goes: the platform's centre."""
    plat = [p for p in prims if getattr(p, "role", "") == "platform"]
    pts = []
    for p in plat:
        if isinstance(p, Segment):
            pts += [p.start, p.end]
        elif isinstance(p, Polygon):
            pts += list(p.points)
        elif isinstance(p, Box):
            pts.append(p.center)
    if not pts:
        pts = [p.end for p in prims if isinstance(p, Segment)][-1:]
    return np.mean(np.array(pts, dtype=float), axis=0)
