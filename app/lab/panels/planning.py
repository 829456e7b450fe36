"""The Planning tab (thesis 4.4.6, figs. 4.12-4.13; nonsingular mode changes, 3.2, 3.4.2) for
every robot that declares planning (:class:`robots.PlanningRobot`).

A board shows the joint plane (a 2-joint robot) or a slice of the joint space (one joint
fixed at the start's value) with the region where the robot cannot be assembled, the
parallel singularities, and the two planned paths: the naive straight line (green where the
robot can follow it, red where it is broken) and the A* path (blue). The same paths are drawn
in the task space over the robot (the end effector's trace). Click the board, or drag the
start and goal points, to move them; both can also be clicked or dragged in the task plane
(the IK; on a slice, the orientation that keeps the slice's joint value). Play animates the
robot along either path: on the naive one it breaks (red) where it cannot be assembled.
Robots with cusps offer the nonsingular mode change: the goal
is another assembly mode at the start's joints, the path winds around the cusp (marked).
No maths here: every path and map comes from ``session.robot``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from contextlib import suppress
from typing import TYPE_CHECKING

import numpy as np
import viser

from app.lab.guard import TabClosed, set_progress
from app.lab.panels.blocks import CUSP_COLOR, SING_COLORS, Worker
from kinematics.planning import arc_length_samples
from robots import EndpointSpec, PlanningRobot, PlanResult
from robots._planning import CuspRobot

if TYPE_CHECKING:
    from app.lab.session import Session

FORBIDDEN = (250, 205, 205)
NAIVE_OK = (40, 160, 60)
BROKEN = (225, 30, 30)
ASTAR = (40, 90, 220)
START = (20, 140, 60)
GOAL = (150, 40, 170)
#: cells per axis of the drawn forbidden region (the planner's lattice may be finer)
DRAWN_CELLS = 96
#: playback: every path plays in PLAY_SECONDS at PLAY_FPS frames per second
PLAY_SECONDS = 8.0
PLAY_FPS = 30.0


class PlanningPanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return isinstance(robot, PlanningRobot)

    def __init__(self, session: Session) -> None:
        self.s = session
        robot = session.robot
        assert isinstance(robot, PlanningRobot)
        self.robot = robot
        n = len(robot.joint_names)
        self.fixed: int | None = None if n == 2 else 0
        self.start = session.q.copy()
        self.start_mode = int(session.order[session.selected])
        self.goal = self._default_goal()
        self.goal_mode: int | None = None
        #: the goal is the default guess, still to be moved where A* joins it to the start
        #: (:meth:`PlanningRobot.joinable_goal`, in the worker: it needs the lattice)
        self._join_goal = True
        self.naive: PlanResult | None = None
        self.astar: PlanResult | None = None
        self._lock = threading.Lock()
        free = self.free
        specs = robot.joint_specs(session.g)
        self.board = session.board(
            "planning",
            xrange=(specs[free[0]].min, specs[free[0]].max),
            yrange=(specs[free[1]].min, specs[free[1]].max),
            title="Path planning (fig. 4.13)",
            xlabel=f"{specs[free[0]].name} [{specs[free[0]].unit}]",
            ylabel=f"{specs[free[1]].name} [{specs[free[1]].unit}]",
        )
        key = [
            ("cannot be assembled", FORBIDDEN, "area"),
            ("parallel singularity", SING_COLORS["parallel"], "line"),
            ("naive path", NAIVE_OK, "line"),
            ("naive, robot broken", BROKEN, "line"),
            ("A* path", ASTAR, "line"),
            ("start / goal (drag)", START, "dot"),
        ]
        if isinstance(robot, CuspRobot):
            key.append(("encircled cusp", CUSP_COLOR, "dot"))
        self.board.key(key)
        self.board.on_click(self._on_click)
        self.board.draggable("start", self.start[free], lambda uv: self._moved("start", uv))
        self.board.draggable("goal", self.goal[free], lambda uv: self._moved("goal", uv))
        gui = session.client.gui
        with session.tabs.add_tab("Planning"):
            gui.add_markdown(
                "Naive: the straight line between the preimages in the joint space (fig. 4.13, "
                "left). A*: a search of the joint lattice that never enters the pink region and "
                "never crosses a parallel singularity (right). Click the plot or drag the points."
            )
            self.click_sets = gui.add_dropdown("Click sets", ["goal", "start"], initial_value="goal")
            self.here = gui.add_button("Start = current robot")
            if self.fixed is not None:
                names = list(robot.joint_names)
                self.fixed_dropdown = gui.add_dropdown("Slice: fixed joint", names, initial_value=names[0])
                self.fixed_dropdown.on_update(lambda _e: self._on_fixed())
            self.mode_change = None
            if isinstance(robot, CuspRobot):
                self.mode_change = gui.add_checkbox("Nonsingular mode change (around a cusp)", False)
                self.mode_change.on_update(lambda _e: self._on_mode_change())
            self.clearance = gui.add_number("Clearance |det J|", 0.02, min=0.0, max=2.0, step=0.005)
            self.result = gui.add_markdown("")
            self.play_astar = gui.add_button("Play A* path", icon=viser.Icon.PLAYER_PLAY)
            self.play_naive = gui.add_button("Play naive path", icon=viser.Icon.PLAYER_PLAY)
            self.stop = gui.add_button("Stop", icon=viser.Icon.PLAYER_STOP, visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
        self.here.on_click(lambda _e: self._start_here())
        self.clearance.on_update(lambda _e: self.worker.request())
        self.play_astar.on_click(lambda _e: self._play("astar"))
        self.play_naive.on_click(lambda _e: self._play("naive"))
        self._stop = threading.Event()
        self.stop.on_click(lambda _e: self._stop.set())
        self._player: threading.Thread | None = None
        self.play_fps = 0.0  #: frames per second of the last playback (measured)
        self._handles: dict[str, viser.TransformControlsHandle] = {}
        self._task_plane: viser.BoxHandle | None = None
        self._traces: dict[str, viser.LineSegmentsHandle] = {}
        if tuple(robot.ee_dofs[0])[:2] == (True, True):  # the 5R, 3RPR, 3RRR and the Delta
            self._add_task_picking()
        # plans while its board is shown (a tab that never opens the Planning view plans nothing)
        self.worker: Worker = session.add_worker(
            self._plan, lambda e: session.notify(f"Planning: {e}"), board=self.board
        )
        self.worker.request()
        session.on_change(self.update)

    # -- state --------------------------------------------------------------------------

    @property
    def free(self) -> list[int]:
        return [j for j in range(len(self.robot.joint_names)) if j != self.fixed]

    @property
    def plan_fixed(self) -> int | None:
        """The joint the plan holds: the board's slice joint, unless a pick in space put the
        goal off the slice (the Delta, whose end effector has no orientation to turn to stay
        on it); then A* searches the whole 3-joint lattice and the board shows the path's
        projection on the slice's free joints."""
        f = self.fixed
        if f is None or abs(float(self.goal[f] - self.start[f])) <= 1e-9:
            return f
        return None

    def _default_goal(self) -> np.ndarray:
        """The start moved diagonally along the free joints (by 30 %, else 10 % or 5 % of
        their ranges), in the first direction where the robot can be assembled: a guess,
        which the first plan moves to the nearest goal A* joins to the start."""
        lo, hi = self.robot.joint_limits(self.s.g)
        free = self.free
        goal = self.start.copy()
        for du, dv in (
            (0.3, -0.3),
            (-0.3, 0.3),
            (0.3, 0.3),
            (-0.3, -0.3),
            (0.1, -0.1),
            (-0.1, 0.1),
            (0.05, 0.05),
        ):
            goal = self.start.copy()
            goal[free] = np.clip(self.start[free] + np.array([du, dv]) * (hi - lo)[free], lo[free], hi[free])
            if self.robot.fk(self.s.g, goal).real.any():
                break
        return goal

    def _moved(self, which: str, uv: np.ndarray) -> None:
        q = (self.start if which == "start" else self.goal).copy()
        lo, hi = self.robot.joint_limits(self.s.g)
        q[self.free] = np.clip(np.asarray(uv, dtype=float), lo[self.free], hi[self.free])
        if self.fixed is not None:
            q[self.fixed] = self.start[self.fixed]
        if which == "start":
            self.start = q
            fk = self.robot.fk(self.s.g, q)
            real = np.flatnonzero(fk.real)
            if real.size and not fk.real[self.start_mode]:
                self.start_mode = int(real[0])
        else:
            with self._lock:
                self.goal = q
                self._join_goal = False
        self.worker.request()

    def _on_click(self, uv: np.ndarray) -> None:
        self._moved(str(self.click_sets.value), uv)

    def _start_here(self) -> None:
        s = self.s
        self.start = s.q.copy()
        self.start_mode = int(s.order[s.selected])
        if self.fixed is not None:
            self.goal[self.fixed] = self.start[self.fixed]
        self.worker.request()

    def _on_fixed(self) -> None:
        self.fixed = list(self.robot.joint_names).index(self.fixed_dropdown.value)
        self.goal[self.fixed] = self.start[self.fixed]
        specs = self.robot.joint_specs(self.s.g)
        free = self.free
        self.board.set_ranges(
            (specs[free[0]].min, specs[free[0]].max), (specs[free[1]].min, specs[free[1]].max)
        )
        self.worker.request()

    def _on_mode_change(self) -> None:
        """Nonsingular mode change: the goal is the start's joints in the next real assembly
        mode whose det J has the start's sign."""
        if self.mode_change is not None and self.mode_change.value:
            self.goal = self.start.copy()
            self.goal_mode = self._other_mode()
        else:
            self.goal_mode = None
            self.goal = self._default_goal()
            self._join_goal = True
        self.worker.request()

    def _other_mode(self) -> int | None:
        s = self.s
        fk = self.robot.fk(s.g, self.start)
        pose = np.real(fk.pose)
        det = self.robot.parallel_det(s.g, np.broadcast_to(self.start, (fk.count, len(self.start))), pose)
        same = [
            i
            for i in range(fk.count)
            if fk.real[i] and i != self.start_mode and np.sign(det[i]) == np.sign(det[self.start_mode])
        ]
        return same[0] if same else None

    def _add_task_picking(self) -> None:
        """The task plane: a click on it sets the endpoint the "Click sets" dropdown names,
        and a gizmo on each endpoint's end effector drags it (joints from the robot's IK,
        keeping the endpoint's working mode)."""
        s = self.s
        # the plane covers the robot's framed drawing (the boards sit beside it)
        lo, hi = (np.asarray(v, dtype=float) for v in s._robot_box)
        c, span = 0.5 * (lo + hi), 1.05 * (hi - lo)
        frame = self.robot.ee_frame(s.g, self._pose("start"))
        assert frame is not None
        thick = 1e-3 * s.extent
        plane = s.client.scene.add_box(
            "/planning/task_plane",
            color=(235, 238, 245),
            dimensions=(float(span[0]), float(span[1]), thick),
            position=(float(c[0]), float(c[1]), float(frame[0][2]) - 2 * thick),
            opacity=0.35,
            cast_shadow=False,
            receive_shadow=False,
        )
        plane.on_click(self._on_task_click)
        plane.visible = self.board.visible
        self._task_plane = plane
        self.click_sets.on_update(lambda _e: self._place_task_plane())
        # the plane and the gizmos are there in the Planning view only
        self.board.on_show(lambda: self._show_task_picking(True))
        self.board.on_hide(lambda: self._show_task_picking(False))
        axes = self.robot.ee_dofs[0]
        for which in ("start", "goal"):
            h = s.client.scene.add_transform_controls(
                f"/planning/{which}_handle",
                scale=0.3 * s.extent,
                active_axes=axes,
                disable_rotations=True,
                depth_test=False,
            )
            h.visible = self.board.visible
            self._handles[which] = h
            h.on_update(self._on_handle(which))

    def _place_task_plane(self) -> None:
        """The pick plane through the end effector of the endpoint "Click sets" names (at its
        height: a robot translating in space, the Delta, is picked at that z)."""
        if self._task_plane is None:
            return
        frame = self.robot.ee_frame(self.s.g, self._pose(str(self.click_sets.value)))
        if frame is not None:
            x, y, _ = self._task_plane.position
            thick = 1e-3 * self.s.extent
            self._task_plane.position = (float(x), float(y), float(frame[0][2]) - 2 * thick)

    def _show_task_picking(self, shown: bool) -> None:
        if self._task_plane is not None:
            self._task_plane.visible = shown
        for h in self._handles.values():
            h.visible = shown

    def _on_handle(self, which: str) -> Callable[[object], None]:
        def moved(_e: object) -> None:
            self._task_moved(which, np.array(self._handles[which].position))

        return moved

    def _pose(self, which: str) -> np.ndarray:
        """The pose of the start or the goal (its assembly mode, else its first real one)."""
        q = self.start if which == "start" else self.goal
        mode = self.start_mode if which == "start" else self.goal_mode
        fk = self.robot.fk(self.s.g, q)
        if mode is None or mode >= fk.count or not fk.real[mode]:
            if which == "goal" and self.start_mode < fk.count and fk.real[self.start_mode]:
                mode = self.start_mode
            else:
                real = np.flatnonzero(fk.real)
                mode = int(real[0]) if real.size else 0
        return np.real(fk.pose[mode]).astype(float)

    def _on_task_click(self, event: viser.SceneNodePointerEvent) -> None:
        which = str(self.click_sets.value)
        point = self.robot.task_plane_point(
            self.s.g, np.array(event.ray_origin), np.array(event.ray_direction), self._pose(which)
        )
        if point is not None:
            self._task_moved(which, point)

    def _task_moved(self, which: str, point: np.ndarray) -> None:
        """Move the start or the goal to the task-plane ``point`` by IK. On a slice of a
        planar 3-joint robot the endpoint keeps the slice's joint value and turns the
        platform as little as it must (:meth:`PlanningRobot.endpoint_in_slice`); where no
        orientation does, the start keeps its orientation and the slice moves to its new
        value (as with "Start = current robot"), and the goal is refused with the reason. A
        robot translating in space (the Delta) has no orientation to turn: the endpoint goes
        to the point in its working mode (:meth:`PlanningRobot.endpoint_at_point`), and a goal
        off the slice is planned on the whole joint lattice (:attr:`plan_fixed`)."""
        g, fixed = self.s.g, self.fixed
        planar = tuple(self.robot.ee_dofs[0]) == (True, True, False)
        q_ref = (self.start if which == "start" else self.goal).copy()
        end = None
        if fixed is not None and planar:
            q_ref[fixed] = self.start[fixed]
            end = self.robot.endpoint_in_slice(g, point, fixed, q_ref, self._pose(which))
            if end is None and which == "goal":
                name = self.robot.joint_names[fixed]
                self.s.status(
                    f"no orientation puts the goal there with {name} = {self.start[fixed]:.3g} "
                    "(the slice): try another fixed joint"
                )
                return
        if end is None:
            end = self.robot.endpoint_at_point(g, point, q_ref, self._pose(which))
        if end is None:
            self.s.status(f"{which} outside the workspace")
            return
        if which == "start":
            self.start, self.start_mode = end.joints, end.solution
            if fixed is not None and planar:
                self.goal[fixed] = self.start[fixed]  # the slice follows the start
        else:
            with self._lock:
                self.goal, self.goal_mode = end.joints, end.solution
                self._join_goal = False
        self.worker.request()

    # -- planning (worker thread) -------------------------------------------------------

    def _plan(self) -> None:
        s = self.s
        g = s.g
        start = EndpointSpec(joints=self.start.copy(), assembly_mode=self.start_mode)
        held = self.plan_fixed
        fixed = None if held is None else self.robot.joint_names[held]
        change = "nonsingular" if self.mode_change is not None and self.mode_change.value else "none"
        c = float(self.clearance.value)
        if self._join_goal and change == "none":
            guess = self.goal.copy()
            end = self.robot.joinable_goal(g, start, guess, fixed=self.fixed, clearance=c)
            with self._lock:  # a goal the student set meanwhile stays (and replans)
                if self._join_goal and np.array_equal(self.goal, guess):
                    if end is not None:
                        self.goal, self.goal_mode = end.joints, end.solution
                    self._join_goal = False
        goal = EndpointSpec(joints=self.goal.copy(), assembly_mode=self.goal_mode)
        with self.worker.drawing():
            s.status("planning…")
        naive = self.robot.plan(g, start, goal, planner="naive", clearance=c, fixed=fixed)
        astar = self.robot.plan(
            g, start, goal, planner="astar", clearance=c, allow_mode_change=change, fixed=fixed
        )
        pmap = self.robot.planning_map(g, self.fixed, self.start)
        with self._lock:
            self.naive, self.astar = naive, astar
        with self.worker.drawing():  # ends the job if the tab closed while the planners ran
            self._draw(pmap)
            s.status(f"A* {'found a path' if astar.feasible else 'found no path'} in {astar.seconds:.2f} s")

    def _draw(self, pmap: object) -> None:
        from robots._planning import PlanningMap

        assert isinstance(pmap, PlanningMap)
        s, b, free = self.s, self.board, self.free
        axes, bad = pmap.axes, ~pmap.assemblable
        step = max(1, len(axes[0]) // DRAWN_CELLS)
        U, V = np.meshgrid(axes[0][::step], axes[1][::step], indexing="ij")
        sub = bad[::step, ::step]
        cell = step / len(axes[0])
        b.points(
            "forbidden", np.stack([U[sub], V[sub]], axis=-1), FORBIDDEN, size=cell, shape="square", below=True
        )
        if self.fixed is None:
            curves = self.robot.singularities(s.g)
        else:
            name = self.robot.joint_names[self.fixed]
            curves = self.robot.singularities(s.g, fixed=name, value=float(self.start[self.fixed]))
        b.curves(
            "sing",
            [c.joints[:, free] for c in curves if c.type == "parallel"],
            SING_COLORS["parallel"],
            thickness=0.004,
        )
        naive, astar = self.naive, self.astar
        assert naive is not None and astar is not None
        runs = _runs(naive.real & (np.abs(naive.det) >= naive.clearance))
        lines, colors = [], []
        for r, ok in runs:
            for piece in self._split(naive.joints[r]):
                lines.append(piece)
                colors.append(NAIVE_OK if ok else BROKEN)
        b.curves("naive", lines, colors, thickness=0.005)
        if astar.joints.size:
            b.curves("astar", self._split(astar.joints), ASTAR, thickness=0.006)
        else:
            b.hide("curve/astar")
        b.marker("start", self.start[free], START, radius=0.02)
        b.marker("goal", self.goal[free], GOAL, radius=0.02)
        b.move_draggable("start", self.start[free])
        b.move_draggable("goal", self.goal[free])
        b.hide("marker/cusp")
        for i, c in enumerate(astar.cusps):
            b.marker(f"cusp{i}", c[free], CUSP_COLOR, radius=0.016)
        self._draw_task(naive, astar)
        self._place_task_plane()
        summary = _summary(naive, astar)
        if self.fixed is not None and astar.fixed is None:
            summary += (
                "\n\nThe goal is off the slice: A* searched the whole 3-joint lattice; "
                "the plot shows the paths' projection."
            )
        self.result.content = summary

    def _split(self, q: np.ndarray) -> list[np.ndarray]:
        """The free joints of a continuous path ``q (k, n)``, wrapped into the plot and cut
        where they cross the +-pi seam."""
        lo, hi = self.robot.joint_limits(self.s.g)
        w = self.robot.wrap_joints(self.s.g, q)[:, self.free]
        jump = np.any(np.abs(np.diff(w, axis=0)) > 0.5 * (hi - lo)[self.free], axis=-1)
        return [p for p in np.split(w, np.flatnonzero(jump) + 1) if len(p) > 1]

    def _draw_task(self, naive: PlanResult, astar: PlanResult) -> None:
        """End-effector traces of both paths over the robot (the task plane or space)."""
        scene, g = self.s.client.scene, self.s.g
        for name, res, color in (("naive", naive, NAIVE_OK), ("astar", astar, ASTAR)):
            old = self._traces.pop(name, None)
            if old is not None:
                old.remove()
            if len(res.joints) < 2:
                continue
            pts = np.array([self.robot.ee_frame(g, x)[0] for x in res.pose], dtype=np.float32)  # type: ignore[index]
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            cols = np.broadcast_to(np.array(color, dtype=np.uint8), (len(segs), 2, 3)).copy()
            if name == "naive":
                bad = ~(res.real[:-1] & res.real[1:])
                cols[bad] = BROKEN
            self._traces[name] = scene.add_line_segments(
                f"/planning/{name}", segs, cols, thickness=0.012 * self.s.extent
            )
        for name, q, mode, color in (
            ("start", self.start, self.start_mode, START),
            ("goal", self.goal, astar.goal.solution if astar.goal is not None else None, GOAL),
        ):
            fk = self.robot.fk(g, q)
            if mode is None or not fk.real[mode]:
                continue
            pos = self.robot.ee_frame(g, np.real(fk.pose[mode]))
            if pos is not None:
                scene.add_icosphere(
                    f"/planning/{name}_ball", radius=0.04 * self.s.extent, color=color, position=pos[0]
                )
                if name in self._handles:
                    x, y, z = (float(v) for v in pos[0])
                    self._handles[name].position = (x, y, z)

    # -- playback -----------------------------------------------------------------------

    def _play(self, which: str) -> None:
        if self._player is not None and self._player.is_alive():
            return
        self._stop.clear()
        self.play_astar.visible = self.play_naive.visible = False
        self.stop.visible = self.progress.visible = True
        self._player = threading.Thread(target=self._run, args=(which,), daemon=True)
        self._player.start()

    def _run(self, which: str) -> None:
        s = self.s
        try:
            with self._lock:
                res = self.astar if which == "astar" else self.naive
            if res is None or not res.joints.size:
                s.notify(
                    "No path to play." if self.board.visible else "Open the planning view: it plans there."
                )
                return
            frames = arc_length_samples(res.joints, round(PLAY_SECONDS * PLAY_FPS))
            names = {p.name for p in self.robot.scene(s.g, s.q, np.real(s.x))}
            t0 = time.perf_counter()
            shown, k = 0, 0
            while k < len(frames) and not self._stop.is_set():
                i = frames[k]
                with s.alive.drawing():  # TabClosed ends the playback once the tab has gone
                    s.mode = "FK"
                    s.set_joints(
                        self.robot.wrap_joints(s.g, res.joints[i]), pose_hint=res.pose[i].astype(complex)
                    )
                    s.set_highlight(set() if res.real[i] else names)
                    set_progress(self.progress, 100.0 * (k + 1) / len(frames))
                shown += 1
                # wall-clock pacing: the next frame is due at (k + 1) / fps; a late frame skips
                # ahead, so the path always plays in PLAY_SECONDS, and always ends on its last
                # frame (a late frame once skipped past it: the robot stopped short of the goal)
                if k == len(frames) - 1:
                    break
                now = time.perf_counter() - t0
                k = min(max(k + 1, int(now * PLAY_FPS)), len(frames) - 1)
                self._stop.wait(max(0.0, k / PLAY_FPS - now))
            elapsed = time.perf_counter() - t0
            self.play_fps = shown / elapsed if elapsed > 0 else 0.0
            text = self.result.content.split("\n\nPlayback:")[0]
            with s.alive.drawing():
                self.result.content = f"{text}\n\nPlayback: {shown} frames, {self.play_fps:.0f} fps"
        except TabClosed:
            return
        except Exception as exc:  # a FieldError from the robot: tell the student
            if s.alive.open:
                s.notify(f"Playback stopped: {exc}")
        with suppress(TabClosed), s.alive.drawing():
            s.set_highlight(set())
            self.play_astar.visible = self.play_naive.visible = True
            self.stop.visible = self.progress.visible = False

    # -- session hooks ------------------------------------------------------------------

    def update(self, changed: set[str]) -> None:
        if "geometry" in changed:
            self.worker.request()

    def close(self) -> None:
        self._stop.set()
        self.worker.close()


def _runs(ok: np.ndarray) -> list[tuple[np.ndarray, bool]]:
    """Index runs of equal ``ok``, each overlapping the next by one point."""
    cuts = np.flatnonzero(np.diff(ok.astype(int))) + 1
    out = []
    bounds = [0, *cuts.tolist(), len(ok)]
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        out.append((np.arange(max(a - 1, 0) if a else 0, min(b + 1, len(ok))), bool(ok[a])))
    return out


def _summary(naive: PlanResult, astar: PlanResult) -> str:
    rows = ["| | naive | A* |", "|---|---|---|"]
    rows.append(f"| feasible | {'yes' if naive.feasible else 'no'} | {'yes' if astar.feasible else 'no'} |")
    broken = (100 * naive.unassemblable_fraction, 100 * astar.unassemblable_fraction)
    rows.append(f"| cannot be assembled | {broken[0]:.1f} % | {broken[1]:.1f} % |")
    rows.append(f"| min abs(det J) | {naive.min_det:.3f} | {astar.min_det:.3f} |")
    rows.append(f"| length | {naive.length:.3f} | {astar.length:.3f} (lattice {astar.raw_length:.3f}) |")
    rows.append(f"| nodes / time | - | {astar.nodes_expanded} / {astar.seconds:.2f} s |")
    text = "\n".join(rows)
    if astar.reason:
        text += f"\n\n**A\\*:** {astar.reason}"
    if len(astar.cusps):
        text += f"\n\nMode changed around {len(astar.cusps)} cusp(s) (orange)."
    return text
