"""Four-bar panel (PaRoLa 4.3.1, fig. 4.3a): the complete configuration space, a curve in
(theta1, theta2, theta3), drawn in a turnable orthographic view of the cube [-pi, pi]^3 with
one colour per branch, the dead points of the chosen input, the FK solutions at the current
input and a handle that slides the mechanism along the curve; the Grashof classification
of the design, updated as the geometry is edited, and the choice of the input angle.

No maths here: the branches, dead points and classification come from ``robots.fourbar``;
this module only projects and draws them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from app.lab.guard import set_value
from app.lab.panels.blocks import SING_COLORS, robot_as
from robots import FourBar

if TYPE_CHECKING:
    from app.lab.session import Session

BRANCH_COLORS = [(20, 70, 170), (210, 100, 10), (30, 140, 70), (140, 40, 150)]
CUBE_COLOR = (185, 185, 195)
CURRENT = (230, 30, 30)
INPUTS = ["θ1 (crank)", "θ2 (coupler)", "θ3 (rocker)"]
GRASHOF_TEXT = {
    "crank-rocker": "Grashof crank-rocker: the shortest link, next to the ground, turns fully",
    "double-crank": "Grashof double crank (drag link): the ground is shortest, crank and rocker turn fully",
    "double-rocker": "Grashof double rocker: the coupler is shortest and turns fully; crank and rocker rock",
    "triple-rocker": "non-Grashof triple rocker: no link turns fully relative to the ground",
    "change-point": "change point (s + l = p + q): the branches cross where all links are aligned",
}


class FourBarPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, FourBar)
        half = np.pi * (np.sqrt(3.0) + 0.1)  # the view's largest extent: pi sqrt(3)
        self.board = session.board(
            "cspace",
            xrange=(-half, half),
            yrange=(-half, half),
            title="Configuration space (θ1, θ2, θ3)",
            xlabel="turnable view of the cube [-π, π]³ [rad]",
            ylabel="θ3 up [rad]",
            equal=True,
        )
        self.board.key(
            [
                ("branch 1", BRANCH_COLORS[0], "line"),
                ("branch 2", BRANCH_COLORS[1], "line"),
                ("dead points of the input", SING_COLORS["parallel"], "dot"),
                ("current configuration (drag)", CURRENT, "dot"),
                ("FK solutions (click)", (40, 110, 200), "dot"),
            ]
        )
        gui = session.client.gui
        with session.tabs.add_tab("Four-bar"):
            gui.add_markdown(
                "The whole configuration space of the four-bar is a curve in (θ1, θ2, θ3) "
                "(4.3.1). Drag the red handle: the mechanism slides along its branch."
            )
            self.grashof_md = gui.add_markdown("")
            self.input = gui.add_dropdown("Input angle", INPUTS, initial_value=INPUTS[session.g.k])
            self.azimuth = gui.add_slider("View azimuth [°]", -180.0, 180.0, 1.0, -35.0)
            self.elevation = gui.add_slider("View elevation [°]", -80.0, 80.0, 1.0, 25.0)
            self.branches_md = gui.add_markdown("")
        self.input.on_update(lambda _e: self._choose_input())
        self.azimuth.on_update(lambda _e: self._draw_static())
        self.elevation.on_update(lambda _e: self._draw_static())
        self.branches: list[np.ndarray] = []
        self._draw_static()
        self.board.draggable("current", self._project(self._current())[0], self._dragged)
        session.on_change(self.update)

    # -- projection (drawing only) -----------------------------------------------------

    def _project(self, theta: np.ndarray) -> np.ndarray:
        """Angles ``(..., 3)`` (wrapped into [-pi, pi)) -> board points ``(..., 2)`` of an
        orthographic view turned by the azimuth about the theta3 axis and tilted by the
        elevation."""
        t = np.asarray(theta, dtype=float).reshape(-1, 3)
        az, el = np.radians(float(self.azimuth.value)), np.radians(float(self.elevation.value))
        x = t[:, 0] * np.cos(az) + t[:, 1] * np.sin(az)
        depth = -t[:, 0] * np.sin(az) + t[:, 1] * np.cos(az)
        y = t[:, 2] * np.cos(el) + depth * np.sin(el)
        return np.stack([x, y], axis=-1)

    @staticmethod
    def _wrapped_runs(branch: np.ndarray) -> list[np.ndarray]:
        """A continuous branch cut into runs inside the cube (split where an angle wraps)."""
        w = np.angle(np.exp(1j * branch))
        jump = np.any(np.abs(np.diff(w, axis=0)) > np.pi, axis=-1)
        cuts = np.flatnonzero(jump) + 1
        return [r for r in np.split(w, cuts) if len(r) > 1]

    def _current(self) -> np.ndarray:
        return np.real(np.asarray(self.s.x, dtype=complex)).astype(float)

    # -- drawing ---------------------------------------------------------------------

    def _draw_static(self) -> None:
        s = self.s
        self.branches = self.robot.configuration_space(s.g, 721)
        corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float) * np.pi
        edges = [
            corners[[a, b]]
            for a in range(8)
            for b in range(a + 1, 8)
            if np.sum(corners[a] != corners[b]) == 1
        ]
        self.board.curves("cube", [self._project(e) for e in edges], CUBE_COLOR, thickness=0.002)
        origin = np.full(3, -np.pi)
        axes = [np.stack([origin, origin + 2 * np.pi * np.eye(3)[j]]) for j in range(3)]
        self.board.curves("axes", [self._project(a) for a in axes], (90, 90, 100), thickness=0.003)
        tips = np.array([self._project(a[1])[0] for a in axes])
        self.board.point_labels("axes", tips, ["θ1", "θ2", "θ3"])
        runs, colors = [], []
        for i, br in enumerate(self.branches):
            for r in self._wrapped_runs(br):
                runs.append(self._project(r))
                colors.append(BRANCH_COLORS[i % len(BRANCH_COLORS)])
        if runs:
            self.board.curves("branches", runs, colors, thickness=0.009)
        else:
            self.board.hide("curve/branches")
        dead = [c.pose[0] for c in s.robot.singularities(s.g)]
        self.board.points(
            "dead",
            self._project(np.array(dead)) if dead else np.zeros((0, 2)),
            SING_COLORS["parallel"],
            size=0.03,
        )
        gr = self.robot.grashof(s.g)
        rotates = "turns fully" if self.robot.input_rotates(s.g) else "rocks between dead points"
        self.grashof_md.content = (
            f"**{GRASHOF_TEXT[gr.type]}** (p + q − s − l = {gr.margin:+.4g} {s.robot.length_unit}). "
            f"Input {INPUTS[s.g.k]}: {rotates}."
        )
        rows = ["| branch | θ1 | θ2 | θ3 |", "|---|---|---|---|"]
        for i, br in enumerate(self.branches):
            turns = ["turns" if abs(br[-1, j] - br[0, j]) > np.pi else "rocks" for j in range(3)]
            rows.append(f"| {i + 1} | " + " | ".join(turns) + " |")
        if not self.branches:
            rows.append("| — | the design cannot be assembled | | |")
        self.branches_md.content = "\n".join(rows)
        if s.fk is not None:
            self.update({"q"})

    def _dragged(self, uv: np.ndarray) -> None:
        """Slide to the configuration of the curve nearest the handle (in the view)."""
        best, best_d = None, np.inf
        for br in self.branches:
            w = np.angle(np.exp(1j * br))
            d = np.linalg.norm(self._project(w) - np.asarray(uv, dtype=float)[:2], axis=-1)
            i = int(np.argmin(d))
            if d[i] < best_d:
                best, best_d = w[i], float(d[i])
        if best is None:
            return
        s = self.s
        s.mode = "FK"
        s.set_joints(np.array([best[s.g.k]]), pose_hint=best)

    def _choose_input(self) -> None:
        k = INPUTS.index(self.input.value) + 1
        if k != self.s.g.input:
            self.s.set_geometry({"input": k})

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            if INPUTS.index(self.input.value) != s.g.k:
                set_value(self.input, INPUTS[s.g.k])
            self._draw_static()
            return
        if s.fk is None:
            return
        uv = self._project(np.real(s.fk.pose[s.order]))
        real = s.fk.real[s.order]
        colors = np.array([label_color(lab) for lab in range(len(uv))])
        self.board.pickable_points("solutions", uv[real], colors[real], self._pick, size=0.02)
        here = self._project(self._current())[0]
        self.board.marker("current", here, CURRENT, radius=0.014)
        self.board.move_draggable("current", here)

    def _pick(self, i: int) -> None:
        s = self.s
        labels = [lab for lab in range(s.fk.count) if s.fk.real[s.order[lab]]] if s.fk is not None else []
        if i < len(labels):
            s.select(labels[i])

    def close(self) -> None:
        pass
