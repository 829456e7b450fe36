"""3UPS-PU (Tricept) panels (thesis 4.3.1, fig. 4.3g; ref. [141]): the joint-space slice of
the singularity surface det J = 0 with the current point draggable (fig. 4.10c style), and
the four eightfold special singularities (the analogues of lambda_0 and lambda_pi of the
2RPR-PR), listed with their FK multiplicity and reachable with one click. No maths here."""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, SING_KEY, robot_as
from app.lab.panels.slice_board import SliceBoard
from robots import Tricept

if TYPE_CHECKING:
    from app.lab.session import Session

SPECIAL_COLOR = (200, 30, 160)


class TriceptPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, Tricept)
        g = session.g
        gui = session.client.gui
        with session.tabs.add_tab("Slice"):
            gui.add_markdown(
                "Singularity surface det J = 0 cut by a plane of the joint space. Drag the red "
                "point or click the plane to run the FK there. Magenta: the special points λ "
                "(their l1, l2; on this plane when the fixed joint has their value)."
            )
            self.slice = SliceBoard(session, [(0.0, g.l_max)] * 3, 91, 2, self._overlays)
            self.slice.board.key(
                [*SING_KEY, ("eightfold special point λ", SPECIAL_COLOR, "dot"), CURRENT_JOINTS_ENTRY]
            )
        with session.tabs.add_tab("Special points"):
            gui.add_markdown(
                "**Eightfold special singularities** ([141]): P on the base plane and the "
                "platform flat on it (α, β ∈ {0, π}); the whole Jacobian vanishes and eight "
                "assembly modes coincide, like λ0 and λπ of the 2RPR-PR (3.1.1.2-3)."
            )
            self.table = gui.add_markdown("")
            self.choice = gui.add_dropdown("Special point", ["λ00"], initial_value="λ00")
            self.go = gui.add_button("Go to this point (FK)")
            self.go.on_click(lambda _e: self._goto())
        self._fill()
        session.on_change(self.update)

    def _fill(self) -> None:
        sp = self.robot.special_singularities(self.s.g)
        rows = ["| point | l1 | l2 | l3 | (z, α, β) |", "|---|---|---|---|---|"]
        for i, name in enumerate(sp.names):
            q, x = sp.joints[i], sp.pose[i]
            rows.append(f"| {name} | {q[0]:.4f} | {q[1]:.4f} | {q[2]:.4f} | (0, {x[1]:.3f}, {x[2]:.3f}) |")
        self.table.content = "\n".join(rows)
        self.choice.options = list(sp.names)

    def _goto(self) -> None:
        sp = self.robot.special_singularities(self.s.g)
        q = sp.joints[list(sp.names).index(self.choice.value)]
        self.s.mode = "FK"
        self.s.set_joints(q)
        fk = self.s.fk
        if fk is not None:
            self.s.status(f"{self.choice.value}: FK multiplicity {int(fk.multiplicity.max())} at z = 0")

    def _overlays(self, fixed: int, value: float) -> None:
        sp = self.robot.special_singularities(self.s.g)
        free = [j for j in range(3) if j != fixed]
        for i in range(len(sp.names)):
            self.slice.board.marker(f"special{i}", sp.joints[i][free], SPECIAL_COLOR, radius=0.014)

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self._fill()
        self.slice.update(changed)

    def close(self) -> None:
        self.slice.close()
