"""The active joint plane of a 2-DOF robot (fig. 3.4; PaRoLa fig. 4.10d).

Shows the singularity locus mapped to the joints, the current joint point, and lets the
student click or drag anywhere in the plane to run the FK there. Robot-specific panels add
their own overlays to the same board (``session.boards["joints"]``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, SING_COLORS, SING_KEY

if TYPE_CHECKING:
    from app.lab.session import Session


class JointPlanePanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return len(getattr(robot, "joint_names", ())) == 2

    def __init__(self, session: Session) -> None:
        self.s = session
        specs = session.robot.joint_specs(session.g)
        self.board = session.board(
            "joints",
            xrange=(specs[0].min, specs[0].max),
            yrange=(specs[1].min, specs[1].max),
            title="Joint space",
            xlabel=f"{specs[0].name} [{specs[0].unit}]",
            ylabel=f"{specs[1].name} [{specs[1].unit}]",
        )
        self.board.key(SING_KEY + [CURRENT_JOINTS_ENTRY])
        self.board.on_click(self._goto)
        self.board.draggable("current", session.q, self._goto)
        self._draw_singularities()
        session.on_change(self.update)

    def _goto(self, uv: np.ndarray) -> None:
        self.s.mode = "FK"
        self.s.set_joints(np.asarray(uv, dtype=float))

    def _draw_singularities(self) -> None:
        s = self.s
        specs = s.robot.joint_specs(s.g)
        self.board.set_ranges((specs[0].min, specs[0].max), (specs[1].min, specs[1].max))
        curves = s.robot.singularities(s.g)
        for kind, color in SING_COLORS.items():
            lines = [c.joints for c in curves if c.type == kind]
            self.board.curves(f"sing-{kind}", lines, color, thickness=0.006)

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self._draw_singularities()
        self.board.marker("current", self.s.q, (230, 30, 30), radius=0.02)
        self.board.move_draggable("current", self.s.q)

    def close(self) -> None:
        pass
