"""Dynamics tab (PaRoLa 4.4.7, fig. 4.14): the robot under PID (or computed-torque) control
with its rigid-body dynamics, animated in real time, for every robot with a dynamic model
(5R, 3RRR, Delta).

**Start** runs the simulation from the FK tab's joints and assembly mode; clicks in the joint
space then set step references (the joint plane's own click-to-FK is handed back on
**Pause**). A 2-joint robot uses its joint plane; a 3-joint one gets a board of its first two
joints with the singularity locus of the slice at the third joint's reference (a slider; the
trajectory is drawn projected on the slice).

With a controller of the robot connected (``--hardware``) and the lease taken
in the Real robot tab, the references can also be sent to the real robot, whose measured
joints are drawn over the simulated trajectory. The joint trajectory is drawn over the
singularity locus in the colour of its assembly mode (the sign of det J), so every
reflection at the locus changes the colour; the mode button shows the current one, and a
uPlot chart shows the actuator effort. A thread
integrates 1/30 s per frame (:mod:`kinematics.dynamics` runs several times faster than
real time) and moves the robot through ``session.set_joints`` with the simulated pose as the
hint, so the drawn assembly mode is the one the dynamics chose.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import viser
import viser.uplot as uplot

from app.lab.guard import TabClosed, set_value
from app.lab.panels.blocks import SING_COLORS, SING_KEY
from kinematics import FieldError
from kinematics.dynamics import Gains, Simulation, Trajectory
from robots import dynamics, field_message

if TYPE_CHECKING:
    from app.lab.boards import Board
    from app.lab.session import Session

#: trajectory colour per assembly-mode label (0: det J > 0) and the mode button's colour
MODE_COLORS = ((40, 110, 200), (230, 120, 20))
MODE_BUTTON: tuple[Literal["blue"], Literal["orange"]] = ("blue", "orange")
MODE_NAMES = ("det J > 0", "det J < 0")
REFERENCE_COLOR = (20, 150, 60)
MEASURED_COLOR = (130, 60, 190)
LAWS = {"PID": "pid", "computed torque": "computed_torque", "motors off": "off"}
FPS = 30.0
#: frame rate while the references also go to a real robot: the tab must keep answering the
#: Real robot panel's lease probes (a software-rendered tab on a loaded machine lost the
#: lease at 10 fps and more)
FPS_WITH_ROBOT = 5.0
#: integration steps per trajectory sample (10 ms at the default step)
SAMPLE_EVERY = 10
#: trajectory samples kept for the joint-plane trail and the effort chart
TRAIL = 1500
#: the inertial parameters offered as number boxes, per kind (the others keep their
#: defaults); kinds not listed offer every parameter but gravity
EDITABLE = {"5r": ("m1", "m2", "m3", "m4", "mP", "b", "b_passive")}
GRAVITY = 9.81
#: a 3-joint robot's board and third-joint slider: one turn of each revolute joint (the
#: dynamics knows no joint limits; the Delta's singularities lie outside its limits)
JOINT_RANGE = (-np.pi, np.pi)
#: colours of the actuator-effort series, one per actuated joint
EFFORT_COLORS = ("#2860c8", "#e07814", "#2a9d5c")


class DynamicsPanel:
    @staticmethod
    def applies(robot: object) -> bool:
        # the references are clicked in a plane of two actuated joints
        return dynamics.has_dynamics(robot) and len(getattr(robot, "joint_names", ())) in (2, 3)  # type: ignore[arg-type]

    def __init__(self, session: Session) -> None:
        self.s = session
        names = session.robot.joint_names
        self.n = len(names)
        self._slice_at = float("nan")  #: the third joint's value of the drawn slice (3 joints)
        self._stale = False  #: the FK tab's joints moved since the slice was drawn
        self._syncing = False  #: the panel itself is setting the third joint's slider
        self.board = session.boards["joints"] if self.n == 2 else self._slice_board()
        self.sim: Simulation | None = None
        self.reflections = 0
        self._lock = threading.Lock()
        self._running = threading.Event()
        self._closed = threading.Event()
        self._driving = False  #: True while this panel moves the session's joints
        self._saved_click: Callable[[np.ndarray], None] | None = None
        #: (t, theta_1..n, mode, tau_1..n) per trajectory sample
        self._trail: deque[tuple[float, ...]] = deque(maxlen=TRAIL)
        self._measured: deque[np.ndarray] = deque(maxlen=TRAIL)
        self._frame_times: deque[float] = deque(maxlen=31)
        self._frames = 0
        defaults = dynamics.inertia(session.robot)
        fields = dynamics.inertia_fields(session.robot)
        editable = EDITABLE.get(session.robot.kind, tuple(f for f in fields if f != "g"))
        gui = session.client.gui
        with session.tabs.add_tab("Dynamics"):
            gui.add_markdown(
                "The robot under joint control with its dynamics (fig. 4.14). **Start**, then "
                "click the joint space: a step reference. Outside the singularity locus the "
                "robot reflects at it and changes assembly mode (colour)."
            )
            self.run_button = gui.add_button("Start", icon=viser.Icon.PLAYER_PLAY)
            self.reset_button = gui.add_button("Reset to the FK joints", icon=viser.Icon.REFRESH)
            # a button for its colour (a disabled one would be grey); a click explains it
            self.mode_button = gui.add_button(f"Assembly mode: {MODE_NAMES[0]}", color=MODE_BUTTON[0])
            self.info = gui.add_markdown("")
            self.real: object | None = None  #: the Real robot panel, found once the tab is built
            self._looked_for_real = False
            self.to_robot = gui.add_checkbox(
                "Send the references to the real robot",
                False,
                visible=False,
                hint="needs the lease and arming in the Real robot tab; measured joints in purple",
            )
            self.law = gui.add_dropdown("Control law", tuple(LAWS), initial_value="PID")
            self.kp = gui.add_slider("kp", 0.0, 200.0, 0.5, 20.0, hint="proportional gain (torque per rad)")
            self.ki = gui.add_slider("ki", 0.0, 50.0, 0.5, 0.0, hint="integral gain (torque per rad s)")
            self.kd = gui.add_slider("kd", 0.0, 50.0, 0.1, 5.0, hint="derivative gain (torque per rad/s)")
            self.tau_max = gui.add_slider("tau_max", 0.5, 100.0, 0.5, 20.0, hint="actuator saturation")
            self.third: viser.GuiSliderHandle[float] | None = None
            if self.n == 3:
                spec = session.robot.joint_specs(session.g)[2]
                self.third = gui.add_slider(
                    f"reference {spec.name} [{spec.unit}]",
                    *JOINT_RANGE,
                    0.01,
                    float(np.clip(session.q[2], *JOINT_RANGE)),
                    hint="the third joint's step reference (the first two: click the board)",
                )
                self.third.on_update(lambda _e: self._third_moved())
            with gui.add_folder("Masses, friction, gravity", expand_by_default=False):
                unit = fields["g"]["unit"]
                self.gravity = gui.add_checkbox(f"Gravity ({GRAVITY} {unit}; {fields['g']['doc']})", False)
                self.numbers = {
                    name: gui.add_number(
                        f"{name} [{fields[name]['unit']}]",
                        float(getattr(defaults, name)),
                        min=0.0,
                        step=0.01,
                        hint=fields[name]["doc"],
                    )
                    for name in editable
                }
            unit = "kg u^2/s^2" if session.robot.kind == "5r" else "N m"
            self.plot = gui.add_uplot(
                tuple(np.zeros(2) for _ in range(self.n + 1)),
                (
                    uplot.Series(label="t [s]"),
                    *(
                        uplot.Series(label=f"tau {name}", stroke=EFFORT_COLORS[i], width=2)
                        for i, name in enumerate(names)
                    ),
                ),
                title=f"Actuator effort [{unit}]",
                aspect=1.6,
            )
        self.run_button.on_click(lambda _e: self.pause() if self._running.is_set() else self.start())
        self.reset_button.on_click(lambda _e: self.reset())
        self.mode_button.on_click(
            lambda _e: session.notify(
                "The assembly mode the dynamics chose (the sign of det J); it changes at every "
                "reflection at the singularity locus."
            )
        )
        inputs: tuple[viser.GuiInputHandle[Any], ...] = (
            self.law,
            self.kp,
            self.ki,
            self.kd,
            self.tau_max,
            self.gravity,
            *self.numbers.values(),
        )
        for h in inputs:
            h.on_update(lambda _e: self._configure())
        self.board.key(
            [
                *self.board.key_entries,
                (f"trajectory, {MODE_NAMES[0]}", MODE_COLORS[0], "line"),
                (f"trajectory, {MODE_NAMES[1]}", MODE_COLORS[1], "line"),
                ("reference (click while running)", REFERENCE_COLOR, "dot"),
            ]
        )
        self._thread: threading.Thread | None = None  #: the animation, started by Start
        session.on_change(self.update)

    # ------------------------------------------------------------------ the joint board

    def _slice_board(self) -> Board:
        """A 3-joint robot's board: its first two joints, the third fixed at the start's."""
        specs = self.s.robot.joint_specs(self.s.g)
        board = self.s.board(
            "dynamics",
            xrange=JOINT_RANGE,
            yrange=JOINT_RANGE,
            title="Dynamics: joint space",
            xlabel=f"{specs[0].name} [{specs[0].unit}]",
            ylabel=f"{specs[1].name} [{specs[1].unit}]",
        )
        board.key([(f"{text} ({specs[2].name} = reference)", rgb, kind) for text, rgb, kind in SING_KEY])
        board.in_all = False  # empty until a run: its own view, not a seventh plot in "All"
        self._draw_slice(board)
        return board

    def _draw_slice(self, board: Board, value: float | None = None) -> None:
        """The singularity locus of the slice at the third joint's ``value`` (default: the
        FK tab's, where a run starts; a new reference redraws it at the reference's)."""
        s = self.s
        name = s.robot.joint_names[2]
        value = float(s.q[2]) if value is None else float(value)
        self._slice_at = value
        try:
            curves = s.robot.singularities(s.g, fixed=name, value=value)
        except FieldError as exc:
            s.notify(f"No singularity slice here: {field_message(exc)}")
            curves = []
        for kind, color in SING_COLORS.items():
            lines = [c.joints[:, :2] for c in curves if c.type == kind]
            board.curves(f"sing-{kind}", lines, color, thickness=0.006)

    # ------------------------------------------------------------------ controls

    def _real_robot_panel(self) -> object | None:
        """The tab's Real robot panel when a controller of this robot is configured."""
        from app.lab.panels.real_robot import RealRobotPanel

        return next((p for p in self.s.panels if isinstance(p, RealRobotPanel) and p.links), None)

    def _gains(self) -> Gains:
        n = len(self.s.robot.joint_names)
        return Gains.uniform(
            n, float(self.kp.value), float(self.ki.value), float(self.kd.value), float(self.tau_max.value)
        )

    def _inertia(self) -> dynamics.Inertia:
        values: dict[str, float] = {name: float(h.value) for name, h in self.numbers.items()}
        values["g"] = GRAVITY if self.gravity.value else 0.0
        return dynamics.inertia(self.s.robot, values)

    def _configure(self) -> None:
        """Apply the widgets to the running simulation (its state is kept)."""
        try:
            gains, inertia = self._gains(), self._inertia()
        except FieldError as exc:
            self.s.notify(f"Invalid value: {field_message(exc)}")
            return
        with self._lock:
            if self.sim is not None:
                self.sim.gains = gains
                self.sim.law = LAWS[self.law.value]  # type: ignore[assignment]
                self.sim.model = dynamics.model(self.s.robot, self.s.g, inertia)

    def _build(self) -> Simulation | None:
        """A simulation at rest at the FK tab's joints and selected assembly mode."""
        s = self.s
        try:
            mode = int(s.order[s.selected])
            return dynamics.start(
                s.robot,
                s.g,
                self._inertia(),
                s.q,
                mode,
                self._gains(),
                LAWS[self.law.value],  # type: ignore[arg-type]
            )
        except FieldError as exc:
            s.notify(f"Cannot simulate from here: {field_message(exc)}")
            return None

    def start(self) -> None:
        if self.third is not None and self._stale:  # the FK tab moved: slider and slice follow
            self._stale = False
            self._syncing = True
            try:
                set_value(self.third, float(np.clip(self.s.q[2], *JOINT_RANGE)))
            finally:
                self._syncing = False
            self._draw_slice(self.board, float(self.third.value))
        with self._lock:
            if self.sim is None:
                self.sim = self._build()
                self.reflections = 0
                self._trail.clear()
            if self.sim is None:
                return
            self.board.marker("dyn-ref", self.sim.reference[:2], REFERENCE_COLOR, radius=0.018)
        self._saved_click = self.board.on_click(self.set_reference)
        self.run_button.label, self.run_button.icon = "Pause", viser.Icon.PLAYER_PAUSE
        self._running.set()
        if self._thread is None and not self._closed.is_set():
            self._thread = threading.Thread(target=self._loop, name="dynamics-animation", daemon=True)
            self._thread.start()

    def pause(self) -> None:
        self._running.clear()
        self.board.on_click(self._saved_click)
        self.run_button.label, self.run_button.icon = "Start", viser.Icon.PLAYER_PLAY

    def reset(self) -> None:
        """Forget the simulation: the next Start begins at the FK tab's joints, at rest."""
        if self._running.is_set():
            self.pause()
        with self._lock:
            self.sim = None
            self.reflections = 0
            self._trail.clear()
        self._measured.clear()
        self.board.hide("curve/dyn-trail")
        self.board.hide("curve/dyn-measured")
        self.board.hide("marker/dyn-ref")
        self.info.content = ""

    def set_reference(self, uv: np.ndarray) -> None:
        """A step reference for the actuated joints (a click in the joint space; a 3-joint
        robot's third joint from its slider)."""
        ref = np.asarray(uv, dtype=float)
        if self.third is not None:
            ref = np.array([ref[0], ref[1], float(self.third.value)])
        with self._lock:
            if self.sim is None:
                return
            self.sim.set_reference(ref)
        self.board.marker("dyn-ref", ref[:2], REFERENCE_COLOR, radius=0.018)
        if self.real is not None and self.to_robot.value:
            self.real.send_joints(ref)  # type: ignore[attr-defined]

    def _third_moved(self) -> None:
        """The third joint's slider: the board shows the slice at the new value, and the
        running simulation aims at it."""
        if self._syncing:
            return
        self._stale = False  # the student's reference wins over the FK tab's joint
        if self.third is not None and self._slice_at != float(self.third.value):
            self._draw_slice(self.board, float(self.third.value))
        with self._lock:
            sim = self.sim
            ref = None if sim is None else np.array(sim.reference, dtype=float)
        if ref is not None and self._running.is_set():
            self.set_reference(ref[:2])

    # ------------------------------------------------------------------ animation

    def _loop(self) -> None:
        due = time.perf_counter()
        while not self._closed.is_set():
            if not self._running.wait(0.2):
                due = time.perf_counter()
                continue
            period = 1.0 / (FPS_WITH_ROBOT if self.real is not None and self.to_robot.value else FPS)
            try:
                with self.s.alive.drawing():  # TabClosed: the tab has gone, the animation ends
                    self.frame(period)
            except TabClosed:
                return
            except Exception as exc:  # stops the run, not the thread (Start runs it again)
                try:
                    with self.s.alive.drawing():  # the tab may have gone since the frame
                        self.pause()
                        self.s.notify(f"Simulation stopped: {exc}")
                except TabClosed:
                    return
            due += period
            now = time.perf_counter()
            if due < now - period:  # behind (a loaded machine): do not try to catch up
                due = now
            self._closed.wait(max(0.0, due - now))

    def frame(self, seconds: float) -> Trajectory | None:
        """Integrate ``seconds`` of simulated time and show the result."""
        with self._lock:
            sim = self.sim
            if sim is None:
                return None
            tr = sim.run(max(1, round(seconds / sim.dt)), every=SAMPLE_EVERY)
            self.reflections += len(tr.mode_changes)
            t_now = sim.time
        self._frame_times.append(time.perf_counter())
        self._frames += 1
        for k in range(1, len(tr.t)):
            self._trail.append((tr.t[k], *tr.theta[k], int(tr.mode[k]), *tr.tau[k]))
        self._driving = True
        try:
            self.s.set_joints(tr.theta[-1], pose_hint=tr.pose[-1])
        finally:
            self._driving = False
        if self.real is not None and self.to_robot.value:
            m = self.real.measured()  # type: ignore[attr-defined]
            if m is not None:
                self._measured.append(((m + np.pi) % (2 * np.pi) - np.pi)[:2])
        self._draw(int(tr.mode[-1]), float(tr.det_j[-1]), t_now)
        return tr

    def _draw(self, mode: int, det_j: float, t_now: float) -> None:
        n = self.n
        trail = np.array(self._trail, dtype=float).reshape(-1, 2 * n + 2)
        if len(trail) >= 2:
            theta, modes = trail[:, 1:3], trail[:, n + 1].astype(int)
            jump = np.abs(np.diff(theta, axis=0)).max(axis=1) > np.pi  # wrapped around the torus
            change = np.diff(modes) != 0
            lines, colors = [], []
            for piece in np.split(np.arange(len(theta)), np.flatnonzero(jump | change) + 1):
                start = piece[0] - 1 if piece[0] > 0 and change[piece[0] - 1] else piece[0]
                lines.append(theta[start : piece[-1] + 1])
                colors.append(MODE_COLORS[modes[piece[-1]]])
            self.board.curves("dyn-trail", lines, colors, thickness=0.008)
        if len(self._measured) >= 2:
            meas = np.array(self._measured)
            jumps = np.flatnonzero(np.abs(np.diff(meas, axis=0)).max(axis=1) > np.pi) + 1
            self.board.curves("dyn-measured", np.split(meas, jumps), MEASURED_COLOR, thickness=0.005)
        label = f"Assembly mode: {MODE_NAMES[mode]}"
        if self.mode_button.label != label:
            self.mode_button.label, self.mode_button.color = label, MODE_BUTTON[mode]
        if self._frames % 3 == 0 and len(trail) >= 2:
            self.plot.data = (trail[:, 0], *(trail[:, n + 2 + i] for i in range(n)))
            times = self._frame_times
            fps = (
                (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] else 0.0
            )
            self.info.content = (
                f"t = {t_now:.2f} s · reflections: **{self.reflections}** · "
                f"det J = {det_j:+.4f} · {fps:.0f} fps"
            )

    # ------------------------------------------------------------------ session events

    def update(self, changed: set[str]) -> None:
        if not self._looked_for_real and self.s.panels:  # the tab's panels are all built
            self._looked_for_real = True
            self.real = self._real_robot_panel()
            if self.real is not None:
                self.to_robot.visible = True
                self.board.key([*self.board.key_entries, ("real robot, measured", MEASURED_COLOR, "line")])
        if self._driving:
            return
        if "geometry" in changed or "q" in changed or "selection" in changed:
            self.reset()  # the student moved the robot: the next Start begins there
            # no slice computed here (the Planning tab's playback moves q 30 times a second):
            # the next Start brings the slider and the slice to the FK tab's third joint
            self._stale = self.third is not None

    def close(self) -> None:
        self._closed.set()
        self._running.clear()
