"""The joint-space slice board (fig. 4.10c-d): the singularity locus with one joint fixed,
the current joint point draggable to run the FK where it is dropped, and the cusps of the
slice. No maths here: every curve comes from ``session.robot``."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from app.lab.guard import set_value
from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, CUSP_COLOR, SING_COLORS, SING_KEY
from robots import CuspFinder, SliceSingularities

if TYPE_CHECKING:
    from app.lab.session import Session


class SliceBoard:
    """Planar slice of the joint-space singularity locus with one joint fixed (fig. 4.10c)
    and the current joint point, draggable to run the FK (fig. 4.10d).

    The robot is a :class:`robots.SliceSingularities` (and a :class:`robots.CuspFinder` for
    :meth:`add_cusp_finder`); the robot's panel adds overlays through ``overlays``."""

    def __init__(
        self,
        session: Session,
        ranges: list[tuple[float, float]],
        samples: int,
        fixed: int,
        overlays: Callable[[int, float], None] | None = None,
    ) -> None:
        self.s = session
        robot = session.robot
        if not isinstance(robot, SliceSingularities):
            raise TypeError(f"the {robot.kind} robot declares no SliceSingularities")
        self.robot = robot
        self.ranges = ranges
        self.samples = samples
        self.overlays = overlays
        names = session.robot.joint_names
        self.fixed = fixed
        self.value = float(session.q[self.fixed])
        self._drawn: tuple[int, float, Any] | None = None
        free = self.free
        specs = session.robot.joint_specs(session.g)
        self.board = session.board(
            "slice",
            xrange=ranges[free[0]],
            yrange=ranges[free[1]],
            title="Joint-space slice (fig. 4.10c)",
            xlabel=self._label(specs, free[0]),
            ylabel=self._label(specs, free[1]),
        )
        self.board.key(SING_KEY + [CURRENT_JOINTS_ENTRY])
        gui = session.client.gui
        self.fixed_dropdown = gui.add_dropdown("Fixed joint", list(names), initial_value=names[self.fixed])
        spec = specs[self.fixed]
        self.value_slider = gui.add_slider(
            "Fixed value", spec.min, spec.max, (spec.max - spec.min) / 500, self.value
        )
        self.info = gui.add_markdown("")
        self.fixed_dropdown.on_update(lambda _e: self._on_fixed())
        self.value_slider.on_update(lambda _e: self._on_value())
        self.board.on_click(self._goto)
        self.board.draggable("current", session.q[free], self._goto)
        self.worker = session.add_worker(
            self._compute, lambda e: session.notify(f"Slice: {e}"), board=self.board, min_interval_s=0.2
        )
        self.worker.request()

    @property
    def free(self) -> list[int]:
        return [j for j in range(len(self.s.robot.joint_names)) if j != self.fixed]

    # -- events -------------------------------------------------------------------------

    def _goto(self, uv: np.ndarray) -> None:
        q = self.s.q.copy()
        q[self.free] = np.asarray(uv, dtype=float)
        q[self.fixed] = self.value
        self.s.mode = "FK"
        self.s.set_joints(q)

    @staticmethod
    def _label(specs: Any, j: int) -> str:
        """The axis label of joint ``j``: its name and unit."""
        return f"{specs[j].name} [{specs[j].unit}]"

    def _on_fixed(self) -> None:
        self.fixed = list(self.s.robot.joint_names).index(self.fixed_dropdown.value)
        specs = self.s.robot.joint_specs(self.s.g)
        spec = specs[self.fixed]
        self.value = float(self.s.q[self.fixed])
        self.value_slider.min, self.value_slider.max = spec.min, spec.max
        set_value(self.value_slider, self.value)
        free = self.free
        self.board.xlabel, self.board.ylabel = self._label(specs, free[0]), self._label(specs, free[1])
        self.board.set_ranges(self.ranges[free[0]], self.ranges[free[1]])  # redraws the labels
        self.info.content = f"Slice plane: **{specs[free[0]].name}** (horizontal) × **{specs[free[1]].name}**"
        self.worker.request()

    def _on_value(self) -> None:
        v = float(self.value_slider.value)
        if abs(v - self.value) < 1e-12:
            return
        self.value = v
        q = self.s.q.copy()
        q[self.fixed] = v
        self.s.mode = "FK"
        self.s.set_joints(q)
        self.worker.request()

    # -- cusps (triple FK solutions) ---------------------------------------------------

    def add_cusp_finder(self, on_found: Callable[[np.ndarray], None] | None = None) -> None:
        """A "Find cusps" button (in the current GUI container) that asks the robot for the
        cusps of the current slice in the background and marks them on the board.
        ``on_found(cusps)`` runs on the worker's thread inside its drawing (it may write to
        the tab; it is not called once the tab has gone)."""
        self.cusps = np.zeros((0, len(self.s.robot.joint_names)))
        self._on_cusps = on_found
        self.find_button = self.s.client.gui.add_button("Find cusps in this slice")
        self.finder = self.s.add_worker(self._find_cusps, lambda e: self.s.notify(f"Cusps: {e}"))
        self.find_button.on_click(lambda _e: self.finder.request())

    def _find_cusps(self) -> None:
        s = self.s
        with self.finder.drawing():
            s.status("searching the slice for cusps…")
        robot = s.robot
        if not isinstance(robot, CuspFinder):
            raise TypeError(f"the {robot.kind} robot declares no CuspFinder")
        self.cusps = robot.cusps(s.g, self.fixed, self.value)
        with self.finder.drawing():
            self._draw_cusps()
            s.status(
                f"{len(self.cusps)} cusp(s) in the slice {s.robot.joint_names[self.fixed]} = {self.value:.4g}"
            )
            if self._on_cusps is not None:  # the panel's writes (its cusp list): the same guard
                self._on_cusps(self.cusps)

    def _draw_cusps(self) -> None:
        self.board.hide("marker/cusp")
        for i, c in enumerate(getattr(self, "cusps", ())):
            if c[self.fixed] == self.value:
                self.board.marker(f"cusp{i}", c[self.free], CUSP_COLOR, radius=0.014)

    # -- drawing ------------------------------------------------------------------------

    def _compute(self) -> None:
        s = self.s
        fixed, value, g = self.fixed, self.value, s.g  # g is replaced whole, never mutated
        name = s.robot.joint_names[fixed]
        curves = self.robot.singularities(g, fixed=name, value=value, samples=self.samples)
        free = [j for j in range(len(s.robot.joint_names)) if j != fixed]
        n_par = sum(c.type == "parallel" for c in curves)
        with self.worker.drawing():
            for kind, color in SING_COLORS.items():
                lines = [c.joints[:, free] for c in curves if c.type == kind]
                self.board.curves(f"sing-{kind}", lines, color, thickness=0.006)
            if self.overlays is not None:
                self.overlays(fixed, value)
            self._drawn = (fixed, value, g)
            self._draw_cusps()
            self.info.content = f"{name} = {value:.4g}: {n_par} parallel-singularity arcs"

    def update(self, changed: set[str]) -> None:
        s = self.s
        if abs(float(s.q[self.fixed]) - self.value) > 1e-9:
            # the fixed joint moved elsewhere (FK slider, IK, playback): follow it
            self.value = float(s.q[self.fixed])
            set_value(self.value_slider, self.value)
            self.worker.request()
        elif "geometry" in changed:
            self.worker.request()
        uv = s.q[self.free]
        self.board.marker("current", uv, (230, 30, 30), radius=0.02)
        self.board.move_draggable("current", uv)

    def close(self) -> None:
        self.worker.close()
        if hasattr(self, "finder"):
            self.finder.close()
