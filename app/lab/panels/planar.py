"""The task-plane workspace board of the planar robots (figs. 4.10a-b). No maths here: every
curve comes from ``session.robot``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import BOUNDARY_COLOR, CONIC_COLOR, SOLUTIONS_ENTRY
from robots import PlanarWorkspace

if TYPE_CHECKING:
    from app.lab.session import Session


class WorkspaceBoard:
    """Constant-orientation (at the selected solution's phi) or reachable workspace of the
    platform point in the task plane, its border and (3RPR) the parallel-singularity conic
    (figs. 4.10a-b). The robot is a :class:`robots.PlanarWorkspace`."""

    def __init__(self, session: Session, xrange: tuple[float, float], yrange: tuple[float, float]) -> None:
        self.s = session
        robot = session.robot
        if not isinstance(robot, PlanarWorkspace):
            raise TypeError(f"the {robot.kind} robot declares no PlanarWorkspace")
        self.robot = robot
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
                SOLUTIONS_ENTRY,
            ]
        )
        gui = session.client.gui
        self.kind = gui.add_dropdown(
            "Workspace", ["constant orientation", "reachable"], initial_value="constant orientation"
        )
        self.info = gui.add_markdown("")
        self._phi: float | None = None
        self.worker = session.add_worker(
            self._compute, lambda e: session.notify(f"Workspace: {e}"), board=self.board, min_interval_s=0.2
        )
        self.kind.on_update(lambda _e: self.worker.request())
        self.worker.request()

    def _compute(self) -> None:
        s, snap = self.s, self.s.solved  # one consistent state for the whole job
        assert snap is not None
        phi = None if self.kind.value == "reachable" else float(np.real(snap.pose(s.selected)[2]))
        w = self.robot.planar_workspace(snap.g, phi)
        area = w.area
        what = "reachable" if phi is None else f"φ = {phi:+.3f} rad"
        with self.worker.drawing():
            self.board.curves("boundary", w.boundary, BOUNDARY_COLOR, thickness=0.005)
            self.board.curves("conic", w.singular, CONIC_COLOR, thickness=0.005)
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
