"""Delta panels (PaRoLa 4.3.1, fig. 4.10c-d): the joint-space slice of the parallel-
singularity surface with one theta fixed and the current point draggable (the FK runs
where it is dropped), and the workspace slice through the platform centre with the
parallel (det J_pose = 0, per working mode) and serial (workspace boundary) curves.
No maths here: every curve comes from ``session.robot`` (:mod:`robots.delta`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import SING_COLORS, SOLUTIONS_ENTRY, robot_as
from app.lab.panels.slice_board import SliceBoard
from robots import Delta

if TYPE_CHECKING:
    from app.lab.session import Session

INSIDE_COLOR = (150, 200, 150)


class DeltaPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, Delta)
        g = session.g
        gui = session.client.gui
        with session.tabs.add_tab("Slice"):
            gui.add_markdown(
                "Parallel-singularity surface cut by a plane with one θ fixed (fig. 4.10c): "
                "the two assembly modes merge on the curves. Drag the red point or click the "
                "plane to run the FK there (fig. 4.10d)."
            )
            self.slice = SliceBoard(session, [(-np.pi, np.pi)] * 3, 121, 2)
        ext = g.la + g.lb
        self.xr = (-0.9 * ext, 0.9 * ext)
        self.zr = (-1.1 * ext, 0.1 * ext)
        with session.tabs.add_tab("Workspace slice"):
            gui.add_markdown(
                "Vertical slice y = y_P of the workspace (green: some working mode within the "
                "joint limits), parallel singularities (black) and the serial boundary (magenta)."
            )
            self.ws_info = gui.add_markdown("")
        self.ws = session.board(
            "workspace",
            xrange=self.xr,
            yrange=self.zr,
            title="Workspace slice (x, z) at y = y_P",
            xlabel="x [m]",
            ylabel="z [m]",
            equal=True,
        )
        self.ws.key(
            [
                ("reachable (some working mode)", INSIDE_COLOR, "area"),
                ("parallel singularity", SING_COLORS["parallel"], "line"),
                ("serial: workspace boundary", SING_COLORS["serial"], "line"),
                SOLUTIONS_ENTRY,
            ]
        )
        self._ws_y: float | None = None
        self._ws_g = None
        self.ws_worker = session.add_worker(self._compute_ws, lambda e: session.notify(f"Workspace: {e}"))
        self.ws_worker.request()
        session.on_change(self.update)

    def _compute_ws(self) -> None:
        s, snap = self.s, self.s.solved  # one consistent state for the whole job
        assert snap is not None
        g, y = snap.g, float(np.real(snap.pose(s.selected)[1]))
        w = self.robot.workspace_slice(
            g, np.array([0.0, y, 0.0]), (0, 2), (self.xr[0], self.zr[0]), (self.xr[1], self.zr[1]), samples=61
        )
        curves = self.robot.singularities(g, slice="pose", axes=["x", "z"], value=y, samples=91)
        with self.ws_worker.drawing():  # ends the job if the tab closed while it was computed
            self.ws.cells("inside", w.u, w.v, w.inside, INSIDE_COLOR, size=0.016)
            for kind, color in SING_COLORS.items():
                self.ws.curves(
                    f"sing-{kind}",
                    [c.pose[:, [0, 2]] for c in curves if c.type == kind],
                    color,
                    thickness=0.005,
                )
            self.ws_info.content = (
                f"y = {y:+.3f}: {int(w.inside.sum())} of {w.inside.size} grid points reachable"
            )
        self._ws_y, self._ws_g = y, g

    def update(self, changed: set[str]) -> None:
        s = self.s
        self.slice.update(changed)
        y = float(np.real(s.x[1]))
        if "geometry" in changed or self._ws_y is None or abs(y - self._ws_y) > 0.01:
            self._ws_y = y
            self.ws_worker.request()
        self.ws.solution_markers(s, lambda x: x[[0, 2]])

    def close(self) -> None:
        self.slice.close()
        self.ws_worker.close()
