"""Host side of the controller protocol: one :class:`HardwareLink` per configured robot.

A background thread opens the port (any pyserial port or URL), checks the controller
(``HELLO``, ``LIM``) against ``robots/``, sends ``STOP`` so a (re)connected controller is never
left armed, then polls ``STATE`` every 50 ms (which is also the heartbeat the firmware's
300 ms watchdog needs). A link that gets no good reply for 1 s, or whose port raises, is
marked disconnected, closed, and reopened every 0.5 s. Nothing here raises into the server:
failures become ``connected = False`` and a ``fault`` message.

The lease (one controlling client at a time, expiring 1 s after its last heartbeat) lives
here too, because its expiry must send ``STOP`` from the same thread that polls; a controller
found armed without a live lease is stopped on every poll until the stop is acknowledged, so
the polling never keeps a robot armed (and its watchdog fed) for a client that has gone.
"""

from __future__ import annotations

import math
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from app.hardware import protocol as P
from app.hardware.auth import ControlGate
from app.hardware.profile import check_gains

LEASE_S = 1.0
DISCONNECT_S = 1.0  #: no good reply for this long -> disconnected (detected < 2 s)
RECONNECT_S = 0.5
READ_SLICE_S = 0.005  #: serial read timeout; the reply deadline is checked between slices
RETRIES = 2  #: extra attempts after a lost or garbled reply (every request is idempotent)


class LinkError(Exception):
    """The controller could not be reached (-> 503)."""


class Refused(Exception):
    """The controller answered ``ERR``: ``code`` and ``detail`` as in PROTOCOL.md."""

    def __init__(self, code: str, detail: tuple[str, ...]) -> None:
        super().__init__(" ".join((code, *detail)))
        self.code = code
        self.detail = detail


class LeaseError(Exception):
    """Lease held by someone else, or the caller's lease is not the current one (-> 409)."""


@dataclass(frozen=True)
class JointLimit:
    name: str
    min: float
    max: float
    vmax: float


@dataclass
class LinkState:
    connected: bool = False
    armed: bool = False
    fault: str = "NOT CONNECTED"
    joints: dict[str, float] = field(default_factory=dict)
    target: dict[str, float] = field(default_factory=dict)
    updated: float = 0.0  #: time.monotonic() of the last good STATE
    error: str | None = None  #: last link problem, for humans


def parse_hardware_option(entry: str) -> tuple[str, str]:
    """``NAME=SERIAL_PORT`` -> ``(name, port)``; ValueError naming the problem."""
    name, sep, port = entry.partition("=")
    name, port = name.strip(), port.strip()
    if not sep or not name or not port:
        raise ValueError(f"--hardware {entry!r}: expected NAME=SERIAL_PORT")
    if not all(c.isalnum() or c in "-_" for c in name):
        raise ValueError(f"--hardware {entry!r}: NAME may hold letters, digits, '-' and '_'")
    return name, port


def open_serial(port: str) -> Any:
    import serial  # optional part: imported where used

    return serial.serial_for_url(
        port, baudrate=P.BAUD, bytesize=8, parity="N", stopbits=1, timeout=READ_SLICE_S, exclusive=True
    )


class HardwareLink:
    """One controller on one port; thread-safe; never raises from its thread."""

    def __init__(
        self,
        name: str,
        port: str,
        *,
        opener: Callable[[str], Any] = open_serial,
        poll_s: float = P.POLL_S,
        lease_s: float = LEASE_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.name = name
        self.port = port
        self.robot: str | None = None
        self.preset: str | None = None  #: the robot preset whose joint limits the controller has
        self.limits: tuple[JointLimit, ...] = ()
        self._opener = opener
        self._poll_s = poll_s
        self._lease_s = lease_s
        self._clock = clock
        self._io = threading.Lock()  # one request on the wire at a time
        self._mu = threading.Lock()  # state and lease
        self._serial: Any = None
        self._buf = b""
        self._seq = 0
        self._last_good = 0.0
        self._state = LinkState()
        self._lease: str | None = None
        self._lease_expires = 0.0
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        self.events: list[tuple[float, str]] = []  #: (time, text) of connects, stops, expiries

    # -- lifecycle ----------------------------------------------------------------------

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"hardware-{self.name}", daemon=True)
            self._thread.start()

    def close(self) -> None:
        self._stop_event.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        with self._io:
            if self._serial is not None:
                try:
                    self._send_locked("STOP")
                except (LinkError, Refused):
                    pass
            self._drop_locked("closed")

    def _run(self) -> None:
        while not self._stop_event.is_set():
            t0 = self._clock()
            try:
                if self._serial is None:
                    self._connect()
                    if self._serial is None:
                        self._stop_event.wait(RECONNECT_S)
                        continue
                self._expire_lease()
                self._poll()
                self._stop_if_unleased()
            except Exception as exc:  # noqa: BLE001 - a failing device never kills the thread
                self._note(f"link error: {exc!r}")
                with self._io:
                    self._drop_locked(repr(exc))
            self._stop_event.wait(max(0.0, self._poll_s - (self._clock() - t0)))

    # -- connection ---------------------------------------------------------------------

    def _connect(self) -> None:
        with self._io:
            try:
                self._serial = self._opener(self.port)
            except Exception as exc:  # noqa: BLE001 - pyserial raises several types
                self._serial = None
                self._set(connected=False, fault="NOT CONNECTED", error=f"open {self.port}: {exc}")
                return
            self._buf = b""
            self._last_good = self._clock()
            try:
                hello = self._send_locked("HELLO")
                if len(hello) != 4 or hello[0] != "PAROLAB" or hello[1] != str(P.VERSION):
                    raise LinkError(f"not a ParoLab v{P.VERSION} controller: {' '.join(hello)}")
                robot, n = hello[2], int(hello[3])
                limits = []
                for i in range(n):
                    r = self._send_locked("LIM", i)
                    limits.append(JointLimit(r[1], float(r[2]), float(r[3]), float(r[4])))
                preset = check_limits(robot, limits)
                self._send_locked("STOP")
            except (LinkError, Refused, ValueError, IndexError) as exc:
                self._drop_locked(f"handshake: {exc}")
                return
            self.robot, self.preset, self.limits = robot, preset, tuple(limits)
        # the STOP above was acknowledged: until the first STATE arrives the link is connected,
        # disarmed and stopped (never "connected" with the fault of the dropped connection)
        self._set(connected=True, armed=False, fault="STOP", error=None)
        self._note(f"connected to {robot} on {self.port}")
        self._poll()

    def _drop_locked(self, why: str) -> None:
        if self._serial is not None:
            try:
                self._serial.close()
            except Exception:  # noqa: BLE001, S110 - already broken
                pass
            self._serial = None
            self._note(f"disconnected: {why}")
        self._set(connected=False, armed=False, fault="NOT CONNECTED", error=why)

    # -- requests -----------------------------------------------------------------------

    def request(self, verb: str, *args: object) -> tuple[str, ...]:
        """Send one request and return the reply's data words. LinkError if unreachable,
        Refused if the controller answered ERR."""
        with self._io:
            if self._serial is None:
                raise LinkError(f"{self.name}: controller not connected ({self._state.error})")
            return self._send_locked(verb, *args)

    def _send_locked(self, verb: str, *args: object) -> tuple[str, ...]:
        last_problem = "no reply"
        for _ in range(1 + RETRIES):
            self._seq = (self._seq + 1) % 256
            seq = str(self._seq)
            try:
                self._serial.write(P.frame(seq, verb, *args))
                deadline = self._clock() + P.REPLY_TIMEOUT_S
                while True:
                    line = self._readline(deadline)
                    if line is None:
                        break
                    try:
                        f = P.parse(line)
                    except P.ProtocolError as exc:
                        last_problem = f"garbled reply ({exc.code})"
                        continue
                    if f.seq != seq:
                        if f.seq == "-":
                            last_problem = f"controller: {' '.join(f.args)}"
                        continue  # a late reply to an earlier request, or an error without seq
                    self._last_good = self._clock()
                    if f.verb == "OK":
                        return f.args
                    if f.verb == "ERR" and f.args:
                        raise Refused(f.args[0], f.args[1:])
                    last_problem = f"bad reply verb {f.verb!r}"
            except (OSError, ValueError) as exc:  # SerialException is an OSError
                self._drop_locked(f"{type(exc).__name__}: {exc}")
                raise LinkError(f"{self.name}: {exc}") from None
        if self._clock() - self._last_good > DISCONNECT_S:
            self._drop_locked(f"{last_problem} for {DISCONNECT_S:.1f} s")
        raise LinkError(f"{self.name}: {last_problem} to {verb}")

    def _readline(self, deadline: float) -> bytes | None:
        while b"\n" not in self._buf:
            remaining = deadline - self._clock()
            if remaining <= 0:
                return None
            chunk = self._serial.read(max(1, self._serial.in_waiting))
            if chunk:
                self._buf += chunk
            if len(self._buf) > 4 * P.MAX_LINE and b"\n" not in self._buf:
                self._buf = b""
        line, self._buf = self._buf.split(b"\n", 1)
        return line

    # -- polling, lease -----------------------------------------------------------------

    def _poll(self) -> None:
        try:
            r = self.request("STATE")
        except (LinkError, Refused) as exc:
            self._set(error=str(exc))
            return
        n = len(self.limits)
        if len(r) != 2 + 2 * n:
            self._set(error=f"STATE with {len(r)} fields, expected {2 + 2 * n}")
            return
        names = [j.name for j in self.limits]
        self._set(
            connected=True,
            armed=r[0] == "1",
            fault=r[1],
            joints={k: float(v) for k, v in zip(names, r[2 : 2 + n], strict=True)},
            target={k: float(v) for k, v in zip(names, r[2 + n :], strict=True)},
            updated=self._clock(),
            error=None,
        )

    def _expire_lease(self) -> None:
        with self._mu:
            expired = self._lease is not None and self._clock() > self._lease_expires
            if expired:
                self._lease = None
        if expired:
            self._note("lease expired: stop")
            self.stop()

    def _stop_if_unleased(self) -> None:
        """A controller armed while nobody holds a live lease is stopped, on every poll until
        the stop is acknowledged (a stop lost on a noisy line is sent again): the polling
        feeds the firmware's watchdog only on behalf of a client that is still there."""
        with self._mu:
            live = self._lease is not None and self._clock() <= self._lease_expires
            armed = self._state.connected and self._state.armed
        if armed and not live:
            self._note("armed without a live lease: stop")
            self.stop()

    def take_lease(self, current: str | None = None) -> tuple[str, float]:
        """A new lease (or the caller's, renewed); LeaseError if another client holds one."""
        with self._mu:
            now = self._clock()
            if self._lease is not None and now <= self._lease_expires and current != self._lease:
                raise LeaseError("the lease is held by another client")
            if self._lease is None or current != self._lease or now > self._lease_expires:
                self._lease = secrets.token_urlsafe(16)
            self._lease_expires = now + self._lease_s
            return self._lease, self._lease_s

    def heartbeat(self, lease: str | None) -> float:
        with self._mu:
            self._check_lease_locked(lease)
            self._lease_expires = self._clock() + self._lease_s
            return self._lease_s

    def release_lease(self, lease: str | None) -> None:
        with self._mu:
            self._check_lease_locked(lease)
            self._lease = None
        self.stop()

    def check_lease(self, lease: str | None) -> None:
        with self._mu:
            self._check_lease_locked(lease)

    def _check_lease_locked(self, lease: str | None) -> None:
        if self._lease is None or self._clock() > self._lease_expires:
            raise LeaseError("no lease held: POST .../lease first")
        if lease is None or not secrets.compare_digest(lease.encode(), self._lease.encode()):
            raise LeaseError("the lease is held by another client")

    def lease_info(self) -> dict[str, Any]:
        with self._mu:
            now = self._clock()
            held = self._lease is not None and now <= self._lease_expires
            return {"held": held, "expires_in": max(0.0, self._lease_expires - now) if held else 0.0}

    # -- commands -----------------------------------------------------------------------

    def stop(self) -> bool:
        """Protective stop; True if the controller acknowledged it. Never raises."""
        try:
            self.request("STOP")
        except (LinkError, Refused) as exc:
            self._note(f"stop not delivered: {exc}")
            return False
        self._set(armed=False, fault="STOP")
        self._note("stop")
        return True

    def arm(self) -> None:
        self.request("ARM")
        self._set(armed=True, fault="NONE")

    def send_target(self, values: list[float]) -> None:
        self.request("TGT", *(float(v) for v in values))
        self._set(target={j.name: float(v) for j, v in zip(self.limits, values, strict=True)})

    def pid(self, index: int, gains: tuple[float, float, float] | None = None) -> tuple[float, float, float]:
        """Read joint ``index``'s gains, or set them (FieldError if outside the profile's
        bounds, before anything is sent)."""
        if gains is not None:
            gains = check_gains(*gains)
        r = self.request("PID", index, *(gains or ()))
        return float(r[1]), float(r[2]), float(r[3])

    # -- state --------------------------------------------------------------------------

    def state(self) -> LinkState:
        with self._mu:
            s = self._state
            return LinkState(
                s.connected, s.armed, s.fault, dict(s.joints), dict(s.target), s.updated, s.error
            )

    def _set(self, **changes: Any) -> None:
        with self._mu:
            for k, v in changes.items():
                setattr(self._state, k, v)

    def _note(self, text: str) -> None:
        self.events.append((self._clock(), text))
        del self.events[:-100]


def check_limits(robot: str, limits: list[JointLimit]) -> str:
    """The controller's joints must be the registry's (names, and the limits of one of the
    robot's presets to float32 precision). Returns that preset's name."""
    import robots

    if robot not in robots.REGISTRY:
        raise LinkError(f"controller reports robot {robot!r}, not one of {sorted(robots.REGISTRY)}")
    r = robots.get(robot)
    names = [j.name for j in limits]
    if list(r.joint_names) != names:
        raise LinkError(f"controller joints {names} != {list(r.joint_names)}")
    for j in limits:
        if not (math.isfinite(j.vmax) and j.vmax > 0):
            raise LinkError(f"controller vmax of {j.name} must be positive")
    for preset, g in r.presets.items():
        specs = r.joint_specs(g)
        if all(
            abs(s.min - j.min) <= 1e-5 * max(1.0, s.max - s.min)
            and abs(s.max - j.max) <= 1e-5 * max(1.0, s.max - s.min)
            for s, j in zip(specs, limits, strict=True)
        ):
            return preset
    got = ", ".join(f"{j.name} [{j.min}, {j.max}]" for j in limits)
    raise LinkError(f"controller limits ({got}) match no preset of {robot}: {sorted(r.presets)}")


class HardwareSet:
    """Every configured link by name (``--hardware NAME=PORT``), started together."""

    def __init__(self, entries: list[str], *, token: str | None = None, **link_options: Any) -> None:
        #: the token check of REST and lab alike (``token`` None: read-only)
        self.gate = ControlGate(token)
        self.links: dict[str, HardwareLink] = {}
        for entry in entries:
            name, port = parse_hardware_option(entry)
            if name in self.links:
                raise ValueError(f"--hardware {entry!r}: NAME {name!r} given twice")
            self.links[name] = HardwareLink(name, port, **link_options)

    def start(self) -> None:
        for link in self.links.values():
            link.start()

    def close(self) -> None:
        for link in self.links.values():
            link.close()


def startup_banner(entries: list[str], token: str | None) -> str | None:
    """What ``python -m app`` prints about hardware at start (None without hardware)."""
    if not entries:
        return None
    names = ", ".join(f"{n} on {p}" for n, p in map(parse_hardware_option, entries))
    if token is None:
        return (
            f"Hardware: {names} -- READ-ONLY (set PAROLAB_HARDWARE_TOKEN to allow control). "
            "The browser stop is a protective stop, not an emergency stop."
        )
    return (
        f"Hardware: {names} -- control enabled for clients holding PAROLAB_HARDWARE_TOKEN. "
        "The browser stop is a protective stop: keep the hard-wired emergency stop within reach."
    )
