"""Design sweep in the workspace tab (thesis 6.2.1.3, figs. 6.2-6.3; sensitivity, 5.3.2): one
geometric parameter over a few values, one workspace job per value fanned out over the Dask
workers, every boundary overlaid in its own colour with a legend and a toggle per value.

The base request is the workspace panel's (method, cells, budget, type, current geometry);
the values come from :func:`app.jobs.sweep_values`, the default range from
:func:`app.jobs.sweep_range`, one shared box from :func:`app.jobs.suggest_sweep_box` (so the
boundaries share one grid), and the jobs from :meth:`app.jobs.JobManager.submit_sweep`. 2D
workspaces are overlaid on one board, 3D ones as clouds in the robot's frame; the panel's
"Show" and slice settings apply (a slice z = const overlays the cut boundaries, fig. 6.3).
"""

from __future__ import annotations

import dataclasses
import threading
from contextlib import suppress
from typing import TYPE_CHECKING, Any

import viser

from app import jobs as J
from app.lab.draw import LABEL_COLOR_NAMES, LABEL_COLORS
from app.lab.guard import TabClosed, set_progress, set_value
from app.lab.panels._workspace_view import add_cloud, jobs_for, watch, workspace_board
from kinematics import FieldError
from robots import geometry_to_dict, scalar_fields

if TYPE_CHECKING:
    from app.lab.panels.workspace import WorkspacePanel

#: most values of one sweep in the lab: one distinct colour each
MAX_VALUES = len(LABEL_COLORS)
BOARD = "design-sweep"


@dataclasses.dataclass
class SweepEntry:
    """One value of the last sweep: its job's final state and (unless failed) its result."""

    value: float
    status: str
    result: Any = None
    plan: Any = None
    error: str | None = None


class DesignSweep:
    """The "Design sweep" folder of :class:`app.lab.panels.workspace.WorkspacePanel`."""

    def __init__(self, panel: WorkspacePanel) -> None:
        self.panel = panel
        self.s = s = panel.s
        gui = s.client.gui
        names = list(scalar_fields(s.g))
        with gui.add_folder("Design sweep (figs. 6.2-6.3)"):
            gui.add_markdown(
                "One workspace per value of a geometric parameter, overlaid (sensitivity, 5.3.2); "
                "uses the method, cells and budget above."
            )
            self.parameter = gui.add_dropdown("Sweep parameter", names, initial_value=names[0])
            self.start = gui.add_number("Sweep from", 0.0, step=0.01)
            self.stop = gui.add_number("Sweep to", 0.0, step=0.01)
            self.count = gui.add_number("Sweep values", 3, step=1)
            self.run = gui.add_button("Run sweep", icon=viser.Icon.PLAYER_PLAY)
            self.cancel = gui.add_button("Cancel sweep", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.legend = gui.add_markdown("")
            self.show = gui.add_checkbox("Show sweep", True, visible=False)
            self.toggles = [
                gui.add_checkbox(f"value {i + 1}", True, visible=False) for i in range(MAX_VALUES)
            ]
        self.entries: list[SweepEntry] = []
        self.sweep_id: str | None = None
        self.children: list[str] = []
        self.completed = 0  #: finished sweeps (drawn or error shown)
        self._nodes: dict[int, viser.PointCloudHandle] = {}
        self._thread: threading.Thread | None = None
        self.default_range()
        self.parameter.on_update(lambda _e: self.default_range())
        self.run.on_click(lambda _e: self._start())
        self.cancel.on_click(lambda _e: self._cancel())
        for h in (self.show, *self.toggles):
            h.on_update(lambda _e: self._apply_visibility())
        for control in (panel.show, panel.slice_on, panel.slice_axis, panel.slice_value):
            control.on_update(lambda _e: self.draw())
        s.on_change(self.update)

    def default_range(self) -> None:
        """From/to around the current value of the chosen parameter (20 %, valid designs)."""
        lo, hi = J.sweep_range(self.s.robot.kind, geometry_to_dict(self.s.g), self.parameter.value)
        set_value(self.start, lo)
        set_value(self.stop, hi)

    # -- jobs ---------------------------------------------------------------------------

    def _start(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            self.s.notify("A design sweep is running: cancel it first")
            return
        try:
            values = J.sweep_values(
                float(self.start.value), float(self.stop.value), float(self.count.value), MAX_VALUES
            )
        except FieldError as exc:
            self.s.notify(f"Design sweep: {exc}")
            return
        self._thread = threading.Thread(target=self._run, args=(values,), daemon=True)
        self._thread.start()

    def _run(self, values: list[float]) -> None:
        """The sweep thread; its GUI writes go through the tab's guard
        (:class:`app.lab.guard.TabAlive`): once the tab has gone it cancels the sweep and
        ends without drawing."""
        s, panel = self.s, self.panel
        alive = s.alive
        manager = jobs_for(s)
        parameter = self.parameter.value
        self.sweep_id, self.children = None, []
        try:
            with alive.drawing():
                self.run.disabled = True
                self.cancel.visible = self.progress.visible = True
                set_progress(self.progress, 0.0)
                self.legend.content = "Finding one box for all designs and starting the jobs..."
            body = panel.body(panel.method.value, float(panel.beta.value))
            found = J.suggest_sweep_box(s.robot.kind, body, parameter, values, around=panel.around())
            with alive.drawing():
                box = panel.grid(found)
            self.sweep_id, self.children = manager.submit_sweep(
                s.robot.kind, {**body, "box": box}, parameter, values
            )
            states = watch(manager, self.children, self.progress, alive)
            with alive.drawing():
                self.entries = [
                    self._entry(manager, v, j, st)
                    for v, j, st in zip(values, self.children, states, strict=True)
                ]
                self.legend.content = self._legend(parameter, body["method"])
                self._label_toggles(parameter)
                self.draw()
        except TabClosed:  # the tab has gone (maybe before close() saw the sweep): cancel it
            if self.sweep_id is not None:
                manager.cancel(self.sweep_id)
        except Exception as exc:  # an invalid value or a cluster problem: tell the student
            with suppress(TabClosed), alive.drawing():
                self.legend.content = f"**Error**: {exc}"
                s.notify(f"Design sweep: {exc}")
        finally:
            with suppress(TabClosed), alive.drawing():
                self.run.disabled = False
                self.cancel.visible = self.progress.visible = False
            self.completed += 1

    @staticmethod
    def _entry(manager: J.JobManager, value: float, job: str, state: dict[str, Any]) -> SweepEntry:
        """A failed job (or one cancelled before it started) has no points; the others keep
        theirs (partial when cancelled)."""
        if state["status"] == "failed":
            return SweepEntry(value, "failed", error=state.get("error"))
        try:
            res, plan = manager.result(job)
        except J.JobNotReady:
            return SweepEntry(value, state["status"], error="no points (cancelled before it started)")
        return SweepEntry(value, state["status"], res, plan)

    def _cancel(self) -> None:
        if self.sweep_id is not None and self._thread is not None and self._thread.is_alive():
            jobs_for(self.s).cancel(self.sweep_id)

    # -- legend and drawing -------------------------------------------------------------

    def _legend(self, parameter: str, method: str) -> str:
        lines = [
            f"**{parameter}** sweep ({method}, one box for all values):",
            "",
            f"| colour | {parameter} | cells | boundary | s |",
            "|---|---|---|---|---|",
        ]
        for i, e in enumerate(self.entries):
            chip = f"`{_hex(LABEL_COLORS[i])}`"
            if e.result is None:
                lines.append(f"| {chip} | {e.value:.4g} | **{e.status}**: {e.error} | | |")
                continue
            r = e.result
            stopped = "" if e.status == "done" else f" ({e.status})"
            lines.append(
                f"| {chip} | {e.value:.4g} | {r.cells_reached:,} | {r.boundary_cells:,} | "
                f"{r.seconds:.1f}{stopped} |"
            )
        return "\n".join(lines)

    def _label_toggles(self, parameter: str) -> None:
        self.show.visible = bool(self.entries)
        for i, h in enumerate(self.toggles):
            if i < len(self.entries):
                e = self.entries[i]
                set_value(h, True)
                h.label = f"{parameter} = {e.value:.4g} ({LABEL_COLOR_NAMES[i]})"
                h.disabled = e.result is None
            h.visible = i < len(self.entries)

    def draw(self) -> None:
        """(Re)draw every value's points, then apply the visibility toggles."""
        scene = self.s.client.scene
        for node in self._nodes.values():
            node.remove()
        self._nodes = {}
        board = self.s.boards.get(BOARD)
        if board is not None:
            board.hide("points/")
        for i, e in enumerate(self.entries):
            if e.result is None:
                continue
            pts = self.panel.points(e.result)
            if e.result.grid.d == 2:
                board = workspace_board(self.s, BOARD, "Design sweep", e.result, e.plan)
                board.points(f"sweep-{i}", pts, LABEL_COLORS[i], size=0.012)
            else:
                cloud = add_cloud(scene, f"/panels/sweep/{i}", e.result, pts, LABEL_COLORS[i])
                if cloud is not None:
                    self._nodes[i] = cloud
        self._apply_visibility()

    def visible(self, i: int) -> bool:
        """Whether value ``i`` is shown: it has points, the sweep and its own toggle are on."""
        return bool(self.entries[i].result is not None and self.show.value and self.toggles[i].value)

    def _apply_visibility(self) -> None:
        board = self.s.boards.get(BOARD)
        for i in range(len(self.entries)):
            if i in self._nodes:
                self._nodes[i].visible = self.visible(i)
            elif board is not None:
                board.set_visible(f"points/sweep-{i}", self.visible(i))

    # -- panel protocol -----------------------------------------------------------------

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self.default_range()

    def close(self) -> None:
        self._cancel()


def _hex(rgb: tuple[int, int, int]) -> str:
    """``#rrggbb`` (the GUI's markdown shows a colour chip next to it)."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)
