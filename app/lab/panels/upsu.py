"""2UPS-U panel (thesis 4.4.3.2, fig. 4.9f-h; 3.6.4, fig. 3.36c): the real plane (alpha,
beta) with the curves of the two leg constraints, whose intersections are the real FK
solutions (click one to take it), over the parallel-singularity locus of the output plane.
The joint-plane panel shows the same locus mapped to (d1, d2) (fig. 3.36a). No maths here."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from app.lab.panels.blocks import SING_COLORS, SOLUTIONS_ENTRY, robot_as
from robots import UPSU

if TYPE_CHECKING:
    from app.lab.session import Session

CURVE1 = (220, 40, 40)  # leg 1, red as in fig. 4.9f
CURVE2 = (40, 80, 220)  # leg 2, blue
LOCUS = (150, 150, 160)
DIAMOND = (200, 30, 160)


class UPSUPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, UPSU)
        self.real = session.board(
            "real",
            xrange=(-np.pi, np.pi),
            yrange=(-np.pi, np.pi),
            title="Real plane (α, β): leg constraints",
            xlabel="α [rad]",
            ylabel="β [rad]",
            equal=True,
        )
        self.real.key(
            [
                ("leg 1: |R B1 − A1| = d1", CURVE1, "line"),
                ("leg 2: |R B2 − A2| = d2", CURVE2, "line"),
                ("parallel singularity (fig. 3.36c)", LOCUS, "line"),
                SOLUTIONS_ENTRY,
            ]
        )
        self.joints = session.boards.get("joints")
        if self.joints is not None:
            self.joints.key([*self.joints.key_entries, ("point diamond (fig. 3.36a)", DIAMOND, "dot")])
        self._locus()
        session.on_change(self.update)

    def _locus(self) -> None:
        s = self.s
        self.real.curves("locus", self.robot.output_singularities(s.g, 121), LOCUS, thickness=0.003)
        if self.joints is None:
            return
        points = self.robot.point_singularities(s.g, self.robot.singularities(s.g))
        self.joints.hide("marker/diamond")
        for i, p in enumerate(points):
            self.joints.marker(f"diamond{i}", p, DIAMOND, radius=0.014)

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            self._locus()
        c1, c2 = self.robot.real_plane(s.g, s.q, 121)
        self.real.curves("constraints", [*c1, *c2], [CURVE1] * len(c1) + [CURVE2] * len(c2), thickness=0.005)
        fk = s.fk
        if fk is None:
            return
        labels = [lab for lab in range(fk.count) if fk.real[s.order[lab]]]
        x = np.angle(np.exp(1j * np.real(fk.pose[s.order[labels]]))).reshape(-1, 2)
        colors = np.array([label_color(lab) for lab in labels]).reshape(-1, 3)
        self.real.pickable_points("solutions", x, colors, lambda i: s.select(labels[i]))
        if s.selected in labels:
            self.real.marker("selected", x[labels.index(s.selected)], SING_COLORS["parallel"], radius=0.012)

    def close(self) -> None:
        pass
