"""2RPR-PR panels: joint-space overlays (fig. 3.4), the real plane (figs. 4.7-4.8) and the
nonsingular transition around lambda_pi (3.28, figs. 3.9 and 3.11)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, Playback, robot_as, under_lock
from robots import RPRPR

if TYPE_CHECKING:
    from app.lab.session import Session

FOUR_REGION = (205, 210, 222)
CURVE_41 = (220, 40, 40)  # (4.1), red as in fig. 4.7
CURVE_42 = (40, 80, 220)  # (4.2), blue
PI_COLOR = (120, 60, 160)
ZERO_COLOR = (30, 140, 120)
PATH_GRAY = (160, 160, 160)


class RPRPRPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, RPRPR)
        self.joints = session.boards["joints"]
        self.real_plane = session.board(
            "real",
            xrange=(-np.pi, np.pi),
            yrange=(-2.0, 2.0),
            title="Real plane (4.1), (4.2)",
            xlabel="φ [rad]",
            ylabel=f"y [{session.robot.length_unit}]",
        )
        self.real_plane.key(
            [
                ("curve (4.1)", CURVE_41, "line"),
                ("curve (4.2)", CURVE_42, "line"),
                ("real solutions (click)", (40, 110, 200), "dot"),
            ]
        )
        self.joints.key(
            [
                ("parallel singularity", (20, 20, 20), "line"),
                ("4 real solutions", FOUR_REGION, "area"),
                ("π-hyperbola, λπ", PI_COLOR, "line"),
                ("0-hyperbola, λ0", ZERO_COLOR, "line"),
                ("circle (3.28)", PATH_GRAY, "line"),
                CURRENT_JOINTS_ENTRY,
            ]
        )
        gui = session.client.gui
        with session.tabs.add_tab("Transitions"):
            gui.add_markdown(
                "Circle (3.28) around **λπ**: after one turn the tracked solution has changed "
                "assembly mode without crossing a singularity (figs. 3.9, 3.11)."
            )
            self.playback = Playback(
                session,
                "Play circle (3.28)",
                lambda: self.robot.transition_path("circle-3.28", 240),
                speed_label="Seconds per turn",
            )
        self._draw_overlays()
        self.real_plane.on_show(under_lock(session, self._draw_real_plane))
        session.on_change(self.update)

    # -- joint-space overlays (fig. 3.4) ----------------------------------------------

    def _draw_overlays(self) -> None:
        s, robot = self.s, self.s.robot
        lo, hi = robot.joint_limits(s.g)
        n = 70
        l1, l2 = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
        grid = np.stack([l1.ravel(), l2.ravel()], axis=-1)
        count = self.robot.real_solution_count(s.g, grid)
        self.joints.points(
            "four-region", grid[count >= 4], FOUR_REGION, size=1.0 / n, shape="square", below=True
        )
        ov = self.robot.joint_space_overlays(s.g)
        self.joints.curves("pi-hyperbola", [ov.pi_hyperbola], PI_COLOR, thickness=0.004)
        self.joints.curves("zero-hyperbola", [ov.zero_hyperbola], ZERO_COLOR, thickness=0.004)
        self.joints.marker("lambda_pi", ov.lambda_pi, PI_COLOR, radius=0.014)
        self.joints.marker("lambda_0", ov.lambda_0, ZERO_COLOR, radius=0.014)
        path = self.robot.transition_path("circle-3.28")
        self.joints.curves("circle-3.28", [path], PATH_GRAY, thickness=0.003)
        ymax = 1.2 * max(abs(s.g.a1), abs(s.g.a2), s.g.b1, s.g.b2) + float(hi.max())
        self.real_plane.set_ranges((-np.pi, np.pi), (-ymax, ymax))

    # -- real plane (figs. 4.7-4.8) -------------------------------------------------

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self._draw_overlays()
        if self.real_plane.visible:  # hidden: drawn when shown (a slider move costs nothing)
            self._draw_real_plane()

    def _draw_real_plane(self) -> None:
        s = self.s
        rp = self.robot.real_plane(s.g, s.q)
        c1, c2 = rp.first, rp.second
        self.real_plane.curves(
            "constraints", [*c1, *c2], [CURVE_41] * len(c1) + [CURVE_42] * len(c2), thickness=0.005
        )
        fk = s.fk
        if fk is None:
            return
        labels = [lab for lab in range(fk.count) if fk.real[s.order[lab]]]
        x = np.real(fk.pose[s.order[labels]]).reshape(-1, 2)
        x[:, 0] = np.angle(np.exp(1j * x[:, 0]))
        colors = np.array([label_color(lab) for lab in labels]).reshape(-1, 3)
        self.real_plane.pickable_points("solutions", x, colors, lambda i: s.select(labels[i]))
        if s.selected in labels:
            self.real_plane.marker("selected", x[labels.index(s.selected)], (20, 20, 20), radius=0.012)

    def close(self) -> None:
        self.playback.close()
