"""HyReCRo panels (thesis 5.5, 7.4): the robot on a beam structure, switching the fixed foot,
walking, the IK target with the feasible regions R_f, self-motions, the module workspaces and
the PSIK presets and workspace.

The robot drawing of the session is in the frame of foot A; this panel places it in the world
(structure) frame by setting the transform of the ``/robot`` scene node to T_world_A. All maths
is asked of :class:`robots.hyrecro.HyReCRo`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import label_color
from app.lab.guard import SyncGuard, on_event, set_value
from app.lab.panels.blocks import robot_as
from robots.hyrecro import HyReCRo
from robots.structures import STRUCTURES, structure

if TYPE_CHECKING:
    import viser

    from app.lab.session import Session

FIXED_COLOR = (255, 140, 0)  # the fixed foot is orange, as in the original simulator (5.5.1)
BEAM_COLOR = (175, 178, 185)
BRANCHES_1 = [(-1, -1), (-1, 1), (1, -1), (1, 1)]
BRANCHES_2 = [(0, -1), (0, 1)]
PSIK_PRESETS = {
    "longitudinal (ω = π/2)": np.pi / 2,
    "concave (ω = π/4)": np.pi / 4,
    "convex (ω = 3π/4)": 3 * np.pi / 4,
}


def branch_name(br: tuple[int, int]) -> str:
    return f"σ2 = {br[1]:+d}" if br[0] == 0 else f"σ1 = {br[0]:+d}, σ2 = {br[1]:+d}"


class HyReCRoPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, HyReCRo)
        self.fixed = "A"
        self.structure = structure(STRUCTURES[0])
        self.T_world_fixed = np.array(self.structure.start)
        self.T_world_A = self.T_world_fixed.copy()
        self.T_world_B = self.T_world_fixed.copy()
        self.target_T: np.ndarray | None = None  # T_B/A of the IK target
        self.regions: dict[tuple[int, int], np.ndarray] = {}
        self.branch: tuple[int, int] | None = None
        self._rf3d: dict[int, viser.SceneNodeHandle] = {}
        self._syncing = SyncGuard()  # true while the panel itself writes widget values
        self._resolving = False
        self.case2 = False
        gui = session.client.gui
        with session.tabs.add_tab("Climb"):
            self.structure_dd = gui.add_dropdown("Structure", list(STRUCTURES))
            self.beam_w = gui.add_number("Beam width [cm]", 22.0, min=2.0, max=80.0, step=0.5)
            self.beam_h = gui.add_number("Beam height [cm]", 22.0, min=2.0, max=80.0, step=0.5)
            self.tol = gui.add_number("Attach tolerance [cm]", 0.5, min=0.01, max=5.0, step=0.01)
            self.fixed_md = gui.add_markdown("")
            self.switch_btn = gui.add_button("Switch foot")
            self.show_boxes = gui.add_checkbox("Show collision cuboids", False)
            self.collision_md = gui.add_markdown("")
            gui.add_markdown("**PSIK postures** (5.3): planar, symmetric")
            self.psik_dd = gui.add_dropdown("Movement", list(PSIK_PRESETS))
            self.mu = gui.add_slider("μ [cm]", 1.0, 60.0, 0.1, 15.0)
            self.y1 = gui.add_slider("y1 [cm]", 15.0, 30.0, 0.05, 22.0)
            self.y2 = gui.add_slider("y2 [cm]", 15.0, 30.0, 0.05, 22.0)
            self.psik_btn = gui.add_button("Apply PSIK posture")
            self.step_btn = gui.add_button("Step: PSIK posture, then attach the free foot")
            self.psik_md = gui.add_markdown("")
        with session.tabs.add_tab("R_f"):
            gui.add_markdown("Target of the **free foot** in the world frame (Z1X2Z3 Euler, 5.5.2)")
            self.tx = gui.add_number("x [cm]", 0.0, step=0.1)
            self.ty = gui.add_number("y [cm]", 0.0, step=0.1)
            self.tz = gui.add_number("z [cm]", 0.0, step=0.1)
            self.ea = gui.add_number("Z1 [rad]", 0.0, step=0.01)
            self.eb = gui.add_number("X2 [rad]", 0.0, step=0.01)
            self.ec = gui.add_number("Z3 [rad]", 0.0, step=0.01)
            self.use_current = gui.add_button("Target = current free foot")
            self.samples = gui.add_slider("Samples per branch", 1000, 50000, 1000, 20000)
            self.rf_collisions = gui.add_checkbox("Collision-free postures only", True)
            self.solve_btn = gui.add_button("Solve IK (feasible regions R_f)")
            self.rf_md = gui.add_markdown("")
            self.branch_boxes = {
                br: gui.add_checkbox(f"show {branch_name(br)}", True) for br in BRANCHES_1 + BRANCHES_2
            }
            self.branch_dd = gui.add_dropdown("Self-motion branch", ["—"])
            gui.add_markdown("**Self-motion** (decision variables, 5.4.5)")
            pm = float(self.robot.module_workspace(session.g)[:, 0].max())
            self.d_phi1B = gui.add_slider("φ1B [rad]", -pm, pm, 0.001, 0.0)
            self.d_phi2B = gui.add_slider("φ2B [rad] (R33² = 1)", -pm, pm, 0.001, 0.0)
            self.d_yB = gui.add_slider("yB [cm]", 0.0, 60.0, 0.01, 28.0)
            self.d_y1A = gui.add_slider("y1A [cm]", 0.0, 40.0, 0.01, 22.0)
            self.d_y1B = gui.add_slider("y1B [cm]", 0.0, 40.0, 0.01, 22.0)
            self.sm_md = gui.add_markdown("")
        self.rf_board = session.board(
            "rf",
            xrange=(-pm, pm),
            yrange=(0.0, 60.0),
            title="R_f (φ1B, yB)",
            xlabel="φ1B [rad]",
            ylabel="yB [cm]",
        )
        self.ws_board = session.board(
            "modules",
            xrange=(-1.0, 1.0),
            yrange=(15.0, 30.0),
            title="Module workspaces WS_pm (5.39)",
            xlabel="φij [rad]",
            ylabel="yij [cm]",
        )
        self.psik_board = session.board(
            "psik",
            xrange=(0.0, np.pi),
            yrange=(0.0, 60.0),
            title="PSIK workspace (ω, μ), fig. 5.6",
            xlabel="ω [rad]",
            ylabel="μ [cm]",
        )
        self.rf_board.on_click(self._pick_rf)
        self.structure_dd.on_update(lambda _e: self._set_structure())
        self.beam_w.on_update(lambda _e: self._set_structure())
        self.beam_h.on_update(lambda _e: self._set_structure())
        self.switch_btn.on_click(on_event(self.switch_foot))
        self.show_boxes.on_update(lambda _e: self.update({"q"}))
        self.psik_dd.on_update(lambda _e: self._preset_mu())
        self.psik_btn.on_click(on_event(self.apply_psik))
        self.step_btn.on_click(on_event(self.step))
        self.use_current.on_click(lambda _e: self._target_from_current())
        self.solve_btn.on_click(on_event(self.solve))
        for box in self.branch_boxes.values():
            box.on_update(lambda _e: self._draw_rf())
        self.branch_dd.on_update(lambda _e: self._on_branch())
        for h in (self.d_phi1B, self.d_phi2B, self.d_yB, self.d_y1A, self.d_y1B):
            h.on_update(lambda _e: self._self_motion())
        self._robot_frame = session.client.scene.add_frame("/robot", show_axes=False)
        self._draw_structure()
        session.on_change(self.update)
        self.update({"q", "geometry"})
        self._target_from_current()

    # -- structure and feet -------------------------------------------------------------

    def _set_structure(self) -> None:
        try:
            self.structure = structure(
                self.structure_dd.value, float(self.beam_w.value), float(self.beam_h.value)
            )
        except ValueError as exc:
            self.s.notify(str(exc))
            return
        self.fixed = "A"
        self.T_world_fixed = np.array(self.structure.start)
        self._draw_structure()
        self.s.set_joints(self.robot.home(self.s.g))

    def _draw_structure(self) -> None:
        scene = self.s.client.scene
        scene.add_frame("/panels/hyrecro/structure", show_axes=False)
        for old in getattr(self, "_beam_nodes", []):
            old.remove()
        self._beam_nodes = [
            scene.add_box(
                f"/panels/hyrecro/structure/{b.name}",
                color=BEAM_COLOR,
                dimensions=b.size,
                position=b.center,
                opacity=0.55,
                cast_shadow=False,
                receive_shadow=False,
            )
            for b in self.structure.beams
        ]

    def free_foot(self) -> str:
        return "B" if self.fixed == "A" else "A"

    def switch_foot(self) -> bool:
        """Attach the free foot (only if it lies on a beam face) and release the other."""
        free = self.free_foot()
        T_free = self.T_world_B if free == "B" else self.T_world_A
        face = self.robot.support(self.structure, T_free, float(self.tol.value))
        if face is None:
            self.s.notify(
                f"Foot {free} is not on a beam face (within {self.tol.value} cm): it cannot attach."
            )
            return False
        hits = self.robot.structure_collisions(self.s.g, self.s.q, self.structure, self.T_world_A)
        inside = [beam for part, beam in hits if part == f"foot_{free}"]
        if inside:
            self.s.notify(f"Foot {free} is inside {', '.join(inside)}: it cannot attach.")
            return False
        self.fixed, self.T_world_fixed = free, T_free.copy()
        self.s.status(f"Foot {free} attached to {face}; foot {self.free_foot()} is free.")
        self.update({"q"})
        return True

    # -- PSIK -----------------------------------------------------------------------------

    def _preset_mu(self) -> None:
        omega = PSIK_PRESETS[self.psik_dd.value]
        if np.isclose(omega, 3 * np.pi / 4):  # convex: foot size + half the beam width (5.3.2.3)
            set_value(self.mu, float(min(60.0, 1.25 * self.s.g.p + 0.5 * float(self.beam_w.value))))
        elif np.isclose(omega, np.pi / 4):
            set_value(self.mu, 27.4 if self.s.g == self.robot.default_geometry else float(self.mu.value))

    def apply_psik(self) -> bool:
        omega = PSIK_PRESETS[self.psik_dd.value]
        sol = self.robot.psik(
            self.s.g, self.fixed, float(self.mu.value), omega, float(self.y1.value), float(self.y2.value)
        )
        if not sol.real:
            self.psik_md.content = "No planar symmetric posture: |sin φ2| > 1 in (5.24)."
            return False
        self.psik_md.content = "feasible" if sol.feasible else "**outside the joint limits / WS_pm**"
        self.s.mode = "FK"
        self.s.set_joints(sol.joints)
        return bool(sol.feasible)

    def step(self) -> bool:
        """One step of a gait (figs. 5.7-5.8): the PSIK posture of the chosen movement, then
        the free foot attaches if it landed on a beam face (else the robot stays put)."""
        return self.apply_psik() and self.switch_foot()

    # -- IK target and R_f -----------------------------------------------------------------

    def _target_from_current(self) -> None:
        T_free = self.T_world_B if self.free_foot() == "B" else self.T_world_A
        pos, ang = self.robot.euler_of(T_free)
        for h, v in zip((self.tx, self.ty, self.tz, self.ea, self.eb, self.ec), (*pos, *ang), strict=True):
            set_value(h, round(float(v), 6))

    def target_world(self) -> np.ndarray:
        pos = np.array([self.tx.value, self.ty.value, self.tz.value], dtype=float)
        ang = np.array([self.ea.value, self.eb.value, self.ec.value], dtype=float)
        return self.robot.world_pose(pos, ang)

    def solve(self) -> int:
        """R_f of the target for every branch; moves the robot to a point of the first
        non-empty branch. Returns the number of feasible points."""
        s = self.s
        T_free = self.target_world()
        T = self.robot.target_T_B_A(self.fixed, self.T_world_fixed, T_free)
        T_world_A = self.T_world_fixed if self.fixed == "A" else T_free
        n = int(self.samples.value)
        if self.rf_collisions.value:
            regs = self.robot.feasible_region_collision_free(s.g, T, n, 0, self.structure, T_world_A)
        else:
            regs = self.robot.feasible_region(s.g, T, n, 0)
        self.target_T = T
        self.regions = {(r.sigma1, r.sigma2): r.points for r in regs}
        self.case2 = any(br[0] == 0 for br in self.regions)
        sizes = ", ".join(f"{branch_name(br)}: {len(p)}" for br, p in self.regions.items())
        self.rf_md.content = f"Case {2 if self.case2 else 1}; points per branch — {sizes}"
        nonempty = [br for br, p in self.regions.items() if len(p)]
        with self._syncing:
            self.branch_dd.options = [branch_name(br) for br in self.regions]
        self._draw_rf()
        if not nonempty:
            self.branch = None
            s.notify("Empty feasible regions: the target is not reachable (within limits, collision-free).")
            return 0
        self.branch = nonempty[0]
        set_value(self.branch_dd, branch_name(self.branch))
        pts = self.regions[self.branch]
        self.goto_point(pts[len(pts) // 2])
        return sum(len(p) for p in self.regions.values())

    def _draw_rf(self) -> None:
        case2 = getattr(self, "case2", False)
        scene = self.s.client.scene
        allp = [p for p in self.regions.values() if len(p)]
        if allp:
            pts = np.concatenate(allp)
            y0, y1 = float(pts[:, -1].min()) - 1.0, float(pts[:, -1].max()) + 1.0
            pm = float(self.d_phi1B.max)
            self.rf_board.set_ranges((-pm, pm), (y0, y1))
        for k, br in enumerate(BRANCHES_1 + BRANCHES_2):
            pts = self.regions.get(br, np.zeros((0, 2)))
            show = bool(self.branch_boxes[br].value) and br in self.regions and len(pts) > 0
            uv = pts[:, [0, -1]] if show else np.zeros((0, 2))
            self.rf_board.points(f"branch{k}", uv, label_color(k), size=0.008)
            old = self._rf3d.pop(k, None)
            if old is not None:
                old.remove()
            if case2 and show:
                # the 3D region (phi1B, phi2B, yB) of Case 2, drawn beside the robot
                ext = self.s.extent
                y_mid = float(np.median(pts[:, 2]))
                xyz = np.stack([pts[:, 0] * ext / 2, pts[:, 1] * ext / 2, (pts[:, 2] - y_mid) * ext / 20], -1)
                xyz = xyz + np.array([0.0, 2.2 * ext, ext])
                self._rf3d[k] = scene.add_point_cloud(
                    f"/panels/hyrecro/rf3d/branch{k}",
                    xyz.astype(np.float32),
                    np.array(label_color(k), dtype=np.uint8),
                    point_size=0.01 * ext,
                    precision="float32",
                )

    def _on_branch(self) -> None:
        if self._syncing:
            return
        names = {branch_name(br): br for br in self.regions}
        br = names.get(self.branch_dd.value)
        if br is None or not len(self.regions[br]):
            return
        self.branch = br
        pts = self.regions[br]
        self.goto_point(pts[len(pts) // 2])

    def _pick_rf(self, uv: np.ndarray) -> None:
        """Click on the R_f board: the nearest point of the chosen branch (Case 1)."""
        if self.branch is None or self.target_T is None:
            return
        pts = self.regions[self.branch]
        if not len(pts):
            return
        d = np.hypot((pts[:, 0] - uv[0]) * 10, pts[:, -1] - uv[1])
        self.goto_point(pts[int(np.argmin(d))])

    def goto_point(self, point: np.ndarray) -> None:
        """Move the robot to the posture of an R_f point (y1A, y1B at their minimum, 5.5.2)."""
        assert self.target_T is not None and self.branch is not None
        inv = self.robot.posture_at(self.s.g, self.target_T, point, self.branch)
        it = np.real(inv.intermediate[0])
        with self._syncing:
            set_value(self.d_phi1B, float(it[4]))
            set_value(self.d_phi2B, float(it[6]))
            set_value(self.d_yB, float(np.clip(it[9], self.d_yB.min, self.d_yB.max)))
            set_value(self.d_y1A, float(np.clip(it[1], self.d_y1A.min, self.d_y1A.max)))
            set_value(self.d_y1B, float(np.clip(it[5], self.d_y1B.min, self.d_y1B.max)))
        self.s.mode = "IK"
        self.s.set_joints(np.real(inv.joints[0]))
        self.rf_board.marker("current", [float(it[4]), float(it[9])], (20, 20, 20), radius=0.015)

    def _self_motion(self) -> None:
        if self._syncing or self.target_T is None or self.branch is None:
            return
        dec = {
            "phi1B": float(self.d_phi1B.value),
            "yB": float(self.d_yB.value),
            "y1A": float(self.d_y1A.value),
            "y1B": float(self.d_y1B.value),
        }
        if self.branch[0] == 0:
            dec["phi2B"] = float(self.d_phi2B.value)
            branch = {"sigma2": self.branch[1]}
        else:
            branch = {"sigma1": self.branch[0], "sigma2": self.branch[1]}
        ik = self.robot.ik(self.s.g, self.target_T.reshape(16), decision=dec, branch=branch)
        extra = self.robot.solution_extra(ik.extra, (0,))
        ok = bool(ik.real[0]) and bool(ik.within_limits[0])
        rA, rB = extra["ranges"]["y1A"], extra["ranges"]["y1B"]
        self.sm_md.content = (
            f"{'within limits' if ok else '**outside the limits**'}"
            f"{' — **legs collide**' if extra['collision'] else ''}; "
            f"y1A ∈ [{rA[0]:.2f}, {rA[1]:.2f}], y1B ∈ [{rB[0]:.2f}, {rB[1]:.2f}]"
        )
        if not ik.real[0]:
            return
        self.s.mode = "IK"
        self.s.set_joints(np.real(ik.joints[0]))
        self.rf_board.marker("current", [dec["phi1B"], dec["yB"]], (20, 20, 20), radius=0.015)

    # -- drawing ------------------------------------------------------------------------------

    def _draw_static(self) -> None:
        s = self.s
        outline = self.robot.module_workspace(s.g)
        self.ws_board.set_ranges(
            (float(outline[:, 0].min()) * 1.1, float(outline[:, 0].max()) * 1.1),
            (float(outline[:, 1].min()) - 1.0, float(outline[:, 1].max()) + 1.0),
        )
        self.ws_board.curves("ws", [outline, outline[:1]], (40, 40, 40), thickness=0.004)
        self.ws_board.curves("ws-close", [np.stack([outline[-1], outline[0]])], (40, 40, 40), thickness=0.004)
        pts = self.robot.psik_workspace(s.g, 6000, 0)
        # the axis from the bulk of the points (a few far outliers would squash the plot)
        top = float(np.quantile(pts[:, 1], 0.99)) * 1.15 if len(pts) else 60.0
        self.psik_board.set_ranges((0.0, np.pi), (0.0, top))
        self.psik_board.points("ws", pts, (150, 170, 210), size=0.006, below=True)
        for k, om in enumerate(PSIK_PRESETS.values()):
            self.psik_board.curves(
                f"line{k}", [np.array([[om, 0.0], [om, top]])], (200, 60, 60), thickness=0.003
            )

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            self._draw_static()
            pm = float(self.robot.module_workspace(s.g)[:, 0].max())
            for h in (self.d_phi1B, self.d_phi2B):
                h.min, h.max = -pm, pm
            if self.target_T is not None and not self._resolving:
                # a new design: recompute R_f for the same target (fig. 5.16)
                self._resolving = True
                try:
                    self.solve()
                finally:
                    self._resolving = False
        self.T_world_A, self.T_world_B = self.robot.world_feet(s.g, s.q, self.fixed, self.T_world_fixed)
        from kinematics.rotations import matrix_to_wxyz

        with s.client.atomic():
            self._robot_frame.position = tuple(self.T_world_A[:3, 3])
            self._robot_frame.wxyz = tuple(matrix_to_wxyz(self.T_world_A[:3, :3]))
            s.T_world_robot = self.T_world_A
            T_fix = self.T_world_A if self.fixed == "A" else self.T_world_B
            d = 2.6 * s.g.p
            foot = (
                (d, 0.3 * s.g.p, 2.1 * s.g.p),
                tuple(T_fix[:3, :3] @ np.array([0.0, 0.15 * s.g.p, 0.0]) + T_fix[:3, 3]),
                tuple(matrix_to_wxyz(T_fix[:3, :3])),
            )
            if foot != getattr(self, "_fixed_foot", None):  # the held foot moved (a step, a design)
                self._fixed_foot = foot
                s.client.scene.add_box(
                    "/panels/hyrecro/fixed_foot",
                    color=FIXED_COLOR,
                    dimensions=foot[0],
                    position=foot[1],
                    wxyz=foot[2],
                    opacity=0.8,
                    cast_shadow=False,
                    receive_shadow=False,
                )
            self._draw_collision_boxes()
            for k, (phi, y) in enumerate(self.robot.module_states(s.g, s.q)):
                self.ws_board.marker(f"m{k}", [phi, y], label_color(k), radius=0.02)
        free = self.free_foot()
        T_free = self.T_world_B if free == "B" else self.T_world_A
        face = self.robot.support(self.structure, T_free, float(self.tol.value))
        self.fixed_md.content = f"Fixed foot: **{self.fixed}** (orange). Free foot {free}: " + (
            f"on **{face}**, can attach" if face else "not on a beam face"
        )
        self_hits = self.robot.self_collisions(s.g, s.q)
        beam_hits = self.robot.structure_collisions(s.g, s.q, self.structure, self.T_world_A)
        hits = [f"{a}–{b}" for a, b in self_hits + beam_hits]
        self.collision_md.content = "Collisions: " + (", ".join(hits) if hits else "none")
        s.set_highlight({a for a, _ in self_hits + beam_hits} | {b for _, b in self_hits})

    def _draw_collision_boxes(self) -> None:
        scene = self.s.client.scene
        boxes = self.robot.collision_boxes(self.s.g, self.s.q) if self.show_boxes.value else []
        for old in getattr(self, "_box_nodes", []):
            old.remove()
        self._box_nodes = [
            scene.add_box(
                f"/robot/hyrecro_collision/{b.name}",
                color=(200, 40, 200),
                dimensions=b.size,
                position=b.center,
                wxyz=b.wxyz,
                opacity=0.25,
                cast_shadow=False,
                receive_shadow=False,
            )
            for b in boxes
        ]

    def close(self) -> None:
        pass
