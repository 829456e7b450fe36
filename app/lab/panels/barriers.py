"""Interior barriers of the workspace (thesis ch. 7) for the Stewart platform, the 3RRR and
the HyReCRo: a barrier job on the shared job manager, the workspace coloured by the number of
self-motion manifolds per node (HyReCRo: of IK branches with a non-empty R_f), interior
barriers with red vectors towards their forbidden side and boundaries in black (figs.
7.9-7.17); a click on a node shows its manifolds in a joint-space projection, and the robot
can be posed at a point of each.

With "Drag from this node" on, a further click moves the task point from the picked node
towards the click on the chosen manifold; the robot stops where that manifold vanishes, at
a barrier crossed in its forbidden direction or at the boundary (fig. 7.18).

The HyReCRo has branches of its IK instead of manifolds (7.4.1): a click on a node lists the
branches whose R_f is not empty there and poses the robot at a point of R_f of the chosen
one; the drag moves foot B on that branch and stops at the last node of its workspace (the
magenta dot is the first node beyond), as fig. 7.18 shows, and says why the node beyond is
out of reach (the legs would collide, or the joint limits).

No maths here: the request is :func:`app.barriers.lab_body`, the job
:class:`app.barriers.BarrierPlan`, the manifolds of a node :func:`app.barriers.node_detail`,
the drag :func:`app.barriers.drag_path`; the HyReCRo's :func:`app.barriers.branch_pose` and
:func:`app.barriers.branch_drag`. Background writes (the job's progress and result) go
through the tab's :class:`app.lab.guard.TabAlive`.
"""

from __future__ import annotations

import threading
from contextlib import suppress
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from app import barriers as B
from app.lab.guard import TabClosed
from app.lab.panels._workspace_view import jobs_for, watch
from app.lab.panels.hyrecro import branch_name
from kinematics.barriers.hyrecro import NoPosture
from robots import geometry_to_dict

if TYPE_CHECKING:
    from app.lab.session import Session

TAB = "Barriers"
#: shown on the empty board until a run has drawn it
HINT = ("No barriers computed yet:", "press Run in the Barriers tab")
#: colours of N(g) = 1, 2, ... (light to dark blue) and of the manifolds of a node
SHADES = np.array([(205, 220, 250), (160, 190, 240), (120, 160, 230), (90, 130, 220), (60, 100, 200)])
#: HyReCRo nodes in WS of sigma_2 = -1 only, +1 only, both (fig. 7.17: red and blue)
BRANCH_SHADES = np.array([(245, 185, 180), (175, 200, 245), (210, 185, 235)])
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
        self._job: str | None = None
        self._thread: threading.Thread | None = None
        self.plan: B.BarrierPlan | None = None
        self.outcome: B.BarrierOutcome | None = None
        self.outcome_plan: B.BarrierPlan | None = None  #: the plan of ``outcome``
        self.detail: B.NodeDetail | None = None
        #: the task point the last drag went towards (the board click)
        self.drag_target: np.ndarray | None = None
        #: HyReCRo: the node picked, its branches by dropdown name, the last walk
        self.picked: np.ndarray | None = None
        self.branch_of: dict[str, int] = {}
        self.walk: B.BranchWalk | None = None
        hy = self.kind == "hyrecro"
        gui = session.client.gui
        with session.tabs.add_tab(TAB):
            gui.add_markdown(
                "Interior barriers (thesis 7.4): foot B cannot leave the workspace of its IK "
                "branch (an empty R_f) without changing branch. Click a node for its branches."
                if hy
                else "Interior barriers (thesis ch. 7): the robot cannot cross a barrier towards its "
                "red side (a self-motion manifold vanishes there). Click a node for its manifolds."
            )
            self.nodes = gui.add_slider("Nodes per axis", 8, 200, 1, 32)
            self.collisions = gui.add_checkbox("Forbid collisions", self.kind == "hyrecro")
            self.run = gui.add_button("Run", icon=viser.Icon.PLAYER_PLAY)
            self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.info = gui.add_markdown("")
            self.manifold = gui.add_dropdown(
                "Pose on branch" if hy else "Pose on manifold", ("-",), visible=False
            )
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
                self.kind,
                B.lab_body(
                    self.kind, int(self.nodes.value), self.collisions.value, geometry_to_dict(self.s.g)
                ),
            )
        except ValueError as exc:
            self.info.content = f"**{exc}**"
            return
        self.run.disabled = True
        self.cancel.visible = self.progress.visible = True
        if self.outcome is None:
            self.board.note(("Computing the barriers…",))
        self._thread = threading.Thread(target=self._run, args=(self.plan,), name="barriers-job", daemon=True)
        self._thread.start()

    def _run(self, plan: B.BarrierPlan) -> None:
        manager = jobs_for(self.s)
        alive = self.s.alive
        try:
            self._job = manager.submit(plan)
            (state,) = watch(manager, [self._job], self.progress, alive)
            with alive.drawing():
                if state["status"] in ("done", "cancelled") and state.get("result") is not None:
                    outcome, _ = manager.result(self._job)
                    self._draw(plan, outcome)
                    self.outcome, self.outcome_plan = outcome, plan  # published once drawn
                else:
                    self.info.content = f"**{state['status']}**: {state.get('error', '')}"
                    if self.outcome is None:
                        self.board.note(HINT)
        except TabClosed:  # the tab has gone (maybe before close() saw the job): cancel it
            self._cancel()
        finally:
            with suppress(TabClosed), alive.drawing():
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
        two = False
        if isinstance(r, B.BranchBarrierResult) and r.masks.shape[-1] == 2:
            two = True  # fig. 7.17's colours: sigma_2 = -1 red, +1 blue (both: violet)
            m = r.masks[inside]
            shade = BRANCH_SHADES[m[:, 0].astype(int) + 2 * m[:, 1].astype(int) - 1]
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
        key = "red: σ2 = −1 only, blue: σ2 = +1 only, violet: both (fig. 7.17); " if two else ""
        self.info.content = (
            f"{int(inside.sum())} workspace nodes, N(g) up to {top}; {key}{len(r.interior.point)} interior "
            f"and {len(r.boundary.point)} boundary points; {outcome.seconds:.1f} s ({outcome.stopped})"
        )

    def _pick(self, uv: np.ndarray) -> None:
        if self.plan is None:
            return
        if self.kind == "hyrecro":
            self._pick_branch(np.asarray(uv, dtype=float))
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

    # -- HyReCRo: IK branches instead of manifolds (7.4.1) ------------------------------

    def _pick_branch(self, uv: np.ndarray) -> None:
        """A click on the HyReCRo's board: the target of a drag from the picked node, or a
        new node whose branches are listed (and the robot posed on the first)."""
        plan, outcome = self.outcome_plan, self.outcome
        if plan is None or outcome is None or not isinstance(outcome.result, B.BranchBarrierResult):
            return
        if self.drag.value and self.picked is not None and self.manifold.value in self.branch_of:
            self._drag_branch(plan, outcome.result, uv)
            return
        r = outcome.result
        idx = B.nearest_node(plan, uv)
        node = plan.grid.node(idx)
        self.picked = node
        on = [int(k) for k in np.flatnonzero(r.masks[idx])]
        self.branch_of = {branch_name((int(r.sigma[k][0]), int(r.sigma[k][1]))): k for k in on}
        self.manifold.options = tuple(self.branch_of) or ("-",)
        self.manifold.visible = self.drag.visible = bool(on)
        self.board.points("picked", node[None], (230, 120, 0), size=0.02)
        where = ", ".join(f"{v:.1f}" for v in node)
        self.drag_info.content = (
            f"Node ({where}): R_f is not empty for {', '.join(self.branch_of)}."
            if on
            else f"Node ({where}): R_f is empty for every branch (outside the workspace)."
        )
        if on:
            self._pose()

    def _pose_branch(self) -> None:
        plan, outcome = self.outcome_plan, self.outcome
        k = self.branch_of.get(str(self.manifold.value))
        if plan is None or outcome is None or self.picked is None or k is None:
            return
        try:
            posture = B.branch_pose(plan, outcome.result, self.picked, k)
        except NoPosture as exc:
            self.drag_info.content = f"**{exc}**"
            return
        self.s.set_joints(posture.joints)

    def _drag_branch(self, plan: B.BarrierPlan, r: B.BranchBarrierResult, target: np.ndarray) -> None:
        """Move foot B from the picked node on the chosen branch towards the click (fig.
        7.18): the path in green, a magenta dot on the first node out of the branch's
        workspace, the robot posed at the last node reached."""
        assert self.picked is not None
        k = self.branch_of[str(self.manifold.value)]
        self.drag_target = target
        try:
            w = B.branch_drag(plan, r, self.picked, k, target)
        except ValueError as exc:  # NoPosture on the whole path: say so
            self.drag_info.content = f"**{exc}**"
            return
        self.walk = w
        self.board.curves("drag-path", [w.points], (0, 130, 40), thickness=0.007)
        self.board.points(
            "drag-stop", w.blocked_point[None] if w.blocked else np.zeros((0, 2)), (200, 0, 200), size=0.03
        )
        self.drag_info.content = walk_text(w, str(self.manifold.value), self.s.robot.length_unit)
        self.s.set_joints(w.posture.joints)

    def _pose(self) -> None:
        if self.kind == "hyrecro":
            self._pose_branch()
            return
        d = self.detail
        if d is None or not d.count or self.manifold.value == "-":
            return
        k = int(str(self.manifold.value).split()[-1])
        self.s.set_joints(d.representatives[k])

    def update(self, changed: set[str]) -> None:
        return None

    def close(self) -> None:
        self._cancel()


def walk_text(w: B.BranchWalk, branch: str, unit: str) -> str:
    """What a HyReCRo drag did, in words (the numbers are the walk's)."""
    p = w.posture
    last = ", ".join(f"{v:.1f}" for v in w.points[-1])
    pose = (
        f"Posed at the last node reached, ({last}), with {p.clearance:.2f} {unit} between "
        f"{p.pair[0]} and {p.pair[1]} (the widest clearance of the postures found there)."
    )
    if not w.blocked:
        return f"Reached the target in {len(w.points) - 1} steps on {branch}. {pose}"
    at = ", ".join(f"{v:.1f}" for v in w.blocked_point)
    b = w.beyond
    assert b is not None
    if b.legs_collide:
        why = (
            f"within the joint limits {b.within_limits} postures exist there, and all of them make "
            f"the legs collide (mostly {b.pair[0]} with {b.pair[1]}): the boundary comes from the "
            "legs' interference (fig. 7.18b)"
        )
    elif b.within_limits == 0:
        why = "no posture there is within the joint limits"
    else:
        why = (
            f"{b.within_limits - b.colliding} free postures were found there now: the run's draws "
            "missed them (R_f is small there)"
        )
    gave_up = f" ({w.given_up} nodes before it gave no posture again)" if w.given_up else ""
    return (
        f"**Blocked** after {len(w.points) - 1} steps on {branch}: R_f of {branch} is empty at "
        f"({at}) (magenta){gave_up}; {why}. {pose}"
    )
