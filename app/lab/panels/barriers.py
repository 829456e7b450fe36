"""Interior barriers of the workspace (thesis ch. 7) for the Stewart platform, the 3RRR and
the HyReCRo: a barrier job on the shared job manager, the workspace coloured by the number of
self-motion manifolds per node (HyReCRo: of IK branches with a non-empty R_f), interior
barriers with red vectors towards their forbidden side and boundaries in black (figs.
7.9-7.17); a click on a node shows its manifolds in a joint-space projection, and the robot
can be posed at a point of each.

With "Drag from this node" on, a further click moves the task point from the picked node
towards the click on the chosen manifold; the robot stops where that manifold vanishes, at
a barrier crossed in its forbidden direction or at the boundary (fig. 7.18).

No maths here: the request is :func:`app.barriers.lab_body`, the job
:class:`app.barriers.BarrierPlan`, the manifolds of a node :func:`app.barriers.node_detail`,
the drag :func:`app.barriers.drag_path`.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app import barriers as B
from app.lab.panels._workspace_view import jobs_for, watch

if TYPE_CHECKING:
    from app.lab.session import Session

TAB = "Barriers"
#: shown on the empty board until a run has drawn it
HINT = ("No barriers computed yet:", "press Run in the Barriers tab")
#: colours of N(g) = 1, 2, ... (light to dark blue) and of the manifolds of a node
SHADES = np.array([(205, 220, 250), (160, 190, 240), (120, 160, 230), (90, 130, 220), (60, 100, 200)])
MANIFOLD_COLORS = np.array(
    [
        (220, 60, 40),
        (40, 120, 200),
        (30, 150, 60),
        (200, 140, 20),
        (140, 60, 180),
        (20, 160, 160),
        (120, 120, 120),
        (230, 90, 160),
    ]
)


class BarriersPanel:
    @staticmethod
    def applies(robot: Any) -> bool:
        return robot.kind in B.barrier_kinds()

    def __init__(self, session: Session) -> None:
        self.s = session
        self.kind = session.robot.kind
        self._closed = False
        self._job: str | None = None
        self.plan: B.BarrierPlan | None = None
        self.outcome: B.BarrierOutcome | None = None
        self.detail: B.NodeDetail | None = None
        #: the task point the last drag went towards (the board click)
        self.drag_target: np.ndarray | None = None
        gui = session.client.gui
        with session.tabs.add_tab(TAB):
            gui.add_markdown(
                "Interior barriers (thesis ch. 7): the robot cannot cross a barrier towards its "
                "red side (a self-motion manifold vanishes there). Click a node for its manifolds."
            )
            self.nodes = gui.add_slider("Nodes per axis", 8, 200, 1, 32)
            self.collisions = gui.add_checkbox("Forbid collisions", self.kind == "hyrecro")
            self.run = gui.add_button("Run", icon=viser.Icon.PLAYER_PLAY)
            self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.info = gui.add_markdown("")
            self.manifold = gui.add_dropdown("Pose on manifold", ("-",), visible=False)
            self.drag = gui.add_checkbox("Drag from this node", False, visible=False)
            self.drag_info = gui.add_markdown("")
        d = B.LAB_DEFAULTS[self.kind]
        axes = ("y", "z") if self.kind == "stewart" else ("x", "y") if self.kind == "3rrr" else ("px", "py")
        unit = session.robot.length_unit
        self.board = session.board(
            "barriers",
            xrange=(d["min"][0], d["max"][0]),
            yrange=(d["min"][1], d["max"][1]),
            title="Barriers",
            xlabel=f"{axes[0]} [{unit}]",
            ylabel=f"{axes[1]} [{unit}]",
        )
        self.board.note(HINT)
        self.board.on_click(self._pick)
        self.run.on_click(lambda _e: self._start())
        self.cancel.on_click(lambda _e: self._cancel())
        self.manifold.on_update(lambda _e: self._pose())

    # -- job --------------------------------------------------------------------------

    def _start(self) -> None:
        try:
            self.plan = B.plan_barriers(
                self.kind, B.lab_body(self.kind, int(self.nodes.value), self.collisions.value)
            )
        except ValueError as exc:
            self.info.content = f"**{exc}**"
            return
        self.run.disabled = True
        self.cancel.visible = self.progress.visible = True
        if self.outcome is None:
            self.board.note(("Computing the barriers…",))
        threading.Thread(target=self._run, args=(self.plan,), name="barriers-job", daemon=True).start()

    def _run(self, plan: B.BarrierPlan) -> None:
        manager = jobs_for(self.s)
        try:
            self._job = manager.submit(plan)
            (state,) = watch(manager, [self._job], self.progress, lambda: self._closed)
            if self._closed:
                return
            if state["status"] in ("done", "cancelled") and state.get("result") is not None:
                outcome, _ = manager.result(self._job)
                self._draw(plan, outcome)
                self.outcome = outcome  # published once drawn
            else:
                self.info.content = f"**{state['status']}**: {state.get('error', '')}"
                if self.outcome is None:
                    self.board.note(HINT)
        finally:
            self.run.disabled = False
            self.cancel.visible = self.progress.visible = False

    def _cancel(self) -> None:
        if self._job is not None:
            jobs_for(self.s).cancel(self._job)

    # -- drawing ----------------------------------------------------------------------

    def _draw(self, plan: B.BarrierPlan, outcome: B.BarrierOutcome) -> None:
        r = outcome.result
        g = plan.grid
        xs, ys = g.axis(0), g.axis(1)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        inside = r.counts > 0
        shade = SHADES[np.clip(r.counts[inside], 1, len(SHADES)) - 1]
        step = float(min(g.step))
        b = self.board
        b.note(())
        b.points(
            "nodes", np.stack([X[inside], Y[inside]], axis=-1), shade, size=0.9 / max(g.counts), below=True
        )
        b.points("boundary", r.boundary.point, (0, 0, 0), size=0.006)
        b.points("interior", r.interior.point, (20, 40, 220), size=0.008)
        b.curves("forbidden", B.forbidden_arrows(r, 0.9 * step), (220, 30, 30), thickness=0.003)
        top = int(r.counts.max())
        self.info.content = (
            f"{int(inside.sum())} workspace nodes, N(g) up to {top}; {len(r.interior.point)} interior and "
            f"{len(r.boundary.point)} boundary points; {outcome.seconds:.1f} s ({outcome.stopped})"
        )

    def _pick(self, uv: np.ndarray) -> None:
        if self.plan is None or self.kind == "hyrecro":
            return
        if self.drag.value and self.detail is not None and self.detail.count:
            self._drag(np.asarray(uv, dtype=float))
            return
        self.detail = B.node_detail(self.plan, np.asarray(uv, dtype=float))
        d = self.detail
        names = tuple(f"manifold {k}" for k in range(d.count)) or ("-",)
        self.manifold.options = names
        self.manifold.visible = self.drag.visible = d.count > 0
        self.board.points("picked", np.asarray(uv, dtype=float)[None], (230, 120, 0), size=0.02)
        self._projection(d)
        if d.count:
            self._pose()

    def _drag(self, target: np.ndarray) -> None:
        """Move the task point from the picked node on the chosen manifold towards the click
        (fig. 7.18): the path in green, a magenta dot where the manifold vanishes."""
        d, plan = self.detail, self.plan
        if d is None or plan is None or self.manifold.value == "-":
            return
        k = int(str(self.manifold.value).split()[-1])
        self.drag_target = target
        res = B.drag_path(plan, d.t, k, target)
        p = res.path
        self.board.curves("drag-path", [p.points], (0, 130, 40), thickness=0.007)
        stop = p.stop[None] if p.blocked else np.zeros((0, 2))
        self.board.points("drag-stop", stop, (200, 0, 200), size=0.03)
        if p.blocked:
            where = ", ".join(f"{v:.3f}" for v in p.stop)
            self.drag_info.content = (
                f"**Blocked** at ({where}) (magenta): the manifold followed (numbered "
                f"{p.labels[-1]} at the last node reached) vanishes there (a barrier crossed in "
                f"its forbidden direction); {len(p.points) - 1} steps done."
            )
        else:
            self.drag_info.content = (
                f"Reached the target in {len(p.points) - 1} steps on manifold {p.labels[-1]}."
            )
        self.s.set_joints(res.joints)

    def _projection(self, d: B.NodeDetail) -> None:
        lim = (-np.pi, np.pi) if self.kind == "3rrr" else (0.55, 1.0)
        names = self.s.robot.joint_names
        jb = self.s.board(
            "barrier-manifolds",
            xrange=lim,
            yrange=lim,
            title="Manifolds at node",
            xlabel=names[0],
            ylabel=names[1],
        )
        jb.points("samples", d.joints[:, :2], MANIFOLD_COLORS[d.labels % len(MANIFOLD_COLORS)], size=0.01)

    def _pose(self) -> None:
        d = self.detail
        if d is None or not d.count or self.manifold.value == "-":
            return
        k = int(str(self.manifold.value).split()[-1])
        self.s.set_joints(d.representatives[k])

    def update(self, changed: set[str]) -> None:
        return None

    def close(self) -> None:
        self._closed = True
        self._cancel()
