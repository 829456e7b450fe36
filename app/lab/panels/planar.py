"""The task-plane workspace board of the planar robots (figs. 4.10a-b). No maths here: every
curve comes from ``session.robot``."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import BOUNDARY_COLOR, CONIC_COLOR, SOLUTIONS_ENTRY, Worker

if TYPE_CHECKING:
    from app.lab.session import Session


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
                SOLUTIONS_ENTRY,
            ]
        )
        gui = session.client.gui
        self.kind = gui.add_dropdown(
            "Workspace", ["constant orientation", "reachable"], initial_value="constant orientation"
        )
        self.info = gui.add_markdown("")
        self.kind.on_update(lambda _e: self.worker.request())
        self._phi: float | None = None
        self.worker = Worker(
            self._compute, lambda e: session.notify(f"Workspace: {e}"), board=self.board, min_interval_s=0.2
        )
        self.worker.request()

    def _compute(self) -> None:
        s, snap = self.s, self.s.solved  # one consistent state for the whole job
        assert snap is not None
        phi = None if self.kind.value == "reachable" else float(np.real(snap.pose(s.selected)[2]))
        w = s.robot.planar_workspace(snap.g, phi)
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
