"""Building blocks of the planar-robot panels (5R, 3RPR, 3RRR): a background recomputation
worker, trajectory playback, the joint-space slice board (fig. 4.10c-d) and the task-plane
workspace board (figs. 4.10a-b). No maths here: every curve comes from ``session.robot``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from app.lab.session import Session

SING_COLORS = {"parallel": (20, 20, 20), "serial": (200, 30, 160)}
PATH_COLOR = (150, 150, 150)
BOUNDARY_COLOR = (40, 60, 90)
CONIC_COLOR = (40, 80, 220)
CUSP_COLOR = (230, 120, 20)
SING_KEY = [
    ("parallel singularity", SING_COLORS["parallel"], "line"),
    ("serial singularity", SING_COLORS["serial"], "line"),
]


class Worker:
    """Runs ``job()`` in a daemon thread whenever :meth:`request` is called, coalescing
    requests that arrive while a job runs (so a dragged slider never queues up work)."""

    def __init__(self, job: Callable[[], None], on_error: Callable[[Exception], None]) -> None:
        self._job, self._on_error = job, on_error
        self._wake = threading.Event()
        self._closed = False
        self._idle = threading.Event()
        self._idle.set()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def request(self) -> None:
        self._idle.clear()
        self._wake.set()

    def wait_idle(self, timeout: float) -> bool:
        return self._idle.wait(timeout)

    def _loop(self) -> None:
        while True:
            self._wake.wait()
            if self._closed:
                return
            self._wake.clear()
            try:
                self._job()
            except Exception as exc:  # shown to the student, never kills the worker
                self._on_error(exc)
            if not self._wake.is_set():
                self._idle.set()

    def close(self) -> None:
        self._closed = True
        self._wake.set()


class Playback:
    """Plays a joint path ``(steps, n)`` through ``session.set_joints`` (FK mode) in a
    thread, with play/stop buttons and a progress bar added to the current GUI container."""

    def __init__(self, session: Session, label: str, path: Callable[[], np.ndarray]) -> None:
        gui = session.client.gui
        self.s, self.path = session, path
        self.play = gui.add_button(label, icon="player-play")
        self.stop = gui.add_button("Stop", icon="player-stop", visible=False)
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
                s.mode = "FK"
                s.set_joints(q)
                self.progress.value = 100.0 * (k + 1) / len(path)
                self._stop.wait(self.seconds / len(path))
        except Exception as exc:  # e.g. a FieldError from the robot: tell the student
            s.notify(f"Playback stopped: {exc}")
        finally:
            self.play.visible, self.stop.visible, self.progress.visible = True, False, False

    def close(self) -> None:
        self._stop.set()


class SliceBoard:
    """Planar slice of the joint-space singularity locus with one joint fixed (fig. 4.10c)
    and the current joint point, draggable to run the FK (fig. 4.10d).

    The robot provides ``singularities(g, fixed=name, value=v, samples=n)``; subclasses of
    the panel add overlays with :meth:`overlay`."""

    def __init__(
        self,
        session: Session,
        ranges: list[tuple[float, float]],
        samples: int,
        fixed: int,
        overlays: Callable[[int, float], dict[str, Any]] | None = None,
    ) -> None:
        self.s = session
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
            xlabel=f"{specs[free[0]].name} [{specs[free[0]].unit}]",
            ylabel=f"{specs[free[1]].name} [{specs[free[1]].unit}]",
        )
        self.board.key(SING_KEY + [("current joints (drag)", (230, 30, 30), "dot")])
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
        self.worker = Worker(self._compute, lambda e: session.notify(f"Slice: {e}"))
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

    def _on_fixed(self) -> None:
        self.fixed = list(self.s.robot.joint_names).index(self.fixed_dropdown.value)
        spec = self.s.robot.joint_specs(self.s.g)[self.fixed]
        self.value = float(self.s.q[self.fixed])
        self.value_slider.min, self.value_slider.max = spec.min, spec.max
        self.value_slider.value = self.value
        free = self.free
        specs = self.s.robot.joint_specs(self.s.g)
        self.board.set_ranges(self.ranges[free[0]], self.ranges[free[1]])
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
        cusps of the current slice in the background and marks them on the board."""
        self.cusps = np.zeros((0, len(self.s.robot.joint_names)))
        self._on_cusps = on_found
        self.find_button = self.s.client.gui.add_button("Find cusps in this slice")
        self.finder = Worker(self._find_cusps, lambda e: self.s.notify(f"Cusps: {e}"))
        self.find_button.on_click(lambda _e: self.finder.request())

    def _find_cusps(self) -> None:
        s = self.s
        self.s.status("searching the slice for cusps…")
        self.cusps = s.robot.cusps(s.g, self.fixed, self.value)
        self._draw_cusps()
        s.status(
            f"{len(self.cusps)} cusp(s) in the slice {s.robot.joint_names[self.fixed]} = {self.value:.4g}"
        )
        if self._on_cusps is not None:
            self._on_cusps(self.cusps)

    def _draw_cusps(self) -> None:
        self.board.hide("marker/cusp")
        for i, c in enumerate(getattr(self, "cusps", ())):
            if c[self.fixed] == self.value:
                self.board.marker(f"cusp{i}", c[self.free], CUSP_COLOR, radius=0.014)

    # -- drawing ------------------------------------------------------------------------

    def _compute(self) -> None:
        s = self.s
        fixed, value, g = self.fixed, self.value, s.g
        name = s.robot.joint_names[fixed]
        curves = s.robot.singularities(g, fixed=name, value=value, samples=self.samples)
        free = [j for j in range(len(s.robot.joint_names)) if j != fixed]
        for kind, color in SING_COLORS.items():
            lines = [c.joints[:, free] for c in curves if c.type == kind]
            self.board.curves(f"sing-{kind}", lines, color, thickness=0.006)
        if self.overlays is not None:
            self.overlays(fixed, value)
        self._drawn = (fixed, value, g)
        self._draw_cusps()
        n_par = sum(c.type == "parallel" for c in curves)
        self.info.content = f"{name} = {value:.4g}: {n_par} parallel-singularity arcs"

    def update(self, changed: set[str]) -> None:
        s = self.s
        if abs(float(s.q[self.fixed]) - self.value) > 1e-9:
            # the fixed joint moved elsewhere (FK slider, IK, playback): follow it
            self.value = float(s.q[self.fixed])
            self.value_slider.value = self.value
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


class WorkspaceBoard:
    """Constant-orientation (at the selected solution's phi) or reachable workspace of the
    platform point in the task plane, its border and (3RPR) the parallel-singularity conic
    (figs. 4.10a-b). The robot provides ``planar_workspace(g, phi)``."""

    def __init__(self, session: Session, xrange: tuple[float, float], yrange: tuple[float, float]):
        self.s = session
        self.board = session.board(
            "workspace",
            xrange=xrange,
            yrange=yrange,
            title="Workspace (figs. 4.10a-b)",
            xlabel=f"x [{session.robot.length_unit}]",
            ylabel=f"y [{session.robot.length_unit}]",
            equal=True,
        )
        self.board.key(
            [
                ("workspace boundary", BOUNDARY_COLOR, "line"),
                ("parallel-singularity conic", CONIC_COLOR, "line"),
                ("real FK solutions (click)", (40, 110, 200), "dot"),
            ]
        )
        gui = session.client.gui
        self.kind = gui.add_dropdown(
            "Workspace", ["constant orientation", "reachable"], initial_value="constant orientation"
        )
        self.info = gui.add_markdown("")
        self.kind.on_update(lambda _e: self.worker.request())
        self._phi: float | None = None
        self.worker = Worker(self._compute, lambda e: session.notify(f"Workspace: {e}"))
        self.worker.request()

    def _compute(self) -> None:
        s = self.s
        phi = None if self.kind.value == "reachable" else float(np.real(s.x[2]))
        w = s.robot.planar_workspace(s.g, phi)
        self.board.curves("boundary", w["boundary"], BOUNDARY_COLOR, thickness=0.005)
        self.board.curves("conic", w.get("singular", []), CONIC_COLOR, thickness=0.005)
        area = float(w["mask"].sum() * (w["x"][1] - w["x"][0]) * (w["y"][1] - w["y"][0]))
        what = "reachable" if phi is None else f"φ = {phi:+.3f} rad"
        self.info.content = f"{what}: area ≈ {area:.3g}"
        self._phi = phi

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            self.worker.request()
        elif self.kind.value != "reachable":
            phi = float(np.real(s.x[2]))
            if self._phi is None or abs(phi - self._phi) > 0.02:
                self._phi = phi
                self.worker.request()
        self.board.solution_markers(s, lambda x: x[:2])

    def close(self) -> None:
        self.worker.close()
