"""Stewart panels (thesis 7.3.1, figs. 7.8-7.10; PaRoLa 4.10): the joint-space slice of the
singularity locus (two leg lengths free, the other four at their current values) with the
current point draggable, the constant-orientation workspace slice in (y, z) with the
poses in collision and the parallel singularities, the joint positions a_j, b_j editable as
a table, and the colliding links drawn in red. No maths here: every curve, mask and
collision comes from ``session.robot`` (:mod:`robots.stewart`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.lab.draw import COLLISION_RED
from app.lab.guard import set_value
from app.lab.panels.blocks import CURRENT_JOINTS_ENTRY, SING_COLORS, SOLUTIONS_ENTRY, robot_as
from kinematics import FieldError
from robots import Polygon, Stewart

if TYPE_CHECKING:
    import viser

    from app.lab.session import Session

INSIDE_COLOR = (150, 200, 150)
COLLIDING_COLOR = (235, 120, 120)
BOUNDARY_COLOR = (40, 60, 90)
#: (y, z) box of the workspace slice: the task box T of 7.3.1 widened.
Y_RANGE = (-0.6, 0.4)
Z_RANGE = (0.3, 1.1)


class StewartPanel:
    def __init__(self, session: Session) -> None:
        self.s = session
        self.robot = robot_as(session, Stewart)
        g = session.g
        names = list(self.robot.joint_names)
        gui = session.client.gui
        with session.tabs.add_tab("Slice"):
            gui.add_markdown(
                "Singularity locus cut by a plane of the joint space: two leg lengths vary, the "
                "other four stay at their current values (fig. 4.10c). The curves are traced "
                "from the real assembly modes. Drag the red point or click to run the FK there "
                "(fig. 4.10d)."
            )
            self.ax_u = gui.add_dropdown("Horizontal", names, initial_value=names[0])
            self.ax_v = gui.add_dropdown("Vertical", names, initial_value=names[1])
            self.slice_info = gui.add_markdown("")
        with session.tabs.add_tab("Workspace slice"):
            gui.add_markdown(
                "Constant-orientation workspace slice in (y, z) at the current x, α, β, γ "
                "(thesis 7.3.1): green within the leg limits and collision-free, red in "
                "collision, black the parallel singularities."
            )
            self.collisions_box = gui.add_checkbox("Forbid collisions", True)
            self.ws_info = gui.add_markdown("")
        with session.tabs.add_tab("Joints"):
            gui.add_markdown("Joint centres a_j (base frame) and b_j (platform frame), metres.")
            self.rows = []
            for j, (a, b) in enumerate(zip(g.a, g.b, strict=True)):
                ha = gui.add_vector3(f"a{j + 1}", a, step=0.005)
                hb = gui.add_vector3(f"b{j + 1}", b, step=0.005)
                self.rows.append((ha, hb))
            self.apply = gui.add_button("Apply joint positions")
            self.collision_md = gui.add_markdown("")
        lo, hi = g.rho_min, g.rho_max
        self.slice_board = session.board(
            "slice",
            xrange=(lo, hi),
            yrange=(lo, hi),
            title="Joint-space slice (fig. 4.10c)",
            xlabel=f"{names[0]} [m]",
            ylabel=f"{names[1]} [m]",
        )
        self.slice_board.key(
            [
                ("parallel singularity", SING_COLORS["parallel"], "line"),
                CURRENT_JOINTS_ENTRY,
            ]
        )
        self.ws_board = session.board(
            "workspace",
            xrange=Y_RANGE,
            yrange=Z_RANGE,
            title="Workspace slice (y, z), 7.3.1",
            xlabel="y [m]",
            ylabel="z [m]",
            equal=True,
        )
        self.ws_board.key(
            [
                ("free pose (legs within limits)", INSIDE_COLOR, "area"),
                ("pose in collision", COLLIDING_COLOR, "area"),
                ("leg-length limits", BOUNDARY_COLOR, "line"),
                ("parallel singularity", SING_COLORS["parallel"], "line"),
                SOLUTIONS_ENTRY,
            ]
        )
        self.slice_board.on_click(self._goto)
        self.slice_board.draggable("current", session.q[:2], self._goto)
        self.ax_u.on_update(lambda _e: self._on_axes())
        self.ax_v.on_update(lambda _e: self._on_axes())
        self.collisions_box.on_update(lambda _e: self._request_ws())
        self.apply.on_click(lambda _e: self._apply_table())
        self._red: dict[str, viser.MeshHandle] = {}
        self._slice_at: np.ndarray | None = None
        self._ws_at: np.ndarray | None = None
        # only for a shown board, at most every 0.4 s: the workspace slice (40 x 40 poses with
        # collisions, and its 60-sample singularity curves) costs ~20 ms; the joint-space
        # singularity slice ~240 ms (its seeds' complete FK ~170 ms, then the compiled
        # continuation; both without the GIL for most of it), 1.4-2.6 s when it was Python
        self.slice_worker = session.add_worker(
            self._compute_slice,
            lambda e: session.notify(f"Slice: {e}"),
            board=self.slice_board,
            min_interval_s=0.4,
        )
        self.ws_worker = session.add_worker(
            self._compute_ws,
            lambda e: session.notify(f"Workspace: {e}"),
            board=self.ws_board,
            min_interval_s=0.4,
        )
        self.slice_worker.request()
        self.ws_worker.request()
        session.on_change(self.update)

    # -- joint-space slice --------------------------------------------------------------

    @property
    def axes(self) -> list[int]:
        names = list(self.s.robot.joint_names)
        return [names.index(self.ax_u.value), names.index(self.ax_v.value)]

    def _on_axes(self) -> None:
        if self.ax_u.value == self.ax_v.value:
            self.s.notify("Choose two different legs for the slice plane.")
            return
        b = self.slice_board
        b.xlabel, b.ylabel = f"{self.ax_u.value} [m]", f"{self.ax_v.value} [m]"
        b.set_ranges(b.xrange, b.yrange)
        self.slice_worker.request()

    def _goto(self, uv: np.ndarray) -> None:
        q = self.s.q.copy()
        q[self.axes] = np.asarray(uv, dtype=float)
        self.s.mode = "FK"
        self.s.set_joints(q)

    def _compute_slice(self) -> None:
        s = self.s
        if self.ax_u.value == self.ax_v.value:
            return
        snap = s.solved  # one consistent state for the whole job
        assert snap is not None
        q, g = snap.q, snap.g
        at = s.robot.joints_dict(q)
        curves = s.robot.singularities(g, slice="joints", axes=[self.ax_u.value, self.ax_v.value], at=at)
        ax = self.axes
        fixed = ", ".join(f"{n} = {q[i]:.3f}" for i, n in enumerate(s.robot.joint_names) if i not in ax)
        with self.slice_worker.drawing():
            self.slice_board.curves(
                "sing", [c.joints[:, ax] for c in curves], SING_COLORS["parallel"], thickness=0.006
            )
            self.slice_info.content = f"{len(curves)} singular curve(s) with {fixed}"
        self._slice_at = q

    # -- workspace slice ----------------------------------------------------------------

    def _compute_ws(self) -> None:
        s, snap = self.s, self.s.solved  # one consistent state for the whole job
        assert snap is not None
        x, g = np.real(snap.pose(s.selected)), snap.g
        forbid = bool(self.collisions_box.value)
        w = self.robot.workspace_slice(
            g,
            x,
            axes=(1, 2),
            lo=(Y_RANGE[0], Z_RANGE[0]),
            hi=(Y_RANGE[1], Z_RANGE[1]),
            samples=40,
            collisions=forbid,
        )
        colliding = np.zeros_like(w.inside) if w.colliding is None else w.colliding
        at = s.robot.pose_dict(x)
        curves = s.robot.singularities(
            g,
            slice="pose",
            axes=["y", "z"],
            at=at,
            lo=[Y_RANGE[0], Z_RANGE[0]],
            hi=[Y_RANGE[1], Z_RANGE[1]],
            samples=60,
        )
        b = self.ws_board
        with self.ws_worker.drawing():  # ends the job if the tab closed while it was computed
            b.cells("inside", w.u, w.v, w.inside, INSIDE_COLOR, size=0.024)
            b.cells("colliding", w.u, w.v, colliding, COLLIDING_COLOR, size=0.024)
            b.curves("limits", w.boundary, BOUNDARY_COLOR, thickness=0.004)
            b.curves("sing", [c.pose[:, 1:3] for c in curves], SING_COLORS["parallel"], thickness=0.005)
            self.ws_info.content = (
                f"x = {x[0]:+.3f}, α = {x[3]:+.3f}, β = {x[4]:+.3f}, γ = {x[5]:+.3f}: "
                f"{int(w.inside.sum())} free, {int(colliding.sum())} colliding grid poses"
            )
        self._ws_at = x

    # -- joint table --------------------------------------------------------------------

    def _apply_table(self) -> None:
        s = self.s
        rows = [[*ha.value, *hb.value] for ha, hb in self.rows]
        try:
            g = self.robot.geometry_from_table(s.g, rows)
        except FieldError as exc:
            s.notify(f"Invalid joint positions: {exc}")
            return
        s.set_geometry(g)

    def _sync_table(self) -> None:
        g = self.s.g
        for (ha, hb), a, b in zip(self.rows, g.a, g.b, strict=True):
            if tuple(ha.value) != tuple(a):
                set_value(ha, a)
            if tuple(hb.value) != tuple(b):
                set_value(hb, b)

    # -- every redraw -------------------------------------------------------------------

    def update(self, changed: set[str]) -> None:
        s = self.s
        if "geometry" in changed:
            self._sync_table()
            lo, hi = s.g.rho_min, s.g.rho_max
            self.slice_board.set_ranges((lo, hi), (lo, hi))
            self.slice_worker.request()
            self.ws_worker.request()
        else:
            if self._slice_at is None or np.max(np.abs(np.delete(s.q - self._slice_at, self.axes))) > 1e-3:
                self.slice_worker.request()
            x = np.real(s.x)
            if self._ws_at is None or np.max(np.abs(x[[0, 3, 4, 5]] - self._ws_at[[0, 3, 4, 5]])) > 0.01:
                self.ws_worker.request()
        uv = s.q[self.axes]
        self.slice_board.marker("current", uv, (230, 30, 30), radius=0.02)
        self.slice_board.move_draggable("current", uv)
        self.ws_board.solution_markers(s, lambda x: x[1:3])
        self._show_collisions()

    def _request_ws(self) -> None:
        self.ws_worker.request()

    def _show_collisions(self) -> None:
        s = self.s
        x = np.real(s.x)
        real = s.fk is not None and bool(s.fk.real[s.order[s.selected]])
        pairs = self.robot.colliding_links(s.g, x) if real else []
        hits = {a for a, _ in pairs} | {b for _, b in pairs}
        self.collision_md.content = "Collisions: " + (
            ", ".join(f"{a}–{b}" for a, b in pairs) if pairs else "none"
        )
        prims = s.prims  # the drawn robot's (this runs after each redraw)
        s.set_highlight(hits)
        # The drawing recolours links (segments); the two discs get a red overlay instead.
        for poly in (p for p in prims if isinstance(p, Polygon)):
            path = f"/panels/stewart/collision/{poly.name}"
            if poly.name in hits:
                v = np.asarray(poly.points, dtype=np.float32)
                f = np.array([[0, i, i + 1] for i in range(1, len(v) - 1)], dtype=np.uint32)
                self._red[poly.name] = s.client.scene.add_mesh_simple(
                    path,
                    v + np.array([0, 0, 0.002], dtype=np.float32),
                    f,
                    color=COLLISION_RED,
                    side="double",
                    opacity=0.9,
                )
            elif poly.name in self._red:
                self._red.pop(poly.name).remove()

    def close(self) -> None:
        self.slice_worker.close()
        self.ws_worker.close()
