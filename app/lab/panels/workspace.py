"""Sampled-workspace panel for every robot (thesis ch. 6; PaRoLa fig. 4.10a-b): Monte Carlo
or Gaussian Growth as a background job, with a percentage and the time left next to the Run
button, cancel, the result drawn as soon as it is ready (a board for 2D; a translucent
boundary surface around the robot plus the plane slice of fig. 6.9 for 3D), show/hide,
clear, opacity and point size, export, a side-by-side comparison of methods at equal time
(figs. 6.8, 6.11, 6.13), and a design sweep overlaid (figs. 6.2-6.3,
:mod:`app.lab.panels.sweep`).

The time budget counts from the click: the box search gets a share of it and the job gets
the deadline (click + budget). Only the workspace types and constraints the robot can compute
are offered (:func:`app.jobs.workspace_modes`).

No maths here: the box comes from :func:`app.jobs.suggest_box`, the jobs run on the shared
:class:`app.jobs.JobManager` (``session.app.services["jobs"]``; a lab started without the
REST API gets its own in-process cluster), and every drawn array comes from the
:class:`kinematics.workspace.WorkspaceResult` and :mod:`kinematics.workspace_views`.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from contextlib import suppress
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app import jobs as J
from app.lab.guard import TabClosed, set_progress, set_value
from app.lab.panels._workspace_view import (
    add_cloud,
    add_surface,
    jobs_for,
    progress_text,
    watch,
    workspace_board,
)
from app.lab.panels.sweep import DesignSweep
from kinematics.workspace_views import fullest_layer, slice_cells, square_ranges
from robots import geometry_to_dict, length_unit, orientation_names

if TYPE_CHECKING:
    from app.lab.session import Session

#: Largest cloud sent to the browser (points).
MAX_CLOUD = 1_000_000
COLORS = {"uniform": (200, 60, 40), "beta": (40, 120, 200), "gg": (30, 150, 60)}
COMPARE = (("uniform", None), ("beta", 0.1), ("gg", None))
FORMATS = ("csv", "npz", "ply")
TAB = "MC workspace (sampling)"
#: Share of the time budget the box search may use (the rest is the job's).
BOX_SHARE = 0.2
#: Seconds kept from the job's deadline for handing a large result back (transfer from the
#: worker, status and pickup: ~1 s for 1.7 M HyReCRo points on the in-process cluster).
HANDOVER_S = 0.5
SLICE_INSIDE, SLICE_BOUNDARY = (150, 200, 160), (20, 90, 40)


class WorkspacePanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        self._orient = orientation_names(robot)
        self.modes = J.workspace_modes(robot.kind, geometry_to_dict(session.g))
        types = list(dict.fromkeys(t for t, _ in self.modes))
        self.d = len(robot.workspace_axes())
        gui = session.client.gui
        with session.tabs.add_tab(TAB):
            gui.add_markdown(
                "Sampled workspace (thesis ch. 6): Monte Carlo or **Gaussian Growth** in the "
                "background; the budget counts from the click."
            )
            self.run = gui.add_button("Run workspace", icon=viser.Icon.PLAYER_PLAY)
            self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.state = gui.add_markdown("")
            self.info = gui.add_markdown("")
            with gui.add_folder("Display"):
                self.visible = gui.add_checkbox("Show workspace", True)
                shows = ["surface", "boundary", "cloud"] if self.d == 3 else ["boundary", "cloud"]
                self.show = gui.add_dropdown("Draw as", shows, initial_value=shows[0])
                self.opacity = gui.add_slider("Surface opacity", 0.05, 1.0, 0.05, 0.3, visible=self.d == 3)
                self.point_size = gui.add_slider("Point size (x cell)", 0.2, 3.0, 0.1, 1.0)
                self.slice_on = gui.add_checkbox("Slice plot (fig. 6.9)", self.d == 3, visible=self.d == 3)
                names = list(robot.workspace_axes())
                self.slice_axis = gui.add_dropdown(
                    "Slice across", names, initial_value=names[-1], visible=self.d == 3
                )
                self.slice_value = gui.add_slider("Slice at", -1.0, 1.0, 0.001, 0.0, visible=self.d == 3)
                self.clear = gui.add_button("Clear workspace", icon=viser.Icon.TRASH, disabled=True)
            with gui.add_folder("Settings"):
                self.type = gui.add_dropdown("Type", types, initial_value=types[0])
                self.constraint = gui.add_dropdown("Orientation by", ["inequalities"])
                self.method = gui.add_dropdown("Method", ["gg", "beta", "uniform"], initial_value="gg")
                self.beta = gui.add_number("β", 0.1, min=0.01, max=1.0, step=0.01)
                self.cells = gui.add_number("Cells per axis", 40, min=4, max=200, step=1)
                self.budget = gui.add_number("Time budget [s]", 20.0, min=0.5, max=600.0, step=0.5)
                self.seeds = gui.add_number("GG seeds", 2000, min=10, max=100_000, step=10)
                self.nc = gui.add_number("GG Nc", 5, min=1, max=100, step=1)
                self.collisions = gui.add_checkbox("No collisions", True)
                self.compare = gui.add_button("Compare uniform / β(0.1) / GG")
            self.fmt = gui.add_dropdown("Export format", list(FORMATS), initial_value="csv")
            self.download = gui.add_button("Download points", disabled=True)
            self.sweep = DesignSweep(self)
        self._constraints()
        self.results: dict[str, tuple[Any, Any]] = {}  # label -> (WorkspaceResult, plan)
        self._active: list[str] = []
        self._thread: threading.Thread | None = None
        self.completed = 0  #: finished runs (results drawn or error shown)
        self.setup_s = 0.0  #: last run: seconds from the click to the start of its job
        self._nodes: dict[int, viser.SceneNodeHandle] = {}  # 3D surface / cloud / slice plane per result slot
        self._quiet = False  # set while the panel moves its own slice slider
        self._box: dict[str, list] | None = None  # the last run's box
        self._plane: dict[int, Any] = {}  # the slice's plane in 3D per result slot
        self._drawn = 0
        self.run.on_click(lambda _e: self._start([("run", self.method.value, float(self.beta.value))]))
        self.compare.on_click(lambda _e: self._start(list(_compare_list())))
        self.cancel.on_click(lambda _e: self._cancel())
        self.clear.on_click(lambda _e: self.clear_results())
        self.download.on_click(lambda e: self._download(e.client))
        self.type.on_update(lambda _e: self._constraints())
        self.slice_axis.on_update(lambda _e: self._on_slice_axis())
        for h in (self.show, self.slice_on, self.slice_value, self.point_size):
            h.on_update(lambda _e: self._draw_all())
        self.visible.on_update(lambda _e: self._apply_visibility())
        self.opacity.on_update(lambda _e: self._apply_opacity())
        session.on_change(self.update)

    def _constraints(self) -> None:
        """Offer only the constraints the robot can compute for the chosen type."""
        options = [c for t, c in self.modes if t == self.type.value and c]
        self.constraint.visible = bool(options)
        if options:
            self.constraint.options = options
            if self.constraint.value not in options:
                set_value(self.constraint, options[0])

    # -- jobs ---------------------------------------------------------------------------

    def body(self, method: str, beta: float | None) -> dict[str, Any]:
        """The job request for the current GUI state (box filled in by :meth:`_start`)."""
        s = self.s
        body: dict[str, Any] = {
            "geometry": geometry_to_dict(s.g),
            "type": self.type.value,
            "method": method,
            "collisions": bool(self.collisions.value),
            "time_budget_s": float(self.budget.value),
            "seed": 0,
        }
        if method == "beta":
            body["beta"] = float(beta if beta is not None else 0.1)
        if method == "gg":
            body["gg"] = {"seeds": int(self.seeds.value), "Nc": int(self.nc.value)}
        if self.type.value == "constant-orientation":
            body["constraint"] = self.constraint.value
            if method == "gg" and self.constraint.value == "solve":
                # task-space seeds: the box is the workspace's own, so uniform seeds hit it
                # (U-shaped ones pile up on its faces, where it has least)
                body["gg"]["seed_beta"] = None
            x = np.real(s.x)
            names = list(s.robot.pose_names)
            body["orientation"] = {n: float(x[names.index(n)]) for n in self._orient}
        return body

    def around(self) -> tuple[list[float], float]:
        """Where to look for the box of an IK-sampled workspace: the current position of
        the workspace axes and twice the robot's size."""
        x, names = np.real(self.s.x), list(self.s.robot.pose_names)
        return [float(x[names.index(a)]) for a in self.s.robot.workspace_axes()], 2.0 * self.s.extent

    def _start(self, runs: list[tuple[str, str, float | None]]) -> None:
        if self._thread is not None and self._thread.is_alive():
            self.s.notify("A workspace job is running: cancel it first")
            return
        clicked = (time.monotonic(), time.time())
        self._thread = threading.Thread(target=self._run, args=(runs, clicked), daemon=True)
        self._thread.start()

    def _run(self, runs: list[tuple[str, str, float | None]], clicked: tuple[float, float]) -> None:
        """The job thread: box, jobs, progress, result. Every GUI write goes through the
        tab's guard (:class:`app.lab.guard.TabAlive`): once the tab has gone the thread
        cancels its jobs and ends without drawing."""
        s = self.s
        alive = s.alive
        t_click, wall_click = clicked
        manager = jobs_for(s)
        if not manager.started:
            manager.start_in_background()  # while the box is searched
        budget = float(self.budget.value)
        deadline = t_click + budget
        try:
            with alive.drawing():
                self.run.disabled = self.compare.disabled = True
                self.cancel.visible = self.progress.visible = True
                set_progress(self.progress, 0.0)
                self.state.content = "**0 %** · finding the box..."
            body = self.body(runs[0][1], runs[0][2])
            box = J.suggest_box(s.robot.kind, body, around=self.around(), time_limit_s=BOX_SHARE * budget)
            with alive.drawing():
                box = self.grid(box)
            t_box = time.monotonic() - t_click
            plans = [
                dataclasses.replace(
                    J.plan_workspace(s.robot.kind, {**self.body(m, b), "box": box}),
                    deadline=wall_click + budget - HANDOVER_S,
                )
                for _, m, b in runs
            ]
            self._active = [manager.submit(p) for p in plans]
            labels = [label for label, _, _ in runs]

            def tick(fraction: float) -> None:
                now = time.monotonic()
                self.state.content = progress_text(fraction, now - t_click, deadline - now)

            states = watch(manager, self._active, self.progress, alive, on_tick=tick)
            with alive.drawing():
                self._show(manager, labels, states, t_click, t_box, budget)
        except TabClosed:  # the tab has gone (maybe before close() saw the jobs): cancel them
            self._cancel()
        except Exception as exc:  # a FieldError from the robot or a cluster problem: tell the student
            with suppress(TabClosed), alive.drawing():
                self.state.content = ""
                self.info.content = f"**Error**: {exc}"
                s.notify(f"Workspace: {exc}")
        finally:
            self._active = []
            with suppress(TabClosed), alive.drawing():
                self.run.disabled = self.compare.disabled = False
                self.cancel.visible = self.progress.visible = False
                self.download.disabled = self.clear.disabled = not self.results
            self.completed += 1

    def _show(
        self,
        manager: J.JobManager,
        labels: list[str],
        states: list[dict[str, Any]],
        t_click: float,
        t_box: float,
        budget: float,
    ) -> None:
        """The finished jobs' results: drawn, with their table and the time from the click."""
        queue = max((st.get("setup_s", 0.0) for st in states), default=0.0)
        self.setup_s = t_box + queue
        self.results = {}
        lines = ["| method | points | cells | boundary | s |", "|---|---|---|---|---|"]
        for label, job, st in zip(labels, self._active, states, strict=True):
            if st["status"] == "failed":
                lines.append(f"| {label} | failed: {st.get('error')} | | | |")
                continue
            try:
                res, plan = manager.result(job)
            except J.JobNotReady:  # cancelled while still queued: it has no points
                lines.append(f"| {label} | {st['status']} before it started | | | |")
                continue
            self.results[label] = (res, plan)
            lines.append(
                f"| {res.method} | {res.points.shape[0]:,} | {res.cells_reached:,} | "
                f"{res.boundary_cells:,} | {res.seconds:.1f} ({res.status}) |"
            )
        total = time.monotonic() - t_click
        lines.append(
            f"\nClick to done **{total:.1f} s** of a {budget:g} s budget; set-up "
            f"{self.setup_s:.1f} s (box {t_box:.1f} s, queue and worker {queue:.1f} s)."
        )
        self.state.content = ""
        if self.d == 3 and self.results:
            self._slice_at_fullest()
        self._draw_all()
        where = self.where()
        self.info.content = "\n".join([f"**Drawn:** {where}", "", *lines])
        if self.results:
            self.s.notify(f"Workspace ready: {where}")
            self._show_view(self._slot(0)[1] if self.d == 2 else "Robot")

    def _cancel(self) -> None:
        manager = jobs_for(self.s)
        for j in list(self._active):
            manager.cancel(j)

    def grid(self, box: dict[str, list]) -> dict[str, list]:
        """``box`` split in the panel's cells per axis; the slice slider spans it."""
        box = {**box, "cells": [int(self.cells.value)] * len(box["min"])}
        self._box = box
        self._set_slider(box)
        return box

    @property
    def slice_index(self) -> int:
        """Index of the workspace axis normal to the slice plane."""
        return list(self.s.robot.workspace_axes()).index(self.slice_axis.value)

    def _on_slice_axis(self) -> None:
        self._quiet = True  # one redraw at the end
        try:
            if self._box is not None:
                self._set_slider(self._box)
        finally:
            self._quiet = False
        if self.results:
            self._slice_at_fullest()
        self._draw_all()

    def _slice_at_fullest(self) -> None:
        """Put the slice where the first result has most cells (without redrawing twice)."""
        res, _ = next(iter(self.results.values()))
        self._quiet = True
        try:
            set_value(self.slice_value, fullest_layer(res, self.slice_index))
        finally:
            self._quiet = False

    def _set_slider(self, box: dict[str, list]) -> None:
        if len(box["min"]) == 3:
            k = self.slice_index
            lo, hi = box["min"][k], box["max"][k]
            self.slice_value.min, self.slice_value.max = lo, hi
            self.slice_value.step = (hi - lo) / 1000
            set_value(self.slice_value, 0.5 * (lo + hi))

    # -- drawing ------------------------------------------------------------------------

    def units(self) -> list[str]:
        """Unit of each workspace axis (rad for angles, the design's length unit else)."""
        robot, unit = self.s.robot, length_unit(self.s.g)
        names = list(robot.pose_names)
        return ["rad" if robot.pose_angular[names.index(a)] else unit for a in robot.workspace_axes()]

    def points(self, res: Any) -> np.ndarray:
        """Points of ``res`` drawn as dots (and by the design sweep): the slice, the
        (capped) cloud or the boundary cells."""
        if self.slice_on.value and res.grid.d == 3 and self.show.value != "surface":
            return res.slice(self.slice_index, float(self.slice_value.value))
        if self.show.value == "cloud":
            return res.sample_points(MAX_CLOUD)
        return res.boundary_points()

    def _slot(self, i: int) -> tuple[str, str]:
        """Board name and title of result slot ``i`` (2D: the workspace; 3D: its slice)."""
        if self.d == 2:
            return f"mc-workspace-{i}", f"Sampled workspace {i + 1}"
        return f"mc-slice-{i}", f"Sampled slice {i + 1} (fig. 6.9)"

    def where(self) -> str:
        """Where the results are drawn, in words for the notice."""
        if not self.results:
            return "nothing (no job produced points)"
        titles = ", ".join(f"'{self._slot(i)[1]}'" for i in range(len(self.results)))
        if self.d == 2:
            return f"in the view {titles} (View menu)"
        around = (
            "around the robot as a translucent surface"
            if self.show.value == "surface"
            else "around the robot"
        )
        k = self.slice_index
        at = f"{self.slice_axis.value} = {float(self.slice_value.value):.3g} {self.units()[k]}"
        plane = f"; the slice {at} in {titles} (View menu)" if self.slice_on.value else ""
        return around + plane

    def _show_view(self, title: str) -> None:
        """Frame the view ``title`` (as if chosen in the View menu)."""
        if title in self.s.view_dropdown.options and self.s.view_dropdown.value != title:
            set_value(self.s.view_dropdown, title)

    def clear_results(self) -> None:
        """Remove every drawn result (and forget it)."""
        self.results = {}
        self._draw_all()
        self.info.content = ""
        self.download.disabled = self.clear.disabled = True

    def _remove_nodes(self) -> None:
        for node in (*self._nodes.values(), *self._plane.values()):
            node.remove()
        self._nodes, self._plane = {}, {}

    def _slice_plane(self, path: str, res: Any, offset: tuple[float, float, float]) -> Any:
        """The plane of the slice plot, drawn faintly across the 3D workspace's box."""
        axis, lo, hi = self.slice_index, res.grid.lo, res.grid.hi
        size = np.array(hi - lo, dtype=float)
        centre = 0.5 * (lo + hi) + np.asarray(offset)
        size[axis] = 0.004 * float(size.max())
        centre[axis] = float(self.slice_value.value) + offset[axis]
        return self.s.client.scene.add_box(
            path, color=SLICE_BOUNDARY, dimensions=tuple(size), position=tuple(centre), opacity=0.18
        )

    def _draw_all(self) -> None:
        if self._quiet:
            return
        scene = self.s.client.scene
        self._remove_nodes()
        for i in range(len(self.results), self._drawn):  # views of an earlier run
            board = self.s.boards.get(self._slot(i)[0])
            if board is not None:
                board.hide("points/")
        self._drawn = len(self.results)
        units = self.units()
        for i, (label, (res, plan)) in enumerate(self.results.items()):
            color = COLORS.get(label, COLORS.get(plan.method, (120, 120, 120)))
            name, title = self._slot(i)
            if res.grid.d == 2:
                board = workspace_board(self.s, name, title, res, plan, units)
                board.points("workspace", self.points(res), color, size=0.012 * float(self.point_size.value))
                continue
            offset = (1.2 * float(res.grid.hi[0] - res.grid.lo[0]) * i, 0.0, 0.0)
            path = f"/panels/workspace/{i}"
            node: viser.SceneNodeHandle | None
            if self.show.value == "surface":
                node = add_surface(scene, path, res, color, float(self.opacity.value), offset)
            else:
                node = add_cloud(
                    scene, path, res, self.points(res), color, offset, float(self.point_size.value)
                )
            if node is not None:
                self._nodes[i] = node
            if self.slice_on.value:
                self._draw_slice(name, title, res, plan, units)
                # a sibling, not a child, of the result's node: removing that node removed its
                # children, and the plane's own removal then warned "already removed"
                self._plane[i] = self._slice_plane(f"/panels/workspace-plane/{i}", res, offset)
        self._apply_visibility()

    def _draw_slice(self, name: str, title: str, res: Any, plan: Any, units: list[str]) -> None:
        """Fig. 6.9 face-on: reached cells of the layer light, boundary cells dark, equal
        scales on both axes."""
        axis = self.slice_index
        inside, boundary, (a, b) = slice_cells(res, axis, float(self.slice_value.value))
        xr, yr = square_ranges(res.grid.lo[[a, b]], res.grid.hi[[a, b]])
        board = self.s.board(
            name, xrange=xr, yrange=yr, title=title, xlabel=f"{plan.axes[a]} [{units[a]}]",
            ylabel=f"{plan.axes[b]} [{units[b]}]",
        )  # fmt: skip
        board.xlabel, board.ylabel = f"{plan.axes[a]} [{units[a]}]", f"{plan.axes[b]} [{units[b]}]"
        board.set_ranges(xr, yr)  # redraws the frame, with the labels of this slice's axes
        size = 0.9 * float(res.grid.cell_size[[a, b]].min()) / (xr[1] - xr[0])
        board.points("workspace", inside, SLICE_INSIDE, size=size, shape="square", below=True)
        board.points("boundary", boundary, SLICE_BOUNDARY, size=size, shape="square")

    def _apply_visibility(self) -> None:
        on = bool(self.visible.value)
        for node in (*self._nodes.values(), *self._plane.values()):
            node.visible = on
        for i in range(self._drawn):
            board = self.s.boards.get(self._slot(i)[0])
            if board is not None:
                board.set_visible("points/", on)

    def _apply_opacity(self) -> None:
        if self.show.value == "surface":
            for node in self._nodes.values():
                if isinstance(node, viser.MeshHandle):
                    node.opacity = float(self.opacity.value)

    def _download(self, client: Any) -> None:
        if not self.results:
            return
        label, (res, plan) = next(iter(self.results.items()))
        data, _ = J.export(res, plan, self.fmt.value)
        (client or self.s.client).send_file_download(
            f"workspace-{plan.kind}-{res.method}.{self.fmt.value}", data
        )

    # -- panel protocol -----------------------------------------------------------------

    def update(self, changed: set[str]) -> None:
        pass  # a workspace is recomputed only on request (it is a job, not a redraw)

    def close(self) -> None:
        self._cancel()
        self.sweep.close()


def _compare_list() -> tuple[tuple[str, str, float | None], ...]:
    return tuple((m, m, b) for m, b in COMPARE)
