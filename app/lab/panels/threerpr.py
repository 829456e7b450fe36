"""3RPR panels (thesis 3.4, figs. 3.15-3.17, 4.10-4.11): the joint-space slice with the
current point draggable, the pi- and 0-hyperboloids and gamma-curves of the analytic robot,
shifting joint F while the singularity locus deforms (figs. 4.11c-g), the workspaces, and
the nonsingular transitions t0 (3.48) and the constant-rho2 circle (3.49)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.guard import set_value
from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, PATH_COLOR, SING_KEY, Playback, robot_as, under_lock
from app.lab.panels.planar import WorkspaceBoard
from app.lab.panels.slice_board import SliceBoard
from robots import ThreeRPR

if TYPE_CHECKING:
    import viser

    from app.lab.session import Session

PI_COLOR = (120, 60, 160)
ZERO_COLOR = (30, 140, 120)
GAMMA_COLOR = (230, 120, 20)
CUBE_COLOR = (185, 185, 195)
#: the rho2 axis of the oblique joint-space view: half length, 30 degrees
OBLIQUE = 0.5 * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])


class ThreeRPRPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, ThreeRPR)
        g = session.g
        span = 1.6 * max(abs(g.c2), abs(g.c3), abs(g.d3), g.l2, g.l3)
        gui = session.client.gui
        with session.tabs.add_tab("Slice"):
            gui.add_markdown(
                "Singularity locus cut by a plane of the joint space (fig. 4.10c). Drag the red "
                "point or click the plane to run the FK there (fig. 4.10d)."
            )
            self.slice = SliceBoard(session, [(0.0, span)] * 3, 121, 1, self._overlays)
            self.slice.add_cusp_finder()
            self.slice.board.key(
                [
                    *SING_KEY,
                    ("π- and 0-hyperboloids", PI_COLOR, "line"),
                    ("γ points, cusps", GAMMA_COLOR, "dot"),
                    CURRENT_JOINTS_ENTRY,
                ]
            )
            gui.add_markdown("**Shift joint F** (figs. 4.11c-g): the locus deforms live.")
            self.c3 = gui.add_slider("F: c3", -1.5 * span, 1.5 * span, 0.005, float(g.c3))
            self.d3 = gui.add_slider("F: d3", -span, span, 0.005, float(g.d3))
        with session.tabs.add_tab("Live workspace"):
            self.ws = WorkspaceBoard(session, (-1.5 * span, 1.5 * span), (-1.5 * span, 1.5 * span))
        self.span = span
        self._current: viser.IcosphereHandle | None = None  #: the current joints' ball
        depth = span * OBLIQUE  # where the rho2 axis ends on the page
        self.space = session.board(
            "joint3d",
            xrange=(0.0, span + depth[0]),
            yrange=(0.0, span + depth[1]),
            title="Joint space (fig. 3.15a), oblique view",
            xlabel="rho1 [u]",
            ylabel="rho3 [u]; rho2 [u] recedes at 30°",
        )
        self.space.key(
            [
                ("singularity surface", (60, 60, 70), "line"),
                ("γ-curves at rho2 = 1", GAMMA_COLOR, "line"),
                ("transition t0 (3.48)", PATH_COLOR, "line"),
                ("cube [0, span]³", CUBE_COLOR, "line"),
            ]
        )
        self._space_nodes: dict[str, viser.SceneNodeHandle] = {}
        self.space_worker = session.add_worker(
            self._draw_space,
            lambda e: session.notify(f"Joint space: {e}"),
            board=self.space,
            min_interval_s=0.2,
        )
        self.space_worker.request()
        self.space.on_show(under_lock(session, self._draw_current))
        with session.tabs.add_tab("Transitions"):
            gui.add_markdown(
                "Closed joint paths around **γ0⁻** (thesis 3.4.2): the tracked solution comes "
                "back as another assembly mode without crossing a singularity (figs. 3.15-3.17)."
            )
            self.t0 = Playback(session, "Play t0 (3.48)", lambda: self.robot.transition_path("t0", 240))
            self.circle = Playback(
                session, "Play ρ2 = 1 circle (3.49)", lambda: self.robot.transition_path("rho2-circle", 240)
            )
        self.c3.on_update(lambda _e: self._shift_f())
        self.d3.on_update(lambda _e: self._shift_f())
        session.on_change(self.update)

    def _shift_f(self) -> None:
        g = self.s.g
        c3, d3 = float(self.c3.value), float(self.d3.value)
        if (c3, d3) != (g.c3, g.d3):
            self.s.set_geometry({"c3": c3, "d3": d3})

    def _overlays(self, fixed: int, value: float) -> None:
        s, b = self.s, self.slice.board
        free = [j for j in range(3) if j != fixed]
        if self.robot.is_analytic(s.g):
            o = self.robot.analytic_overlays(s.g, fixed, value)
            b.curves("pi-hyperboloid", [c[:, free] for c in o.pi_hyperboloid], PI_COLOR, thickness=0.004)
            b.curves(
                "zero-hyperboloid", [c[:, free] for c in o.zero_hyperboloid], ZERO_COLOR, thickness=0.004
            )
            for name, pts in o.gamma_points.items():
                key = "gamma_" + name.replace("+", "p").replace("-", "m")
                if len(pts):
                    b.marker(key, pts[0][free], GAMMA_COLOR, radius=0.014)
                else:
                    b.hide(f"marker/{key}")
        else:
            b.hide("curve/pi-hyperboloid")
            b.hide("curve/zero-hyperboloid")
            b.hide("marker/gamma_")
        if fixed == 1 and abs(value - 1.0) < 1e-9:
            path = self.robot.transition_path("rho2-circle", 121)
            b.curves("path-3.49", [path[:, free]], PATH_COLOR, thickness=0.003)
        else:
            b.hide("curve/path-3.49")

    # -- 3D joint space (fig. 3.15a) ----------------------------------------------------

    def _to_space(self, q: np.ndarray) -> np.ndarray:
        """Joints ``(..., 3)`` -> board points of the oblique (cabinet) projection:
        rho1 to the right, rho3 up, rho2 receding at 30 degrees, half length."""
        q = np.asarray(q, dtype=float)
        uv = q[..., [0, 2]] + q[..., 1:2] * OBLIQUE
        return self.space.to_world(uv)

    def _segments(
        self, name: str, lines: list[np.ndarray], color: tuple[int, int, int], width: float
    ) -> None:
        segs = [
            np.stack([self._to_space(ln[:-1]), self._to_space(ln[1:])], axis=1) for ln in lines if len(ln) > 1
        ]
        old = self._space_nodes.pop(name, None)
        if old is not None:
            old.remove()
        if segs:
            self._space_nodes[name] = self.s.client.scene.add_line_segments(
                f"{self.space.root}/space/{name}",
                np.concatenate(segs).astype(np.float32),
                color,
                thickness=width * self.space.size,
            )

    def _draw_space(self) -> None:
        s = self.s
        span = self.span

        def in_cube(lines: list[np.ndarray]) -> list[np.ndarray]:
            return [ln[np.all((ln >= 0) & (ln <= span), axis=-1)] for ln in lines]

        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float) * span
        pairs = [(a, b) for a in range(8) for b in range(a + 1, 8)]
        edges = [corners[[a, b]] for a, b in pairs if np.sum(corners[a] != corners[b]) == 1]
        g = s.g
        surface = in_cube(self.robot.singularity_surface(g, span))
        gamma = (
            in_cube(list(self.robot.analytic_overlays(g, 1, 1.0).gamma.values()))
            if self.robot.is_analytic(g)
            else []
        )
        t0 = in_cube([self.robot.transition_path("t0", 121)])
        with self.space_worker.drawing():  # ends the job if the tab closed while it was computed
            self._segments("cube", edges, CUBE_COLOR, 0.002)
            self._segments("surface", surface, (60, 60, 70), 0.002)
            self._segments("gamma", gamma, GAMMA_COLOR, 0.005)
            self._segments("t0", t0, PATH_COLOR, 0.003)

    def _draw_current(self) -> None:
        """The current joints' ball in the 3D joint space: created once, then moved (a slider
        move sends a position, not a new mesh)."""
        w = self._to_space(np.asarray(self.s.q, dtype=float))
        pos = (float(w[0]), float(w[1]), float(w[2]))
        if self._current is None:
            self._current = self.s.client.scene.add_icosphere(
                f"{self.space.root}/space/current",
                radius=0.02 * self.space.size,
                color=(230, 30, 30),
                position=pos,
            )
        else:
            self._current.position = pos

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self.space_worker.request()
        if self.space.visible:  # hidden: moved when shown (a slider move sends nothing)
            self._draw_current()
        if "geometry" in changed:
            g = self.s.g
            if float(self.c3.value) != g.c3:
                set_value(self.c3, float(g.c3))
            if float(self.d3.value) != g.d3:
                set_value(self.d3, float(g.d3))
        self.slice.update(changed)
        self.ws.update(changed)

    def close(self) -> None:
        for part in (self.slice, self.ws, self.t0, self.circle, self.space_worker):
            part.close()
