"""3RRR panels (thesis 7.3.3, PaRoLa 4.3.1): the joint-space slice with parallel and serial
singularities and the current point draggable (figs. 4.10c-d), the workspaces (figs.
4.10a-b), and a closed path around a cusp of the slice (a nonsingular transition)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import PATH_COLOR, Playback, robot_as
from app.lab.panels.planar import WorkspaceBoard
from app.lab.panels.slice_board import SliceBoard
from robots import ThreeRRR

if TYPE_CHECKING:
    from app.lab.session import Session


class ThreeRRRPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, ThreeRRR)
        gui = session.client.gui
        with session.tabs.add_tab("Slice"):
            gui.add_markdown(
                "Singularities in a plane of the joint space (parallel: black, serial: magenta). "
                "Drag the red point or click to run the FK there (fig. 4.10d)."
            )
            self.slice = SliceBoard(session, [(-np.pi, np.pi)] * 3, 81, 0, None)
        with session.tabs.add_tab("Live workspace"):
            o = np.array([[0.0, 0.0], [session.g.c2x, 0.0], [session.g.c3x, session.g.c3y]])
            reach = float(max(np.add(session.g.a, session.g.b)))
            lo, hi = o.min(axis=0) - reach, o.max(axis=0) + reach
            side = float(max(hi - lo))
            self.ws = WorkspaceBoard(session, (lo[0], lo[0] + side), (lo[1], lo[1] + side))
        with session.tabs.add_tab("Cusps"):
            gui.add_markdown(
                "Cusps of the current slice (triple FK solutions, orange). A circle around one, "
                "started inside its thin three-solution wedge, changes the assembly mode "
                "without meeting a singularity."
            )
            self.slice.add_cusp_finder(self._found)
            self.pick = gui.add_dropdown("Cusp", ["-"])
            self.radius = gui.add_slider("Circle radius [rad]", 0.005, 0.2, 0.005, 0.03)
            self.play = Playback(session, "Play circle around the cusp", self._path)
        self.pick.on_update(lambda _e: self._draw_path())
        self.radius.on_update(lambda _e: self._draw_path())
        session.on_change(self.update)

    @property
    def cusps(self) -> np.ndarray:
        return self.slice.cusps

    def _found(self, cusps: np.ndarray) -> None:
        names = [f"{i + 1}: " + ", ".join(f"{v:+.3f}" for v in c) for i, c in enumerate(cusps)]
        self.pick.options = names or ["-"]
        self._draw_path()

    def _current(self) -> np.ndarray | None:
        if not len(self.cusps) or self.pick.value == "-":
            return None
        return self.cusps[int(self.pick.value.split(":")[0]) - 1]

    def _path(self) -> np.ndarray:
        c = self._current()
        if c is None:
            raise ValueError("find and pick a cusp first")
        return self.robot.cusp_path(self.s.g, c, self.slice.fixed, float(self.radius.value), 1200)

    def _draw_path(self) -> None:
        c = self._current()
        if c is None:
            self.slice.board.hide("curve/cusp-path")
            return
        path = self.robot.cusp_path(self.s.g, c, self.slice.fixed, float(self.radius.value), 181)
        self.slice.board.curves("cusp-path", [path[:, self.slice.free]], PATH_COLOR, thickness=0.003)

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed and len(self.cusps):
            self.slice.cusps = np.zeros((0, 3))
            self.pick.options = ["-"]
        self.slice.update(changed)
        self.ws.update(changed)

    def close(self) -> None:
        for part in (self.slice, self.ws, self.play):
            part.close()
