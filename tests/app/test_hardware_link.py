"""The host driver (``HardwareLink``) against a scripted in-process port on a fake clock.

The port answers with the emulator's state machine (``app.hardware.emulator.Controller``) and
can drop, garble or hold replies, die (an unplugged cable) or refuse to reopen. Time is a
``FakeClock`` that only moves when a test moves it or when a read finds nothing (one serial
read timeout), so lease expiry, disconnect detection and retries are checked at exact fake
times, independent of how loaded the machine is. The real-pty path is covered by
``test_hardware.py``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import pytest

import robots
from app.hardware import driver as D
from app.hardware import protocol as P
from app.hardware.emulator import Controller
from app.hardware.profile import hardware_preset

KIND = next((k for k in ("hyrecro", "5r") if k in robots.REGISTRY), next(iter(robots.REGISTRY)))


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


class ScriptedPort:
    """A pyserial-like port whose far end is an emulator ``Controller``.

    ``faults`` is consumed one entry per request written: ``None`` (answer), ``"drop"`` (no
    reply), ``"garble"`` (one flipped bit). ``mute`` drops every reply; ``dead`` makes every
    read and write raise ``OSError``; ``hold`` (a verb) blocks the reply to that verb until
    ``release`` is set, ``held`` tells the test it is blocked there."""

    def __init__(self, ctl: Controller, clock: FakeClock) -> None:
        self.ctl = ctl
        self.clock = clock
        self.out = b""
        self.frames: list[P.Frame] = []
        self.faults: list[str | None] = []
        self.mute = False
        self.dead = False
        self.hold: str | None = None
        self.held = threading.Event()
        self.release = threading.Event()
        self.closed = False
        self._mu = threading.Lock()

    @property
    def in_waiting(self) -> int:
        return len(self.out)

    def write(self, data: bytes) -> int:
        if self.dead:
            raise OSError(5, "Input/output error")
        f = P.parse(data)
        if self.hold == f.verb:
            self.held.set()
            self.release.wait(10)
        with self._mu:
            self.frames.append(f)
            fault = self.faults.pop(0) if self.faults else None
            reply = self.ctl.handle(data.rstrip(b"\n"), self.clock())
            if self.mute or fault == "drop":
                return len(data)
            if fault == "garble":
                b = bytearray(reply)
                b[0] ^= 0x04
                reply = bytes(b)
            self.out += reply
        return len(data)

    def read(self, n: int = 1) -> bytes:
        if self.dead:
            raise OSError(5, "Input/output error")
        with self._mu:
            if not self.out:
                self.clock.t += D.READ_SLICE_S  # the serial read timed out
                return b""
            chunk, self.out = self.out[:n], self.out[n:]
            return chunk

    def close(self) -> None:
        self.closed = True

    def verbs(self) -> list[str]:
        with self._mu:
            return [f.verb for f in self.frames]


class Bench:
    """One ``HardwareLink`` on scripted ports (a fresh controller per open while plugged in)."""

    def __init__(self, clock: FakeClock, make: Callable[[], Controller], poll_s: float) -> None:
        self.clock = clock
        self.make = make
        self.ports: list[ScriptedPort] = []
        self.plugged = True
        self.link = D.HardwareLink("arm", "fake://arm", opener=self.open, poll_s=poll_s, clock=clock)

    def open(self, port: str) -> ScriptedPort:
        if not self.plugged:
            raise OSError(2, f"could not open port {port}: No such file or directory")
        p = ScriptedPort(self.make(), self.clock)
        self.ports.append(p)
        return p

    @property
    def port(self) -> ScriptedPort:
        return self.ports[-1]

    def polls(self) -> int:
        return self.port.verbs().count("STATE") if self.ports else 0

    def settle(self, polls: int = 2) -> None:
        """Wait (real time, generous bound) until the link thread has polled ``polls`` more
        times: everything it does at the current fake time has been done."""
        n = self.polls()
        wait_until(lambda: self.polls() >= n + polls)


def wait_until(predicate: Callable[[], bool], timeout: float = 20.0) -> None:
    """An upper bound on real time only; no test asserts a real-time window."""
    t0 = time.monotonic()
    while not predicate():
        assert time.monotonic() - t0 < timeout, "not reached (the link thread is stuck)"
        time.sleep(0.002)


@pytest.fixture
def bench():
    benches: list[Bench] = []

    def start(make: Callable[[], Controller] | None = None, poll_s: float = 0.002) -> Bench:
        b = Bench(FakeClock(), make or (lambda: Controller.for_robot(KIND)), poll_s)
        benches.append(b)
        b.link.start()
        return b

    yield start
    for b in benches:
        b.link.close()


def connected(b: Bench) -> Bench:
    wait_until(lambda: b.link.state().connected)
    return b


def mid() -> list[float]:
    r = robots.get(KIND)
    return [s.min + 0.4 * (s.max - s.min) for s in r.joint_specs(r.presets[hardware_preset(KIND)])]


# ----------------------------------------------------------------------------- handshake


def test_handshake_reads_the_limits_and_stops_a_fresh_controller(bench):
    b = connected(bench())
    verbs = b.port.verbs()
    n = len(b.link.limits)
    assert verbs[: 2 + n] == ["HELLO", *["LIM"] * n, "STOP"]
    assert b.link.robot == KIND and b.link.preset == hardware_preset(KIND)
    r = robots.get(KIND)
    assert [j.name for j in b.link.limits] == list(r.joint_names)
    assert b.port.ctl.fault == "STOP" and not b.port.ctl.armed


def _renamed(ctl: Controller) -> Controller:
    ctl.joints[0].name = "bogus"
    return ctl


def _shifted(ctl: Controller) -> Controller:
    ctl.joints[-1].hi += 0.5 * (ctl.joints[-1].hi - ctl.joints[-1].lo)
    return ctl


def _no_speed(ctl: Controller) -> Controller:
    ctl.joints[0].vmax = 0.0
    return ctl


def _other_robot(ctl: Controller) -> Controller:
    ctl.robot = "rover"
    return ctl


def _other_kind(ctl: Controller) -> Controller:
    ctl.robot = next(k for k in sorted(robots.REGISTRY) if k != KIND)
    return ctl


class _Version1(Controller):
    """A controller still on protocol v1 (XOR checksums)."""

    def _dispatch(self, verb: str, args: tuple[str, ...]) -> tuple[object, ...]:
        out = super()._dispatch(verb, args)
        return ("PAROLAB", 1, *out[2:]) if verb == "HELLO" else out


@pytest.mark.parametrize(
    "change, message",
    [
        (_other_robot, "reports robot 'rover'"),
        (_other_kind, "controller joints"),
        (_renamed, "controller joints"),
        (_shifted, "match no preset"),
        (_no_speed, "vmax of"),
        (lambda c: _Version1(c.robot, c.joints), "not a ParoLab v2 controller"),
    ],
    ids=["unknown-robot", "other-robot", "joint-name", "limits", "vmax", "version"],
)
def test_handshake_refusals_never_arm_or_connect(bench, change, message):
    b = bench(lambda: change(Controller.for_robot(KIND)))
    wait_until(lambda: b.link.state().error is not None and "handshake" in b.link.state().error)
    st = b.link.state()
    assert not st.connected and st.fault == "NOT CONNECTED" and message in st.error, st.error
    first = b.ports[0]
    assert first.closed and "ARM" not in first.verbs() and "STATE" not in first.verbs()
    with pytest.raises(D.LinkError):
        b.link.request("STATE")


# ----------------------------------------------------------------------------- lease


def test_lease_expires_one_second_after_the_last_heartbeat_and_stops(bench):
    b = connected(bench())
    lease, ttl = b.link.take_lease()
    assert ttl == D.LEASE_S
    b.link.arm()
    t0 = b.clock.t
    b.clock.t = t0 + 0.9
    b.settle()
    assert b.link.heartbeat(lease) == D.LEASE_S  # renewed: now expires at t0 + 1.9
    b.clock.t = t0 + 1.85
    b.settle()
    st = b.link.state()
    assert st.armed and st.fault == "NONE" and b.link.lease_info()["held"]
    assert b.link.lease_info()["expires_in"] == pytest.approx(0.05)
    assert "STOP" not in b.port.verbs()[len(b.link.limits) + 2 :]
    b.clock.t = t0 + 1.95
    b.settle()
    st = b.link.state()
    assert not st.armed and st.fault == "STOP" and b.port.ctl.fault == "STOP"
    assert not b.link.lease_info()["held"]
    assert any(text == "lease expired: stop" and t == b.clock.t for t, text in b.link.events)
    with pytest.raises(D.LeaseError):
        b.link.heartbeat(lease)


def test_release_stops_and_frees_the_lease(bench):
    b = connected(bench())
    lease, _ = b.link.take_lease()
    with pytest.raises(D.LeaseError):
        b.link.take_lease()  # another client
    b.link.arm()
    assert b.port.ctl.armed
    with pytest.raises(D.LeaseError):
        b.link.release_lease("not-the-lease")
    b.link.release_lease(lease)
    assert not b.port.ctl.armed and b.port.ctl.fault == "STOP"
    assert b.link.take_lease()[0] != lease  # free for the next client


# ----------------------------------------------------------------------------- disconnects


def test_unplugged_controller_is_detected_reopened_and_stopped(bench):
    b = connected(bench())
    lease, _ = b.link.take_lease()
    b.link.arm()
    b.plugged = False
    b.port.dead = True  # the cable is pulled: the next read or write raises
    wait_until(lambda: not b.link.state().connected)
    st = b.link.state()
    assert st.fault == "NOT CONNECTED" and not st.armed
    assert any(text.startswith("disconnected: OSError") for _, text in b.link.events)
    assert b.link.heartbeat(lease) == D.LEASE_S  # the lease is unaffected (no fake time passed)
    with pytest.raises(D.LinkError):
        b.link.send_target(mid())
    assert b.link.stop() is False
    # plugged back in: the first state the server can see is connected and stopped
    b.plugged = True
    wait_until(lambda: len(b.ports) == 2 and b.port.frames)
    wait_until(lambda: b.link.state().connected)
    st = b.link.state()
    assert st.connected and st.fault == "STOP" and not st.armed, st
    assert b.port.ctl.fault == "STOP"


def test_connected_is_never_shown_with_a_stale_fault(bench):
    """Between the handshake and the first STATE the link reports the STOP it just sent."""
    clock = FakeClock()
    ports: list[ScriptedPort] = []

    def opener(_: str) -> ScriptedPort:
        p = ScriptedPort(Controller.for_robot(KIND), clock)
        p.hold = "STATE"  # the first poll waits until the test has looked
        ports.append(p)
        return p

    link = D.HardwareLink("arm", "fake://arm", opener=opener, poll_s=0.002, clock=clock)
    link.start()
    try:
        wait_until(lambda: bool(ports) and ports[0].held.is_set())
        st = link.state()
        assert st.connected and st.fault == "STOP" and not st.armed, st
        ports[0].release.set()
    finally:
        link.close()


def test_silent_controller_is_a_disconnection_within_two_seconds(bench):
    b = connected(bench())
    b.settle()
    t_mute = b.clock.t
    b.plugged = False  # it stays away, so the one disconnection is the one to time
    b.port.mute = True
    wait_until(lambda: not b.link.state().connected)
    (t_down,) = [t for t, text in b.link.events if text.startswith("disconnected")]
    # no good reply for DISCONNECT_S (fake time, advanced only by read timeouts) disconnects,
    # checked after the retries of the request in flight
    per_request = (1 + D.RETRIES) * P.REPLY_TIMEOUT_S
    assert D.DISCONNECT_S < t_down - t_mute <= D.DISCONNECT_S + per_request + 1e-9
    assert t_down - t_mute < 2.0
    assert [text for _, text in b.link.events if text.startswith("disconnected")] == [
        f"disconnected: no reply for {D.DISCONNECT_S:.1f} s"
    ]


# ----------------------------------------------------------------------------- lossy link


@pytest.fixture
def quiet(bench):
    """A connected link whose thread has gone quiet (one poll an hour): every request on the
    wire is the test's, so scripted faults hit exactly the requests they are meant for."""
    b = connected(bench(poll_s=3600.0))
    wait_until(lambda: b.polls() >= 2)  # the handshake's poll, then the first loop's
    return b


def test_lost_or_garbled_replies_are_retried(quiet):
    b = quiet
    b.link.arm()
    n0 = len(b.port.frames)
    b.port.faults = ["drop", "garble"]  # two bad attempts, the third answers
    t0 = b.clock.t
    b.link.send_target(mid())
    assert [f.verb for f in b.port.frames[n0:]] == ["TGT"] * 3
    assert len({f.seq for f in b.port.frames[n0:]}) == 3  # each attempt has its own seq
    assert b.link.state().target == pytest.approx(dict(zip(b.link.state().joints, mid(), strict=True)))
    # each bad attempt waits out one reply timeout (a garbled line is read, then nothing)
    assert b.clock.t - t0 == pytest.approx(2 * P.REPLY_TIMEOUT_S, abs=2 * D.READ_SLICE_S)
    assert b.port.ctl.joints[0].target == pytest.approx(mid()[0])


def test_three_lost_replies_fail_the_request_but_keep_the_link(quiet):
    b = quiet
    b.port.faults = ["drop", "drop", "drop"]
    with pytest.raises(D.LinkError, match="no reply to ARM"):
        b.link.arm()
    assert b.link.state().connected  # 0.3 s without a reply is not a disconnection
    b.link.arm()
    assert b.port.ctl.armed


def test_a_late_reply_to_an_earlier_request_is_skipped(quiet):
    b = quiet
    # the controller answers an old request late: a stale "OK" with another seq comes first
    b.port.out += P.frame(b.port.frames[-1].seq, "OK", 0, "BOOT")
    b.link.arm()
    assert b.port.ctl.armed and b.link.state().armed


def test_lossy_link_delivers_every_request_that_had_a_clean_attempt(quiet):
    """A seeded 20 % drop, 20 % garble link: a request fails exactly when all three of its
    attempts were hit; most get through."""
    import random

    b = quiet
    rng = random.Random(3)
    b.link.arm()
    outcomes, expected = [], []
    for _ in range(40):
        script = [rng.choices([None, "drop", "garble"], [0.6, 0.2, 0.2])[0] for _ in range(3)]
        b.port.faults = list(script)
        expected.append(None in script)
        try:
            b.link.send_target(mid())
            outcomes.append(True)
        except D.LinkError:
            outcomes.append(False)
        b.port.faults = []
    assert outcomes == expected
    assert sum(outcomes) >= 36 and b.link.state().connected
