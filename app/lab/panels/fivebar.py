"""5R panels (PaRoLa 4.3.1, figs. 4.11-4.13): the two circles of the real plane and their
intersections, the region of the joint plane where the robot cannot be assembled, and the
task-plane workspace with its parallel singularities, splitting into two parts as the
proximal links shrink."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import BOUNDARY_COLOR, CONIC_COLOR, robot_as, under_lock
from robots import FiveBar

if TYPE_CHECKING:
    from app.lab.session import Session

CIRCLE1 = (220, 40, 40)
CIRCLE2 = (40, 80, 220)
FORBIDDEN = (250, 205, 205)


class FiveBarPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, FiveBar)
        g = session.g
        half = max(g.l1 + g.l2, g.l4 + g.l3) + g.d / 2
        xr = (g.d / 2 - half, g.d / 2 + half)
        yr = (-half, half)
        u = session.robot.length_unit
        axes = {"xrange": xr, "yrange": yr, "xlabel": f"x [{u}]", "ylabel": f"y [{u}]", "equal": True}
        self.real = session.board("real", title="Real plane: leg circles", **axes)
        self.task = session.board("task", title="Workspace (fig. 4.11)", **axes)
        self.real.key(
            [
                ("circle of P about B1 (radius l2)", CIRCLE1, "line"),
                ("circle of P about B2 (radius l3)", CIRCLE2, "line"),
                ("assembly modes (click)", (40, 110, 200), "dot"),
            ]
        )
        self.task.key(
            [
                ("workspace boundary", BOUNDARY_COLOR, "line"),
                ("parallel singularity", CONIC_COLOR, "line"),
                ("assembly modes (click)", (40, 110, 200), "dot"),
            ]
        )
        gui = session.client.gui
        with session.tabs.add_tab("5R"):
            gui.add_markdown(
                "Red/blue: the circles of P around B1 (radius l2) and B2 (radius l3); their "
                "intersections are the assembly modes. Pink in the joint plane: no assembly "
                "(fig. 4.13)."
            )
            self.table = gui.add_markdown("")
            gui.add_markdown("**Shrink the proximal links** (fig. 4.11): the workspace splits.")
            self.proximal = gui.add_slider("l1 = l4", 0.05, 2.0 * max(g.l1, g.l4), 0.01, float(g.l1))
            self.parts = gui.add_markdown("")
        self.proximal.on_update(lambda _e: self._shrink())
        self._static()
        self.real.on_show(under_lock(session, self._draw_real_plane))
        session.on_change(self.update)

    def _shrink(self) -> None:
        v = float(self.proximal.value)
        if (v, v) != (self.s.g.l1, self.s.g.l4):
            self.s.set_geometry({"l1": v, "l4": v})

    def _static(self) -> None:
        s = self.s
        joints = s.boards.get("joints")
        if joints is not None:
            jp = self.robot.joint_plane(s.g, 61)
            t = jp.theta
            T1, T2 = np.meshgrid(t, t, indexing="ij")
            bad = jp.count == 0
            uv = np.stack([T1[bad], T2[bad]], axis=-1)
            joints.points("forbidden", uv, FORBIDDEN, size=1.0 / 61, shape="square", below=True)
        w = self.robot.task_plane(s.g, 121)
        self.task.curves("boundary", w.boundary, BOUNDARY_COLOR, thickness=0.005)
        self.task.curves("parallel", w.parallel, CONIC_COLOR, thickness=0.005)
        n = w.components
        self.parts.content = f"Workspace: **{n}** connected part{'s' if n != 1 else ''}" + (
            ", no parallel singularities" if not w.parallel else ""
        )

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            self._static()
        if self.real.visible:  # hidden: drawn when shown (a slider move computes nothing)
            self._draw_real_plane()
        self.task.solution_markers(s, lambda x: x)
        rows = ["| σ | x | y | |", "|---|---|---|---|"]
        fk = s.fk
        if fk is None:
            return
        for lab in range(fk.count):
            idx = s.order[lab]
            p = fk.pose[idx]
            real = bool(fk.real[idx])
            tag = "real" if real else "complex"
            x, y = (f"{c.real:+.4f}{c.imag:+.4f}i" for c in p)
            rows.append(f"| σ{lab + 1} | {x} | {y} | {tag} |")
        self.table.content = "\n".join(rows)

    def _draw_real_plane(self) -> None:
        s = self.s
        rp = self.robot.real_plane(s.g, s.q)
        self.real.curves("circle1", rp.first, CIRCLE1, thickness=0.005)
        self.real.curves("circle2", rp.second, CIRCLE2, thickness=0.005)
        self.real.marker("B1", rp.points["B1"], CIRCLE1, radius=0.012)
        self.real.marker("B2", rp.points["B2"], CIRCLE2, radius=0.012)
        self.real.solution_markers(s, lambda x: x)

    def close(self) -> None:
        pass
