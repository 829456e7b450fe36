"""The "Real robot" panel: shown when ``--hardware`` configured a controller for the
tab's robot. Take or release the lease, arm, a large protective STOP (always visible, needs no
token, like REST ``POST .../stop``), the measured joints drawn as an orange ghost over the
simulated robot, send the simulated configuration as target (once, or following the
sliders), jog with hold-to-move, read and set PID gains (bounded by the firmware profile), and
an optional MJPEG camera view (``--camera URL``).

Control needs the server's ``PAROLAB_HARDWARE_TOKEN`` typed into the panel, checked by the
REST API's own :class:`app.hardware.auth.ControlGate` (same logging and throttling). The panel
talks to :class:`app.hardware.driver.HardwareLink` in-process (the same lease and limits as the
REST API), and never does serial I/O in a GUI callback: a 10 Hz thread sends pending targets
and redraws the ghost. The lease follows the browser, not a server thread's clock: while the
panel holds it, a keeper thread asks the tab every :data:`PROBE_S` for a localStorage item (a
round trip that the page's own JavaScript answers) and renews the lease only when the answer
arrives within :data:`PROBE_TIMEOUT_S`; a frozen or closed tab stops answering, the lease
lapses 1 s after the last answer and the driver stops the robot. Closing the tab releases the lease, which
stops the robot at once. This stop is a protective stop, not an emergency stop.
"""

from __future__ import annotations

import html
import threading
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from app.hardware.auth import ReadOnly, Throttled, WrongToken
from app.hardware.driver import HardwareLink, LeaseError, LinkError, Refused
from app.hardware.profile import GAIN_BOUNDS
from app.lab.draw import RobotDrawing
from app.lab.guard import TabClosed, on_event, set_value

if TYPE_CHECKING:
    from app.lab.session import Session

GHOST_COLOR = (255, 140, 0)
PERIOD_S = 0.1
JOG_LOOKAHEAD_S = 0.25  #: a jog target is this far ahead of the measured joint: release = stop
PROBE_S = 0.2  #: how often the tab is asked to prove it is alive while holding the lease
PROBE_TIMEOUT_S = 0.5  #: an answer later than this does not renew the lease
PROBE_KEY = "parolab-alive"


class RealRobotPanel:
    @staticmethod
    def applies(robot: object) -> bool:
        return True  # decided in __init__: only when a controller of this robot is configured

    def __init__(self, session: Session) -> None:
        self.s = session
        app = session.app
        hardware = getattr(app, "services", {}).get("hardware") if app is not None else None
        links = list(hardware.links.values()) if hardware is not None else []
        self.links = [k for k in links if k.robot in (None, session.robot.kind)]
        self.gate = getattr(hardware, "gate", None)
        self.camera: str | None = getattr(getattr(app, "settings", None), "camera", None)
        self.lease: str | None = None
        self.following = False
        self._pending: np.ndarray | None = None
        self._keeper: threading.Thread | None = None
        self._lease_lost = False  #: set by the keeper, reported by the panel thread
        self._ghost: RobotDrawing | None = None
        self._ghost_q: np.ndarray | None = None
        self._stop = threading.Event()
        self._mu = threading.Lock()
        self._thread: threading.Thread | None = None
        if not self.links:
            return
        self._build()
        session.on_change(self.update)
        self._thread = threading.Thread(target=self._run, name="real-robot-panel", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------------ GUI

    def _build(self) -> None:
        gui = self.s.client.gui
        self.stop_button = gui.add_button(
            "STOP real robot", color="red", icon=None, order=0.5, hint="protective stop (latched)"
        )
        self.stop_button.on_click(on_event(self.stop))
        with self.s.tabs.add_tab("Real robot"):
            self.link_dropdown = gui.add_dropdown("Controller", [k.name for k in self.links])
            self.status_md = gui.add_markdown("")
            if self.gate is None or self.gate.read_only:
                gui.add_markdown("**Read-only**: the server was started without PAROLAB_HARDWARE_TOKEN.")
            self.token_text = gui.add_text("Token", "", hint="PAROLAB_HARDWARE_TOKEN of the server")
            self.lease_button = gui.add_button("Take lease")
            self.lease_button.on_click(on_event(self.toggle_lease))
            self.arm_button = gui.add_button("Arm (clear the stop)")
            self.arm_button.on_click(on_event(self.arm))
            self.ghost_checkbox = gui.add_checkbox("Show measured robot (orange ghost)", True)
            self.send_button = gui.add_button("Send simulated configuration")
            self.send_button.on_click(on_event(self.send_simulated))
            self.follow_checkbox = gui.add_checkbox("Follow the simulation", False)
            self.follow_checkbox.on_update(lambda _e: self._set_following(bool(self.follow_checkbox.value)))
            names = list(self.s.robot.joint_names)
            self.joint_dropdown = gui.add_dropdown("Joint (jog, PID)", names)
            self.jog_minus = gui.add_button("Jog − (hold)")
            self.jog_plus = gui.add_button("Jog + (hold)")
            self.jog_minus.on_hold(on_event(lambda: self.jog(self._joint(), -1.0)), callback_hz=10.0)
            self.jog_plus.on_hold(on_event(lambda: self.jog(self._joint(), +1.0)), callback_hz=10.0)
            self.kp = gui.add_number("kp", 0.0, min=0.0, max=GAIN_BOUNDS["kp"][1], step=0.1)
            self.ki = gui.add_number("ki", 0.0, min=0.0, max=GAIN_BOUNDS["ki"][1], step=0.01)
            self.kd = gui.add_number("kd", 0.0, min=0.0, max=GAIN_BOUNDS["kd"][1], step=0.001)
            read = gui.add_button("Read gains")
            read.on_click(on_event(self.read_gains))
            apply = gui.add_button("Apply gains")
            apply.on_click(on_event(self.apply_gains))
            if self.camera:
                src = html.escape(self.camera, quote=True)
                gui.add_html(f'<img src="{src}" alt="camera" style="width:100%;border-radius:4px">')

    # ------------------------------------------------------------------ state

    @property
    def link(self) -> HardwareLink:
        name = self.link_dropdown.value
        return next(k for k in self.links if k.name == name)

    def _joint(self) -> int:
        return list(self.s.robot.joint_names).index(self.joint_dropdown.value)

    def _authorized(self) -> bool:
        """The token typed in the panel, checked by the REST API's gate (logged, throttled)."""
        app = self.s.app
        address = app.peer(self.s.client) if hasattr(app, "peer") else "lab"
        try:
            if self.gate is None:
                raise ReadOnly("no hardware configured")
            self.gate.authorize(str(self.token_text.value), f"lab {address}")
        except ReadOnly:
            self.s.notify("Read-only: the server was started without PAROLAB_HARDWARE_TOKEN.")
            return False
        except Throttled as exc:
            self.s.notify(f"Control refused: {exc}.")
            return False
        except WrongToken:
            self.s.notify("Control needs the server's hardware token (type it in the Token field).")
            return False
        return True

    def _geometry(self, link: HardwareLink) -> Any:
        r = self.s.robot
        return r.presets[link.preset] if link.preset is not None and link.preset in r.presets else self.s.g

    def _report(self, exc: Exception) -> None:
        self.s.notify(f"Real robot: {exc}")

    # ------------------------------------------------------------------ actions

    def stop(self) -> bool:
        """Protective stop: anyone watching may press it (no token, no lease)."""
        ok = self.link.stop()
        self._set_following(False)
        self.s.notify(
            "Real robot stopped (latched until armed)" if ok else "STOP not delivered: disconnected"
        )
        return ok

    def toggle_lease(self) -> None:
        if self.lease is not None:
            self.release()
        elif self._authorized():
            try:
                self.lease, _ = self.link.take_lease()
            except LeaseError as exc:
                self._report(exc)
                return
            self.lease_button.label = "Release lease"
            self._keeper = threading.Thread(
                target=self._keep_lease, args=(self.link, self.lease), name="real-robot-lease", daemon=True
            )
            self._keeper.start()

    def release(self) -> None:
        self._release_lease()
        self._set_following(False)
        if hasattr(self, "lease_button"):
            self.lease_button.label = "Take lease"

    def _release_lease(self) -> None:
        """Give the lease back (the controller stops); no GUI write (the tab may be gone)."""
        lease, self.lease = self.lease, None
        self.following = False
        if lease is not None:
            try:
                self.link.release_lease(lease)
            except LeaseError:
                pass  # already expired (and stopped)

    def _control(self, fn: Any, *args: Any) -> bool:
        """Run a command that needs the token and the lease; report failures, never raise."""
        if not self._authorized():
            return False
        try:
            self.link.check_lease(self.lease)
            fn(*args)
        except (LeaseError, LinkError, Refused, ValueError) as exc:
            self._report(exc)
            return False
        return True

    def arm(self) -> bool:
        return self._control(self.link.arm)

    def _checked(self, q: np.ndarray) -> list[float]:
        """Values inside the controller's limits, or ValueError naming the joint."""
        out = []
        for j, v in zip(self.link.limits, q, strict=True):
            if not j.min <= float(v) <= j.max:
                raise ValueError(f"{j.name} = {float(v):.4g} outside the real robot's [{j.min}, {j.max}]")
            out.append(float(v))
        return out

    def send_joints(self, q: np.ndarray) -> bool:
        """Send joints ``q`` as the real robot's target (token, lease and limits checked;
        failures are reported in the tab). The Dynamics tab sends its step references."""
        return self._control(lambda: self.link.send_target(self._checked(np.asarray(q, dtype=float))))

    def measured(self) -> np.ndarray | None:
        """The measured joints of the connected robot (in the tab's joint order), or None."""
        if not self.links:
            return None
        st = self.link.state()
        if not st.connected or not all(n in st.joints for n in self.s.robot.joint_names):
            return None
        return np.array([st.joints[n] for n in self.s.robot.joint_names], dtype=float)

    def send_simulated(self) -> bool:
        with self.s.lock:
            q = np.array(self.s.q, dtype=float)
        return self._control(lambda: self.link.send_target(self._checked(q)))

    def _set_following(self, on: bool) -> None:
        self.following = on and self.lease is not None
        if hasattr(self, "follow_checkbox") and bool(self.follow_checkbox.value) != self.following:
            set_value(self.follow_checkbox, self.following)
        if self.following:
            with self.s.lock:
                self._pending = np.array(self.s.q, dtype=float)

    def jog(self, index: int, direction: float) -> bool:
        """One hold-to-move step: the target runs JOG_LOOKAHEAD_S ahead of the measured joint,
        so releasing the button stops the joint within that time (and velocity limits hold)."""
        link = self.link
        st = link.state()
        if not st.connected or not link.limits:
            self.s.notify("Real robot not connected")
            return False
        names = [j.name for j in link.limits]
        q = np.array([st.target.get(n, st.joints.get(n, 0.0)) for n in names], dtype=float)
        j = link.limits[index]
        q[index] = np.clip(st.joints[j.name] + direction * j.vmax * JOG_LOOKAHEAD_S, j.min, j.max)
        return self._control(lambda: link.send_target(self._checked(q)))

    def read_gains(self) -> None:
        try:
            kp, ki, kd = self.link.pid(self._joint())
        except (LinkError, Refused) as exc:
            self._report(exc)
            return
        for h, v in ((self.kp, kp), (self.ki, ki), (self.kd, kd)):
            set_value(h, v)

    def apply_gains(self) -> bool:
        """Bounded by the firmware profile (the driver refuses gains outside it)."""
        gains = (float(self.kp.value), float(self.ki.value), float(self.kd.value))
        return self._control(self.link.pid, self._joint(), gains)

    # ------------------------------------------------------------------ periodic work

    def update(self, changed: set[str]) -> None:
        if "q" in changed and self.following:
            self._pending = np.array(self.s.q, dtype=float)  # sent by the panel thread

    def _run(self) -> None:
        while not self._stop.wait(PERIOD_S):
            try:
                self._tick()
            except TabClosed:  # the tab has gone (the disconnect releases the lease)
                return
            except Exception as exc:  # noqa: BLE001 - a failing device never kills the tab
                if self._client_alive():
                    self._report(exc)

    def browser_answers(self) -> bool:
        """One round trip answered by the tab's JavaScript (a localStorage read) within
        PROBE_TIMEOUT_S; False if the tab is frozen, closed or too slow."""
        try:
            self.s.client.local_storage.get_item(PROBE_KEY, timeout=PROBE_TIMEOUT_S)
        except (TimeoutError, RuntimeError):
            return False
        return True

    def _client_alive(self) -> bool:
        app = self.s.app
        return app.alive(self.s.client) if hasattr(app, "alive") else True

    def _keep_lease(self, link: HardwareLink, lease: str) -> None:
        """Renew ``lease`` on each answer of the tab, until it is released or lapses."""
        while not self._stop.is_set() and self.lease == lease:
            t0 = time.monotonic()
            try:
                if self.browser_answers():
                    link.heartbeat(lease)  # renewed only on the browser's own answer
                else:
                    link.check_lease(lease)
            except LeaseError:
                if self.lease == lease:
                    self.lease = None
                    self._lease_lost = True
                return
            self._stop.wait(max(0.0, PROBE_S - (time.monotonic() - t0)))

    def _tick(self) -> None:
        if not self._client_alive():
            return  # the tab has gone: nothing to draw (the disconnect releases the lease)
        link = self.link
        if self._lease_lost:
            self._lease_lost = False
            with self.s.alive.drawing():
                self._set_following(False)
                self.lease_button.label = "Take lease"
                self.s.notify("Lease lost (the tab did not answer in time): the real robot was stopped")
        pending, self._pending = self._pending, None
        if pending is not None and self.following and self.lease is not None:
            try:
                link.send_target(self._checked(pending))
            except (LinkError, Refused, ValueError) as exc:
                with self.s.alive.drawing():
                    self._set_following(False)
                    self._report(exc)
        st = link.state()
        with self.s.alive.drawing():  # TabClosed ends the panel thread once the tab has gone
            self._show_status(link, st)
            self._draw_ghost(link, st)

    def _show_status(self, link: HardwareLink, st: Any) -> None:
        if not st.connected:
            text = f"**{link.name}**: disconnected ({st.error or 'no reply'})"
        else:
            state = "armed" if st.armed else f"stopped ({st.fault})"
            mine = (
                "yours"
                if self.lease is not None
                else ("held by another client" if link.lease_info()["held"] else "free")
            )
            joints = ", ".join(f"{k} {v:.3f}" for k, v in st.joints.items())
            text = (
                f"**{link.name}** ({link.robot}, {link.preset}): {state}; lease {mine}  \nmeasured: {joints}"
            )
        if self.status_md.content != text:
            self.status_md.content = text

    def _draw_ghost(self, link: HardwareLink, st: Any) -> None:
        show = bool(self.ghost_checkbox.value) and st.connected and bool(st.joints)
        if not show:
            if self._ghost is not None:
                self._ghost.set_visible(False)
            return
        q = np.array([st.joints[n] for n in self.s.robot.joint_names], dtype=float)
        if self._ghost is not None and self._ghost_q is not None and np.allclose(q, self._ghost_q, atol=1e-5):
            self._ghost.set_visible(True)
            return
        r, g = self.s.robot, self._geometry(link)
        fk = r.fk(g, q)
        real = np.flatnonzero(fk.real)
        if len(real) == 0:
            return  # the measured joints do not assemble (sensor fault?): keep the last ghost
        with self.s.lock:
            x_sim = np.real(self.s.x)
        poses = np.real(fk.pose[real])
        x = poses[int(np.argmin(np.abs(poses - x_sim).sum(axis=-1)))]
        prims = r.scene(g, q, x)
        if self._ghost is None:
            self._ghost = RobotDrawing(self.s.client.scene, "/real_robot", prims, tint=GHOST_COLOR)
        else:
            self._ghost.update(prims)
            self._ghost.set_visible(True)
        self._ghost_q = q

    def close(self) -> None:
        self._stop.set()
        for t in (self._thread, self._keeper):
            if t is not None:
                t.join(timeout=1.0)
        if self.links and self.lease is not None:
            self._release_lease()  # the tab is gone: nothing to redraw
