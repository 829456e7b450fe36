"""Workspace panel for every robot (thesis ch. 6; PaRoLa fig. 4.10a-b): Monte Carlo or
Gaussian Growth as a background job, with progress, cancel, boundary or cloud, plane slices
(fig. 6.9), the constant orientation taken from the current pose, export, and a side-by-side
comparison of methods at equal time (figs. 6.8, 6.11, 6.13), and a design sweep overlaid
(figs. 6.2-6.3, :mod:`app.lab.panels.sweep`).

No maths here: the box comes from :func:`app.jobs.suggest_box`, the jobs run on the shared
:class:`app.jobs.JobManager` (``session.app.services["jobs"]``; a lab started without the
REST API gets its own in-process cluster), and every drawn array comes from the
:class:`kinematics.workspace.WorkspaceResult`. 2D workspaces are drawn on a board, 3D ones as
a point cloud in the robot's frame; each cloud is sent once (capped at :data:`MAX_CLOUD`).
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from app import jobs as J
from app.lab.panels._workspace_view import add_cloud, jobs_for, watch, workspace_board
from app.lab.panels.sweep import DesignSweep
from robots import geometry_to_dict
from robots._workspace import orientation_names

if TYPE_CHECKING:
    from app.lab.session import Session

#: Largest cloud sent to the browser (points).
MAX_CLOUD = 1_000_000
COLORS = {"uniform": (200, 60, 40), "beta": (40, 120, 200), "gg": (30, 150, 60)}
COMPARE = (("uniform", None), ("beta", 0.1), ("gg", None))
FORMATS = ("csv", "npz", "ply")


class WorkspacePanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        self._orient = orientation_names(robot)
        gui = session.client.gui
        with session.tabs.add_tab("MC workspace"):
            gui.add_markdown(
                "Workspace by sampling (thesis ch. 6): classical Monte Carlo (uniform or U-shaped "
                "β) or **Gaussian Growth**. Runs in the background; the box is found automatically."
            )
            types = ["reachable"] + (["constant-orientation"] if self._orient else [])
            self.type = gui.add_dropdown("Type", types, initial_value="reachable")
            self.constraint = gui.add_dropdown("Orientation by", ["inequalities", "solve"])
            self.method = gui.add_dropdown("Method", ["gg", "beta", "uniform"], initial_value="gg")
            self.beta = gui.add_number("β", 0.1, min=0.01, max=1.0, step=0.01)
            self.cells = gui.add_number("Cells per axis", 40, min=4, max=200, step=1)
            self.budget = gui.add_number("Time budget [s]", 20.0, min=0.5, max=600.0, step=0.5)
            self.seeds = gui.add_number("GG seeds", 2000, min=10, max=100_000, step=10)
            self.nc = gui.add_number("GG Nc", 5, min=1, max=100, step=1)
            self.collisions = gui.add_checkbox("No collisions", True)
            self.show = gui.add_dropdown("Show", ["boundary", "cloud"], initial_value="boundary")
            self.slice_on = gui.add_checkbox("Slice (fig. 6.9)", False)
            self.slice_axis = gui.add_dropdown("Slice axis", ["0", "1", "2"], initial_value="2")
            self.slice_value = gui.add_slider("Slice at", -1.0, 1.0, 0.001, 0.0)
            self.run = gui.add_button("Run workspace", icon="player-play")
            self.cancel = gui.add_button("Cancel", icon="player-stop", visible=False)
            self.compare = gui.add_button("Compare uniform / β(0.1) / GG")
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.info = gui.add_markdown("")
            self.fmt = gui.add_dropdown("Export format", list(FORMATS), initial_value="csv")
            self.download = gui.add_button("Download points", disabled=True)
            self.sweep = DesignSweep(self)
        self.results: dict[str, tuple[Any, Any]] = {}  # label -> (WorkspaceResult, plan)
        self._active: list[str] = []
        self._thread: threading.Thread | None = None
        self._closed = False
        self.completed = 0  #: finished runs (results drawn or error shown)
        self._drawn = 0
        self.run.on_click(lambda _e: self._start([("run", self.method.value, float(self.beta.value))]))
        self.compare.on_click(lambda _e: self._start(list(_compare_list())))
        self.cancel.on_click(lambda _e: self._cancel())
        self.download.on_click(lambda e: self._download(e.client))
        for h in (self.show, self.slice_on, self.slice_axis, self.slice_value):
            h.on_update(lambda _e: self._draw_all())
        session.on_change(self.update)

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
            x = np.real(s.x)
            names = list(s.robot.pose_names)
            body["orientation"] = {n: float(x[names.index(n)]) for n in self._orient}
        return body

    def _start(self, runs: list[tuple[str, str, float | None]]) -> None:
        if self._thread is not None and self._thread.is_alive():
            self.s.notify("A workspace job is running: cancel it first")
            return
        self._thread = threading.Thread(target=self._run, args=(runs,), daemon=True)
        self._thread.start()

    def _run(self, runs: list[tuple[str, str, float | None]]) -> None:
        s = self.s
        manager = jobs_for(s)
        self.run.disabled = self.compare.disabled = True
        self.cancel.visible = self.progress.visible = True
        self.progress.value = 0.0
        self.info.content = "Finding the box and starting the cluster..."
        try:
            box = self.grid(J.suggest_box(s.robot.kind, self.body(runs[0][1], runs[0][2])))
            self._active = [
                manager.submit_workspace(s.robot.kind, {**self.body(m, b), "box": box}) for _, m, b in runs
            ]
            labels = [label for label, _, _ in runs]
            states = watch(manager, self._active, self.progress, lambda: self._closed)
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
            self.info.content = "\n".join(lines)
            self._draw_all()
        except Exception as exc:  # a FieldError from the robot or a cluster problem: tell the student
            self.info.content = f"**Error**: {exc}"
            s.notify(f"Workspace: {exc}")
        finally:
            self._active = []
            self.run.disabled = self.compare.disabled = False
            self.cancel.visible = self.progress.visible = False
            self.download.disabled = not self.results
            self.completed += 1

    def _cancel(self) -> None:
        manager = jobs_for(self.s)
        for j in list(self._active):
            manager.cancel(j)

    def grid(self, box: dict[str, list]) -> dict[str, list]:
        """``box`` split in the panel's cells per axis; the slice slider spans it."""
        box = {**box, "cells": [int(self.cells.value)] * len(box["min"])}
        self._set_slider(box)
        return box

    def _set_slider(self, box: dict[str, list]) -> None:
        if len(box["min"]) == 3:
            k = int(self.slice_axis.value)
            lo, hi = box["min"][k], box["max"][k]
            self.slice_value.min, self.slice_value.max = lo, hi
            self.slice_value.step = (hi - lo) / 1000
            self.slice_value.value = 0.5 * (lo + hi)

    # -- drawing ------------------------------------------------------------------------

    def points(self, res: Any) -> np.ndarray:
        """What the panel draws of ``res``: the slice, the (capped) cloud or the boundary."""
        if self.slice_on.value and res.grid.d == 3:
            return res.slice(int(self.slice_axis.value), float(self.slice_value.value))
        if self.show.value == "cloud":
            return res.sample_points(MAX_CLOUD)
        return res.boundary_points()

    def _draw_all(self) -> None:
        scene = self.s.client.scene
        for i in range(len(self.results), self._drawn):  # views of an earlier comparison
            board = self.s.boards.get(f"mc-workspace-{i}")
            if board is not None:
                board.hide("points/")
            scene.remove_by_name(f"/panels/workspace/{i}")
        self._drawn = len(self.results)
        for i, (label, (res, plan)) in enumerate(self.results.items()):
            color = COLORS.get(label, COLORS.get(plan.method, (120, 120, 120)))
            pts = self.points(res)
            if res.grid.d == 2:
                # titles unique per slot (the View list)
                board = workspace_board(self.s, f"mc-workspace-{i}", f"MC workspace {i + 1}", res, plan)
                board.points("workspace", pts, color, size=0.012)
            else:
                width = float(res.grid.hi[0] - res.grid.lo[0])
                add_cloud(
                    scene, f"/panels/workspace/{i}", res, pts, color, offset=(1.2 * width * i, 0.0, 0.0)
                )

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
        self._closed = True
        self._cancel()
        self.sweep.close()


def _compare_list() -> tuple[tuple[str, str, float | None], ...]:
    return tuple((m, m, b) for m, b in COMPARE)
