"""A session's controls: the GUI built in the tab and the callbacks that turn its events into
session actions."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

import robots
from app.lab import layout
from app.lab.geometry_tab import GeometryTab
from app.lab.guard import SyncGuard, TypedBoxes, set_value
from app.lab.save_design import SaveDesignControls
from app.lab.session.state import SessionState

#: decimals of the IK tab's pose boxes when the server shows the current pose in them
POSE_DIGITS = 4


class Controls(SessionState):
    """The tab's GUI: robot, preset and view menus, the FK/IK/Geometry tabs and their callbacks."""

    def _show_working_modes(self, ik: Any) -> None:
        labels = []
        for i in range(ik.joints.shape[-2]):
            tag = "" if ik.real[i] else " (complex)"
            if ik.real[i] and not ik.within_limits[i]:
                tag = " (outside limits)"
            labels.append(f"{self.robot.working_mode_label(i)}{tag}")
        with self._syncing:
            if tuple(self.wm_dropdown.options) != tuple(labels):
                self.wm_dropdown.options = labels
            set_value(self.wm_dropdown, labels[self.working_mode])

    def _update_gui(self) -> None:
        assert self.fk is not None
        with self._moves_mu:
            # a newer slider move arrived while these joints were solved: the sliders already
            # show it (and the drain draws it next); writing these joints back would undo it
            newer_moves = self._slider_moves > 0
        # the slider values these joints were solved from (None: not solved from the sliders)
        read, self._slider_read = self._slider_read, None
        with self._syncing:
            for i, (h, v) in enumerate(zip(self.joint_sliders, self.q, strict=True)):
                if newer_moves or (read is not None and abs(read[i] - v) <= 1e-12):
                    # the slider shows the value solved, or a newer one whose event is still
                    # on its way (viser sets the value before the callback counts the move):
                    # a write-back would overwrite that newer value with this older one
                    continue
                if abs(h.value - v) > 1e-12:
                    set_value(h, float(v))
            options = self.solution_labels()
            if tuple(self.mode_dropdown.options) != tuple(options):
                self.mode_dropdown.options = options
            set_value(self.mode_dropdown, options[self.selected])
            self.typed_pose.show(np.real(self.x), POSE_DIGITS)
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
            self.tabs: viser.PanelHandle | viser.GuiTabGroupHandle = gui.add_panel()
            self.status_md = gui.add_markdown("")
            top: viser.GuiTabHandle | viser.GuiFolderHandle = self.tabs.add_tab("Robot")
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
            self.save_controls = SaveDesignControls(self.as_session())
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
                number = gui.add_number(name, 0.0, step=0.001)
                number.on_update(self._on_pose_number)
                self.pose_numbers.append(number)
            self.typed_pose = TypedBoxes(self.pose_numbers, self.alive)
            self.wm_dropdown = gui.add_dropdown("Working mode", ["1"])
            self.drag_checkbox = gui.add_checkbox("Drag the platform", False)
        self.geometry_error = ""  #: why the last design was refused, in words
        with self.tabs.add_tab("Geometry"):
            self.geometry_tab = GeometryTab(self.as_session())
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
        self.panels = [factory(self.as_session()) for factory in panels_for(self.robot)]
        self._redraw({"q", "geometry"})
        self._closed = False
        self.client.camera.on_update(self._on_camera)
        # A new tab starts from the server's initial camera (LabServer sets it to this
        # view); after a robot switch the LabServer calls ``apply_view``.

    # -- callbacks ----------------------------------------------------------------

    def _on_joint_slider(self, _e: object) -> None:
        """Slider events arrive on viser's thread pool, possibly out of order. One thread at
        a time drains a session's moves: it reads the sliders' latest values under the lock
        and loops while newer moves arrived meanwhile; any other event only counts its move
        and returns at once (a burst costs one FK per drawing, and a slow robot's events never
        hold pool threads that other tabs need)."""
        if self._syncing and getattr(_e, "client", None) is None:
            return  # the server's own write-back (viser calls back at once, with no client)
        with self._moves_mu:
            self._slider_moves += 1
            if self._draining:
                return
            self._draining = True
        try:
            while True:
                with self.lock:
                    with self._moves_mu:
                        if self._slider_moves == 0:
                            self._draining = False
                            return
                        self._slider_moves = 0
                    self.mode = "FK"
                    read = np.array([h.value for h in self.joint_sliders])
                    self._slider_read = read
                    try:
                        self.set_joints(read)
                    finally:
                        self._slider_read = None
        except BaseException:
            with self._moves_mu:
                self._draining = False
            raise

    def _on_pose_number(self, e: viser.GuiEvent[Any]) -> None:
        if self._syncing or e.client is None:  # the server's own write (the pose shown)
            return
        with self.lock:  # read and solved in one step: no write-back lands in between
            self.mode = "IK"
            self.set_pose(self.typed_pose.read())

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
                set_value(self.drag_checkbox, False)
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
                x = self.robot.drag_pose(self.g, np.array(h.position), np.array(h.wxyz), np.real(self.x))
                self.mode = "IK"
                self.set_pose(x)
                if getattr(e, "phase", "end") == "end":
                    # the gizmo's free axes turn with the platform (2RPR-PR: y turned by phi)
                    # while the pose keeps only its free coordinates: put the gizmo back on
                    # the platform the IK solved for
                    frame = self.robot.ee_frame(self.g, np.real(self.x))
                    if frame is not None:
                        h.position, h.wxyz = (np.asarray(a, dtype=float) for a in frame)

            self._drag_handle = h
        elif self._drag_handle is not None:
            self._drag_handle.remove()
            self._drag_handle = None

    def _on_preset(self, _e: object) -> None:
        g = self.robot.presets[self.preset_dropdown.value]
        with self._syncing:
            for k, h in self.geometry_numbers.items():
                set_value(h, float(getattr(g, k)))
        self.q = self.robot.home(g)
        self.set_geometry(g)
        self.set_joints(self.robot.home(g))

    def _on_robot(self, _e: object) -> None:
        kind = self.robot_dropdown.value
        if kind == self.robot.kind:
            return
        if self.app is not None:
            self.app.switch_robot(self.client, kind)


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
