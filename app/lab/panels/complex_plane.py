"""The complex plane of the FK solutions (thesis 3.2.1, fig. 3.6; PaRoLa 4.4.3.1).

Every solution of ``robot.complex_coordinate`` (e.g. phi) is a coloured ball that keeps its
label and colour along continuous motion (tracking in the session). Two views: the
modified-polar one (3.27), rho = rho0 + Im(phi), a ring of radius rho0 holding the real
solutions; and the cylindrical one, Re(phi) as angle and Im(phi) as height. Complex
solutions are drawn translucent (non-physical); clicking a real one selects it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from kinematics import tracking

if TYPE_CHECKING:
    from app.lab.session import Session

RHO0 = tracking.RHO0


class ComplexPlanePanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return getattr(robot, "complex_coordinate", None) is not None

    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        self.j = robot.pose_names.index(robot.complex_coordinate)
        name = robot.complex_coordinate
        r = RHO0 + 2.5
        self.board = session.board(
            "complex",
            xrange=(-r, r),
            yrange=(-r, r),
            title=f"Complex plane of {name}",
            xlabel="u = ρ cos Re(φ)",
            ylabel="v = ρ sin Re(φ)",
        )
        gui = session.client.gui
        with session.tabs.add_tab("Complex plane"):
            self.view = gui.add_dropdown(
                "Representation", ["modified polar (3.27)", "cylindrical (fig. 3.6c)"]
            )
            self.trail = gui.add_checkbox("Trails", True)
            self.clear = gui.add_button("Clear trails")
            self.table = gui.add_markdown("")
        self.view.on_update(lambda _e: self._redraw_static())
        self.clear.on_click(lambda _e: self._clear_trails())
        self.trails: list[list[np.ndarray]] = []
        self._redraw_static()
        session.on_change(self.update)

    def _cylindrical(self) -> bool:
        return self.view.value.startswith("cylindrical")

    def _redraw_static(self) -> None:
        t = np.linspace(0, 2 * np.pi, 181)
        ring = np.stack([RHO0 * np.cos(t), RHO0 * np.sin(t)], axis=-1)
        self.board.curves("real-circle", [ring], (120, 120, 130), thickness=0.004)
        # reference angles 0 and pi on the ring
        self.board.curves(
            "axes", [np.array([[-RHO0 - 2, 0], [RHO0 + 2, 0]])], (200, 200, 205), thickness=0.002
        )
        self._clear_trails()

    def _clear_trails(self) -> None:
        self.trails = []
        self.board.hide("curve/trail")
        if self.s.fk is not None:
            self.update({"q"})

    def _uv(self, phi: np.ndarray) -> np.ndarray:
        if not self._cylindrical():
            return tracking.modified_polar(phi)
        # cylinder seen slightly from below: angle -> u, height Im(phi) -> v (oblique)
        c = tracking.cylindrical(phi, radius=RHO0)
        return np.stack([c[..., 0], 0.35 * c[..., 1] + c[..., 2]], axis=-1)

    def update(self, changed: set[str]) -> None:
        s = self.s
        if s.fk is None:
            return
        if "geometry" in changed:
            self.trails = []
        phi = s.fk.pose[s.order, self.j]
        uv = self._uv(phi)
        rows = ["| σ | Re | Im | |", "|---|---|---|---|"]
        for lab, p in enumerate(uv):
            idx = s.order[lab]
            real = bool(s.fk.real[idx])
            self.board.marker(
                f"sol{lab}",
                p,
                label_color(lab),
                radius=0.03 if lab == s.selected else 0.022,
                opacity=None if real else 0.45,
                on_click=(lambda lab=lab: s.select(lab)) if real else None,
            )
            tag = "real" if real else "complex"
            rows.append(f"| σ{lab + 1} | {phi[lab].real:+.4f} | {phi[lab].imag:+.4f} | {tag} |")
        self.table.content = "\n".join(rows)
        if self.trail.value:
            if len(self.trails) != len(uv):
                self.trails = [[] for _ in uv]
            for lab, p in enumerate(uv):
                tr = self.trails[lab]
                if not tr or np.linalg.norm(tr[-1] - p) > 1e-3:
                    tr.append(p)
                    del tr[:-600]
                if len(tr) > 1:
                    self.board.curves(f"trail{lab}", [np.array(tr)], label_color(lab), thickness=0.004)

    def close(self) -> None:
        pass
