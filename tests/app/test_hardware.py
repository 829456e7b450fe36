"""The controller protocol, the controllers on a real pty, the driver and the REST API.

These tests talk to ``python -m app.hardware.emulator`` (or the firmware's host and AVR builds)
through a real pseudo-terminal, as the server would talk to the Arduino. Exact timings (lease
expiry, disconnect detection, retries) are checked on a fake clock in ``test_hardware_link.py``;
here real time only bounds waits from above, or is a lower bound a sleep guarantees.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import serial
from childproc import LineReader
from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.hardware import protocol as P
from app.hardware.profile import hardware_preset
from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "s3cret-token-0123456789"  # the server refuses tokens under 16 characters
AUTH = {"Authorization": f"Bearer {TOKEN}"}
#: the richest registered robot drives the API tests (hyrecro once it lands, else any)
KIND = next((k for k in ("hyrecro", "5r") if k in robots.REGISTRY), next(iter(robots.REGISTRY)))


class Emulator:
    """A controller process (the Python emulator, or the firmware built for the host) on a
    pty; ``link`` is a stable symlink to its pty."""

    def __init__(self, link: Path, kind: str = KIND, *args: str, command: list[str] | None = None) -> None:
        self.link = link
        cmd = command or [sys.executable, "-m", "app.hardware.emulator", "--robot", kind]
        self.proc = subprocess.Popen(
            [*cmd, "--link", str(link), *args],
            cwd=ROOT,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        self.out = LineReader(self.proc)
        try:  # simavr logs its loader first
            banner = self.out.wait_for(lambda line: line.startswith("PTY /dev/"), 60.0)
        except AssertionError:
            self.kill()
            raise
        self.pty = banner.split(" ", 1)[1].strip()

    @property
    def lines(self) -> list[str]:
        return [line.strip() for line in self.out.lines]

    def control(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def kill(self) -> None:
        """SIGTERM (the process removes its link), SIGKILL if it lingers."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(3)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


@pytest.fixture
def emulator(tmp_path):
    emus: list[Emulator] = []

    def start(*args: str, kind: str = KIND, command: list[str] | None = None) -> Emulator:
        emu = Emulator(tmp_path / "robot", kind, *args, command=command)
        emus.append(emu)
        return emu

    yield start
    for e in emus:
        e.kill()


@pytest.fixture(scope="session")
def firmware_sim(tmp_path_factory) -> Path:
    """The firmware's controller.cpp/protocol.cpp built for the host with KIND's config.
    Skipped only without a host C++ compiler: a compiler error (``-Werror``) fails the tests."""
    from app.hardware.build import build_host_sim

    if shutil.which("g++") is None and shutil.which("c++") is None:
        pytest.skip("no host C++ compiler (Debian: g++)")
    return build_host_sim(KIND, tmp_path_factory.mktemp("firmware-sim"))


@pytest.fixture(scope="session")
def simavr_firmware(tmp_path_factory) -> list[str]:
    """The AVR build of the firmware for KIND in simavr (ATmega2560, UART0 on a pty)."""
    from app.hardware import build

    why = build.missing_avr_tools() or build.missing_simavr()
    if why:
        pytest.skip(f"cannot run the firmware in simavr: {why}")
    out = tmp_path_factory.mktemp("firmware-avr")
    elf = build.build_avr(KIND, out).elf
    runner = build.build_simavr_runner(out)
    adc = ",".join(str(mv) for mv in build.pot_millivolts(KIND))
    return [str(runner), str(elf), *(["--adc", adc] if adc else [])]


@pytest.fixture(params=["emulator", "firmware", "simavr"])
def controller(request, emulator):
    """Each implementation of the controller on a pty: the Python emulator, the firmware's
    controller built for the host (with a simulated plant), and the AVR build in simavr
    (no plant: its joints do not move)."""
    if request.param == "emulator":
        return emulator()
    if request.param == "firmware":
        return emulator(command=[str(request.getfixturevalue("firmware_sim"))])
    return emulator(command=request.getfixturevalue("simavr_firmware"))


class Raw:
    """A bare host on the pty: send one request, read one reply."""

    def __init__(self, path: str) -> None:
        self.port = serial.serial_for_url(path, baudrate=P.BAUD, timeout=5.0, exclusive=True)
        self.seq = 0

    def raw(self, data: bytes) -> bytes:
        self.port.write(data)
        return self.port.readline()

    def ask(self, verb: str, *args: object) -> P.Frame:
        """One request; a late reply to an earlier one (slow simavr on a busy box) is skipped,
        as the driver does."""
        self.seq = (self.seq + 1) % 256
        f = P.parse(self.raw(P.frame(self.seq, verb, *args)))
        while f.seq != str(self.seq) and f.seq != "-":
            f = P.parse(self.port.readline())
        assert f.seq == str(self.seq), f
        return f

    def close(self) -> None:
        self.port.close()


def limits_of(kind: str) -> list[robots.JointSpec]:
    """The joints of the real robot: the preset it is built to (HyReCRo: prototype-8.1)."""
    r = robots.get(kind)
    return list(r.joint_specs(r.presets[hardware_preset(kind)]))


# ----------------------------------------------------------------------------- protocol


def test_frame_roundtrip_and_checksum():
    line = P.frame(12, "TGT", 0.5, -1e-3, 7)
    assert line.endswith(b"\n") and b"*" in line
    f = P.parse(line)
    assert (f.seq, f.verb, f.args) == ("12", "TGT", ("0.5", "-0.001", "7"))
    body = line[: line.rindex(b"*")]
    for i in range(len(body)):
        bad = bytearray(line)
        bad[i] ^= 0x04
        with pytest.raises(P.ProtocolError):
            P.parse(bytes(bad))
    with pytest.raises(P.ProtocolError, match="LONG"):
        P.parse(b"1 PING " + b"x" * P.MAX_LINE)


def _xor(data: bytes) -> int:
    """The checksum of protocol v1 (XOR of the bytes), to show what it missed."""
    c = 0
    for b in data:
        c ^= b
    return c


def _swapped(line: bytes, i: int, j: int) -> bytes:
    b = bytearray(line)
    b[i], b[j] = b[j], b[i]
    return bytes(b)


def test_checksum_is_crc8_and_catches_swapped_bytes():
    assert P.crc8(b"123456789") == 0xF4  # the check value of CRC-8/SMBUS
    assert P.checksum("") == "00" and P.checksum("7 HELLO") == f"{P.crc8(b'7 HELLO'):02X}"
    line = P.frame(12, "TGT", 0.5, -1.25, 7)
    body = line[: line.rindex(b"*")]
    swaps = [(i, j) for i in range(len(body)) for j in range(i + 1, len(body)) if body[i] != body[j]]
    assert len(swaps) > 100
    for i, j in swaps:
        bad = _swapped(line, i, j)
        assert _xor(bad[: len(body)]) == _xor(body)  # v1 would have accepted it
        with pytest.raises(P.ProtocolError, match="CSUM"):
            P.parse(bad)
    # every swap of two different ASCII bytes up to 126 positions apart changes the CRC: it
    # is linear, so a swap is missed only if the CRC of its error pattern d 0..0 d is 0
    for k in range(1, 127):
        gap = bytes(k - 1)
        assert all(P.crc8(bytes([d]) + gap + bytes([d])) != 0 for d in range(1, 128)), k
    assert P.crc8(bytes([1]) + bytes(126) + bytes([1])) == 0  # 127 apart: the documented blind spot


def test_protocol_document_examples_have_right_checksums():
    doc = (ROOT / "app/hardware/PROTOCOL.md").read_text()
    examples = re.findall(r"^(?:host|controller):\s+(.+)$", doc, flags=re.M)
    assert len(examples) >= 6
    for ex in examples:
        P.parse(ex)  # raises on a wrong checksum


# ----------------------------------------------------------------------------- emulator


@pytest.mark.parametrize("kind", sorted(robots.REGISTRY))
def test_emulator_reports_the_registry_joints(kind):
    """In process for every robot (the pty path is exercised by every other test)."""
    from app.hardware.emulator import Controller

    ctl = Controller.for_robot(kind)
    seq = iter(range(1, 256))

    def ask(verb: str, *args: object) -> P.Frame:
        s = next(seq)
        f = P.parse(ctl.handle(P.frame(s, verb, *args), time.monotonic()))
        assert f.seq == str(s)
        return f

    specs = limits_of(kind)
    assert ask("HELLO").args == ("PAROLAB", "2", kind, str(len(specs)))
    for i, s in enumerate(specs):
        r = ask("LIM", i).args
        assert r[1] == s.name
        assert float(r[2]) == pytest.approx(s.min, rel=1e-6)
        assert float(r[3]) == pytest.approx(s.max, rel=1e-6)
    assert ask("LIM", len(specs)).args == ("INDEX", str(len(specs)))
    st = ask("STATE").args
    assert len(st) == 2 + 2 * len(specs) and len(P.frame(255, "OK", *st)) <= P.MAX_LINE


def test_controller_safety_boot_limits_watchdog(controller, request):
    emu = controller
    h = Raw(emu.pty)
    specs = limits_of(KIND)
    n = len(specs)
    try:
        st = h.ask("STATE").args
        assert st[:2] == ("0", "BOOT")  # boots stopped
        mid = [0.5 * (s.min + s.max) for s in specs]
        r = h.ask("TGT", *mid)
        assert (r.verb, r.args) == ("ERR", ("STOPPED", "BOOT"))
        assert h.ask("ARM").verb == "OK"
        q0 = [float(v) for v in h.ask("STATE").args[2 : 2 + n]]
        # one joint beyond its limit: refused as a whole, no target changes
        bad = list(mid)
        bad[n - 1] = specs[n - 1].max + 0.1 * (specs[n - 1].max - specs[n - 1].min)
        r = h.ask("TGT", *bad)
        assert (r.verb, r.args) == ("ERR", ("LIMIT", str(n - 1)))
        targets = [float(v) for v in h.ask("STATE").args[2 + n :]]
        assert targets == pytest.approx(q0, abs=1e-6)
        # protocol errors: each answered, none moves anything
        assert P.parse(h.raw(b"5 STATE*00\n")).args == ("CSUM",)
        swapped = _swapped(P.frame(6, "STATE"), 2, 3)  # "6 TSATE*CK": the XOR is unchanged
        assert P.parse(h.raw(swapped)).args == ("CSUM",)
        assert P.parse(h.raw(b"no checksum at all\n")).args == ("CSUM",)
        assert h.ask("FLY").args == ("VERB",)
        assert h.ask("TGT", "1").args == ("ARGS", "count")
        assert h.ask("TGT", *(["nan"] * n)).args == ("ARGS", "number")
        assert P.parse(h.raw(b"x" * 300 + b"\n")).args == ("LONG",)
        assert h.ask("PID", 0, 1, -2, 0).args == ("ARGS", "negative")
        # gains above the protective bounds are refused by the controller itself (the host's
        # check may be bypassed); the gains in force stay as they were
        gains = h.ask("PID", 0).args
        for kp, ki, kd in ((100.5, 0, 0), (1000000, 0, 0), (1, 500.5, 0), (1, 0, 0.06)):
            assert h.ask("PID", 0, kp, ki, kd).args == ("ARGS", "bounds"), (kp, ki, kd)
        assert h.ask("PID", 0).args == gains
        at_bounds = h.ask("PID", 0, 100, 500, 0.05).args
        assert [float(v) for v in at_bounds[1:]] == pytest.approx([100, 500, 0.05])
        assert h.ask("PID", 0, *gains[1:]).verb == "OK"
        # watchdog: 200 ms of silence is tolerated. The silence the controller sees is at
        # most the time from sending the first request to receiving the second reply; on a
        # loaded machine that can exceed 300 ms, so try until one gap stayed below 280 ms.
        impl = request.node.callspec.params["controller"]
        for _ in range(20):
            t0 = time.monotonic()
            assert h.ask("STATE").args[:2] == ("1", "NONE")
            time.sleep(0.2)
            st = h.ask("STATE").args[:2]
            if time.monotonic() - t0 < 0.28:
                assert st == ("1", "NONE"), st
                break
            h.ask("ARM")  # too slow to count: re-arm and try again
        else:
            raise AssertionError("no 200 ms gap under 280 ms in 20 tries")
        # simavr keeps AVR time, which lags wall time when the machine is busy
        time.sleep(5.0 if impl == "simavr" else 0.33)
        st = h.ask("STATE").args
        assert st[:2] == ("0", "WATCHDOG"), st
        if impl != "simavr":  # the emulator and the host build report the latency (the AVR cannot)
            ev = emu.out.wait_for(lambda line: line.startswith("EVENT WATCHDOG"), 10.0)
            latency_ms = float(ev.split()[2].removesuffix("ms"))
            # both stamp control ticks (2 ms) with their own simulated time: the stop comes on
            # the first tick more than 300 ms after the last frame, however late it ran (printed
            # to 0.1 ms, so 300.04 ms reads "300.0ms")
            assert 300.0 <= latency_ms <= 303.0, latency_ms
        assert h.ask("TGT", *mid).args == ("STOPPED", "WATCHDOG")  # latched
        assert h.ask("ARM").verb == "OK"
        assert h.ask("TGT", *mid).verb == "OK"
    finally:
        h.close()


@pytest.mark.parametrize("impl", ["emulator", "firmware"])
def test_controller_motion_is_rate_limited_and_converges(impl, request, emulator):
    if impl == "emulator":
        controller = emulator()
    else:
        controller = emulator(command=[str(request.getfixturevalue("firmware_sim"))])
    h = Raw(controller.pty)
    specs = limits_of(KIND)
    n = len(specs)
    try:
        vmax = [float(h.ask("LIM", i).args[4]) for i in range(n)]
        h.ask("ARM")
        t_q0 = time.monotonic()
        q0 = [float(v) for v in h.ask("STATE").args[2 : 2 + n]]
        # move every joint towards its middle by 0.8 s worth of vmax (or less)
        goal = []
        for s, q, v in zip(specs, q0, vmax, strict=True):
            d = min(0.25 * (s.max - s.min), 0.8 * v)
            goal.append(q + d if q < 0.5 * (s.min + s.max) else q - d)
        assert h.ask("TGT", *goal).verb == "OK"
        # each sample is bracketed by the time its request was sent and its reply read: the
        # controller measured it somewhere in between, so a load spike only loosens the check
        path = [(t_q0, t_q0, q0)]  # at rest until the target is sent

        def sample() -> list[float]:
            ts = time.monotonic()
            q = [float(v) for v in h.ask("STATE").args[2 : 2 + n]]
            path.append((ts, time.monotonic(), q))
            return q

        def arrived(q: list[float]) -> bool:
            return all(
                abs(qi - gi) <= 0.01 * (s.max - s.min) + 1e-3
                for qi, gi, s in zip(q, goal, specs, strict=True)
            )

        deadline = time.monotonic() + 20.0
        while not arrived(sample()):  # converges in about 0.9 s; 20 s bounds a stuck one
            assert time.monotonic() < deadline, (goal, path[-1])
            time.sleep(0.02)
        for _ in range(10):  # and stays there
            assert arrived(sample()), (goal, path[-1])
            time.sleep(0.02)
        for i in range(n):
            # velocity limit: between two samples the joint moves at most vmax times the
            # longest time that can separate them, plus the PID's tracking lag (vmax / kp =
            # 0.05 vmax) changing at both ends
            for a, (ta, _, qa) in enumerate(path):
                for _, tb, qb in path[a + 1 :]:
                    assert abs(qb[i] - qa[i]) <= vmax[i] * (tb - ta) + 0.1 * vmax[i], (i, ta, tb)
        # a stop takes effect at once: the joints freeze
        assert h.ask("TGT", *q0).verb == "OK"
        time.sleep(0.1)
        h.ask("STOP")
        frozen = [float(v) for v in h.ask("STATE").args[2 : 2 + n]]
        time.sleep(0.2)
        after = [float(v) for v in h.ask("STATE").args[2 : 2 + n]]
        for i in range(n):  # the measurement lags one 2 ms control period
            assert after[i] == pytest.approx(frozen[i], abs=1.5 * vmax[i] * 0.004 + 1e-4)
    finally:
        h.close()


@pytest.mark.parametrize("impl", ["emulator", "firmware"])
def test_range_fault_stops_and_latches(impl, request, emulator):
    """A measured position more than 2 % of the range outside the limits stops the controller
    (fault RANGE<i>) and stays latched when the joint comes back, until re-armed. The AVR
    build's pots read 0..1023 over exactly the limits, so only these two can leave them."""
    command = None if impl == "emulator" else [str(request.getfixturevalue("firmware_sim"))]
    emu = emulator(command=command)
    h = Raw(emu.pty)
    specs = limits_of(KIND)
    n = len(specs)
    try:
        assert h.ask("ARM").verb == "OK"
        for j in (0, n - 1):
            assert h.ask("PID", j, 0, 0, 0).verb == "OK"  # no feedback: a jolted joint stays put
        span = [s.max - s.min for s in specs]

        def measured_after_jolt(j: int, q: float) -> tuple[str, ...]:
            emu.control(f"jolt {j} {q!r}")
            deadline = time.monotonic() + 10.0
            while True:
                st = h.ask("STATE").args
                if abs(float(st[2 + j]) - q) < 1e-3 * span[j]:
                    return st
                assert time.monotonic() < deadline, (j, q, st)
                time.sleep(0.01)

        # 1.5 % outside either limit is tolerated
        assert measured_after_jolt(n - 1, specs[n - 1].max + 0.015 * span[n - 1])[:2] == ("1", "NONE")
        assert measured_after_jolt(0, specs[0].min - 0.015 * span[0])[:2] == ("1", "NONE")
        time.sleep(0.05)
        assert h.ask("STATE").args[:2] == ("1", "NONE")
        # 2.5 % below the minimum stops at once (the next 2 ms tick)
        measured_after_jolt(0, specs[0].min - 0.025 * span[0])
        time.sleep(0.01)
        assert h.ask("STATE").args[:2] == ("0", "RANGE0")
        # latched: back inside, still stopped and refusing targets until re-armed
        mid = [0.5 * (s.min + s.max) for s in specs]
        measured_after_jolt(0, mid[0])
        measured_after_jolt(n - 1, mid[n - 1])
        assert h.ask("STATE").args[:2] == ("0", "RANGE0")
        assert h.ask("TGT", *mid).args == ("STOPPED", "RANGE0")
        assert h.ask("ARM").verb == "OK"
        assert h.ask("TGT", *mid).verb == "OK"
        # and the last joint, above its maximum, reports its own index
        measured_after_jolt(n - 1, specs[n - 1].max + 0.025 * span[n - 1])
        time.sleep(0.01)
        assert h.ask("STATE").args[:2] == ("0", f"RANGE{n - 1}")
    finally:
        h.close()


def test_emulator_range_fault_in_process():
    """The emulator's state machine alone: the stop comes on the first step outside the
    margin, with the index of the joint."""
    from app.hardware.emulator import RANGE_MARGIN, Controller

    ctl = Controller.for_robot(KIND)
    ctl.handle(P.frame(1, "ARM"), 0.0)
    j = ctl.joints[-1]
    for jj in ctl.joints:
        jj.kp = jj.ki = jj.kd = 0.0
    j.q = j.hi + 0.99 * RANGE_MARGIN * (j.hi - j.lo)
    ctl.step(0.002, 0.002)
    assert ctl.armed and ctl.fault == "NONE"
    j.q = j.hi + 1.01 * RANGE_MARGIN * (j.hi - j.lo)
    ctl.step(0.002, 0.004)
    assert not ctl.armed and ctl.fault == f"RANGE{len(ctl.joints) - 1}"
    assert ctl.events[-1] == f"STOPPED RANGE{len(ctl.joints) - 1}"


# ----------------------------------------------------------------------------- API


def wait_for(predicate, timeout: float, step: float = 0.02) -> float:
    """Seconds until ``predicate()`` is true; fails after ``timeout``."""
    t0 = time.monotonic()
    while not predicate():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"not true within {timeout} s")
        time.sleep(step)
    return time.monotonic() - t0


@pytest.fixture(scope="module")
def shared_emulator(tmp_path_factory):
    """One emulator for the API tests that leave it running (each gets a fresh server, whose
    link stops the controller on connect); starting one costs ~1.5 s of CPU (numpy, scipy)."""
    emu = Emulator(tmp_path_factory.mktemp("shared") / "robot", KIND)
    yield emu
    emu.kill()


def _serve(emu: Emulator):
    app = create_app(Settings(hardware=[f"arm={emu.link}"], hardware_token=TOKEN))
    with TestClient(app) as client:
        client.emu = emu
        wait_for(lambda: client.get("/api/v1/hardware/arm/state").json()["connected"], 3.0)
        yield client
    app.state.hardware.close()


@pytest.fixture
def server(shared_emulator):
    yield from _serve(shared_emulator)


@pytest.fixture
def own_server(emulator):
    """A server with its own emulator, for tests that kill or mute it."""
    yield from _serve(emulator())


def lease(client: TestClient) -> dict[str, str]:
    r = client.post("/api/v1/hardware/arm/lease", headers=AUTH)
    assert r.status_code == 200, r.text
    return {**AUTH, "X-Parolab-Lease": r.json()["lease"]}


def renew(client: TestClient, h: dict[str, str]) -> dict[str, str]:
    """Take the lease again with the current one: renewed, or a new one if it ran out."""
    r = client.post("/api/v1/hardware/arm/lease", headers=h)
    assert r.status_code == 200, r.text
    return {**AUTH, "X-Parolab-Lease": r.json()["lease"]}


def mid_joints() -> dict[str, float]:
    return {s.name: s.min + 0.4 * (s.max - s.min) for s in limits_of(KIND)}


def test_list_and_state_readable_without_token(server):
    r = server.get("/api/v1/hardware")
    assert r.status_code == 200
    (hw,) = r.json()
    assert hw["id"] == "arm" and hw["robot"] == KIND and hw["connected"] and not hw["read_only"]
    assert hw["preset"] == hardware_preset(KIND)
    assert hw["port"].endswith("robot")
    st = server.get("/api/v1/hardware/arm/state").json()
    assert {"connected", "stopped", "joints", "target", "fault"} <= set(st)
    assert st["stopped"] and st["fault"] == "STOP"  # the driver stops a fresh connection
    assert list(st["joints"]) == [s.name for s in limits_of(KIND)]
    assert server.get("/api/v1/hardware/nope/state").status_code == 404


def test_control_needs_the_token(server):
    """Every control verb refuses a missing or wrong token (fewer than the 10 failures that
    throttle an address); the protective stop is open to every viewer, as in the lab."""
    bad = [{}, {"Authorization": "Bearer wrong"}, {"Authorization": TOKEN}, {"Authorization": "Basic x"}]
    for i, verb in enumerate(["lease", "heartbeat", "target", "arm", "pid"]):
        headers = bad[i % len(bad)]
        r = server.post(f"/api/v1/hardware/arm/{verb}", headers=headers, json={})
        assert r.status_code == 401, (verb, headers, r.text)
    r = server.delete("/api/v1/hardware/arm/lease")
    assert r.status_code == 401
    assert server.post("/api/v1/hardware/arm/stop").status_code == 200
    assert server.post("/api/v1/hardware/arm/lease", headers=AUTH).status_code == 200


def test_read_only_without_server_token(emulator):
    emu = emulator()
    app = create_app(Settings(hardware=[f"arm={emu.link}"], hardware_token=None))
    with TestClient(app) as client:
        assert client.get("/api/v1/hardware").json()[0]["read_only"] is True
        r = client.post("/api/v1/hardware/arm/lease", headers=AUTH)
        assert r.status_code == 401 and "read-only" in r.json()["detail"]
    app.state.hardware.close()


def test_lease_target_limits_stop_arm(server):
    base = "/api/v1/hardware/arm"
    q = mid_joints()
    # without the lease: 409
    assert server.post(f"{base}/target", headers=AUTH, json={"joints": q}).status_code == 409
    h = lease(server)
    assert server.post(f"{base}/arm", headers=h).status_code == 200
    before = server.get(f"{base}/state").json()["target"]
    # outside the limits: 422 naming the joint, nothing moves
    name, spec = limits_of(KIND)[-1].name, limits_of(KIND)[-1]
    r = server.post(f"{base}/target", headers=h, json={"joints": {**q, name: spec.max + 1.0}})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "joints", name]
    r = server.post(f"{base}/target", headers=h, json={"joints": {**q, "bogus": 1.0}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "joints", "bogus"]
    pairs = ", ".join(f'"{k}": {"1e999" if k == name else v}' for k, v in q.items())
    body = "{" + f'"joints": {{{pairs}}}' + "}"
    r = server.post(f"{base}/target", headers={**h, "Content-Type": "application/json"}, content=body)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "joints", name]
    time.sleep(0.1)
    assert server.get(f"{base}/state").json()["target"] == before
    # a valid target moves the robot
    r = server.post(f"{base}/target", headers=h, json={"joints": q})
    assert r.status_code == 200, r.text
    assert server.get(f"{base}/state").json()["target"] == pytest.approx(q, rel=1e-6)
    # stop needs no lease, latches, and re-arming needs the lease holder
    r = server.post(f"{base}/stop", headers=AUTH)
    assert r.status_code == 200 and r.json()["ok"] and r.json()["state"]["stopped"]
    assert server.post(f"{base}/target", headers=h, json={"joints": q}).status_code == 409
    assert server.post(f"{base}/arm", headers=AUTH).status_code == 409
    assert server.post(f"{base}/arm", headers=h).status_code == 200
    assert server.post(f"{base}/target", headers=h, json={"joints": q}).status_code == 200


def test_pid_gains(server):
    base = "/api/v1/hardware/arm"
    h = lease(server)
    name = limits_of(KIND)[0].name
    original = server.get(f"{base}/pid").json()[name]
    r = server.post(f"{base}/pid", headers=h, json={"joint": name, "kp": 12.5, "ki": 0.5, "kd": 0.01})
    assert r.status_code == 200
    assert server.get(f"{base}/pid").json()[name] == {"kp": 12.5, "ki": 0.5, "kd": 0.01}
    assert server.post(f"{base}/pid", headers=h, json={"joint": name, **original}).status_code == 200
    r = server.post(f"{base}/pid", headers=h, json={"joint": name, "kp": -1, "ki": 0, "kd": 0})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "kp"]
    r = server.post(f"{base}/pid", headers=h, json={"joint": "nope", "kp": 1, "ki": 0, "kd": 0})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "joint"]


def test_lease_expiry_sends_stop(server):
    """Over REST on the real pty: an unrenewed lease expires and stops the controller. The
    exact expiry time is checked on a fake clock (test_hardware_link.py)."""
    base = "/api/v1/hardware/arm"
    h = lease(server)
    assert server.post(f"{base}/arm", headers=h).status_code == 200
    assert not server.get(f"{base}/state").json()["stopped"]
    t0 = time.monotonic()
    wait_for(lambda: server.get(f"{base}/state").json()["stopped"], 10.0)
    assert time.monotonic() - t0 >= 0.5  # not before the lease could have run out
    st = server.get(f"{base}/state").json()
    assert st["fault"] == "STOP" and not st["lease"]["held"]
    assert server.post(f"{base}/heartbeat", headers=h).status_code == 409


def test_lease_renewal_and_release_over_rest(server):
    base = "/api/v1/hardware/arm"
    h = lease(server)
    # taking the lease again with the current one renews it (same id); without it is refused
    r = server.post(f"{base}/lease", headers=h)
    assert r.status_code == 200 and r.json()["lease"] == h["X-Parolab-Lease"]
    assert r.json()["expires_in"] == pytest.approx(1.0)
    assert server.post(f"{base}/lease", headers=AUTH).status_code == 409
    r = server.post(f"{base}/heartbeat", headers=h)
    assert r.status_code == 200 and r.json()["expires_in"] == pytest.approx(1.0)
    assert server.post(f"{base}/arm", headers=h).status_code == 200
    assert not server.get(f"{base}/state").json()["stopped"]
    # releasing needs the holder's lease, and stops the controller
    other = {**AUTH, "X-Parolab-Lease": "someone-else"}
    assert server.delete(f"{base}/lease", headers=other).status_code == 409
    r = server.delete(f"{base}/lease", headers=h)
    assert r.status_code == 200 and r.json()["ok"]
    assert r.json()["state"]["stopped"] and r.json()["state"]["fault"] == "STOP"
    assert not r.json()["state"]["lease"]["held"]
    assert server.post(f"{base}/heartbeat", headers=h).status_code == 409
    assert server.post(f"{base}/arm", headers=h).status_code == 409
    # free for the next client at once
    r = server.post(f"{base}/lease", headers=AUTH)
    assert r.status_code == 200 and r.json()["lease"] != h["X-Parolab-Lease"]


def test_two_clients_compete_for_the_lease(server):
    base = "/api/v1/hardware/arm"
    results: list[int] = []
    barrier = threading.Barrier(2)

    def grab():
        barrier.wait()
        results.append(server.post(f"{base}/lease", headers=AUTH).status_code)

    threads = [threading.Thread(target=grab) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(results) == [200, 409]
    assert server.post(f"{base}/lease", headers=AUTH).status_code == 409
    time.sleep(1.1)  # the winner never sent a heartbeat: the lease is free again
    assert server.post(f"{base}/lease", headers=AUTH).status_code == 200


def test_disconnect_detected_and_reconnected(own_server, emulator):
    """The real-pty smoke test of a crash: detected, 503 while away, stopped when back. The
    detection times are checked on a fake clock (test_hardware_link.py)."""
    server = own_server
    base = "/api/v1/hardware/arm"
    h = lease(server)
    server.post(f"{base}/arm", headers=h)
    server.emu.proc.kill()  # a crash: SIGKILL, the stale link stays behind
    t_detect = wait_for(lambda: not server.get(f"{base}/state").json()["connected"], 10.0)
    h = renew(server, h)  # (a new one if it ran out while this machine was busy)
    assert server.post(f"{base}/target", headers=h, json={"joints": mid_joints()}).status_code == 503
    r = server.post(f"{base}/stop", headers=AUTH)
    assert r.status_code == 200 and r.json()["ok"] is False
    assert server.get("/api/v1/robots").status_code == 200  # the rest keeps serving
    emulator()  # same --link path
    t_back = wait_for(lambda: server.get(f"{base}/state").json()["connected"], 10.0)
    st = server.get(f"{base}/state").json()
    assert st["stopped"] and st["fault"] == "STOP", st  # never left armed after reconnecting
    print(f"disconnect detected in {t_detect:.2f} s, reconnected in {t_back:.2f} s")


def test_silent_controller_is_a_disconnection(own_server):
    server = own_server
    base = "/api/v1/hardware/arm"
    server.emu.control("mute")
    t = wait_for(lambda: not server.get(f"{base}/state").json()["connected"], 10.0)
    assert server.get("/api/v1/robots").status_code == 200
    server.emu.control("unmute")
    t_back = wait_for(lambda: server.get(f"{base}/state").json()["connected"], 10.0)
    print(f"silent controller detected in {t:.2f} s, back in {t_back:.2f} s")


def test_lossy_garbled_delayed_link_still_works(emulator):
    """The emulator's fault injection over a real pty: requests still get through. Which ones
    fail depends on how replies and polls interleave; the exact retry rule is checked on a
    scripted port (test_hardware_link.py), so this only needs most of them to succeed."""
    emu = emulator("--drop", "0.2", "--garble", "0.2", "--delay", "0.01", "--seed", "3")
    app = create_app(Settings(hardware=[f"arm={emu.link}"], hardware_token=TOKEN))
    base = "/api/v1/hardware/arm"
    with TestClient(app) as client:
        wait_for(lambda: client.get(f"{base}/state").json()["connected"], 10.0)
        ok = 0
        h = lease(client)
        for _ in range(10):
            h = renew(client, h)
            r1 = client.post(f"{base}/arm", headers=h)
            h = renew(client, h)  # retries can take ~0.3 s per request
            r2 = client.post(f"{base}/target", headers=h, json={"joints": mid_joints()})
            ok += r1.status_code == 200 and r2.status_code == 200
            assert r1.status_code in (200, 409, 503) and r2.status_code in (200, 409, 503), r2.text
        assert ok >= 3, ok  # each request fails with probability 0.4^3 = 6 %
        wait_for(lambda: client.get(f"{base}/state").json()["connected"], 10.0)
        seen = [line for line in emu.lines if line.startswith("EVENT")]
        assert not any(line.startswith("EVENT ERROR") for line in seen), seen
    app.state.hardware.close()


def test_bad_hardware_option_and_unreachable_port(tmp_path):
    with pytest.raises(ValueError, match="NAME=SERIAL_PORT"):
        create_app(Settings(hardware=["no-equals-sign"]))
    app = create_app(Settings(hardware=[f"ghost={tmp_path / 'absent'}"], hardware_token=TOKEN))
    with TestClient(app) as client:
        st = client.get("/api/v1/hardware/ghost/state").json()
        assert not st["connected"] and st["error"]
        assert client.post("/api/v1/hardware/ghost/stop", headers=AUTH).json()["ok"] is False
    app.state.hardware.close()
    assert os.path.exists(tmp_path)


def test_cli_hardware_options_and_read_only_banner(emulator):
    from app.__main__ import build_settings, parse_args

    args = parse_args(
        ["--hardware", "a=/dev/ttyACM0", "--hardware", "b=socket://h:7", "--camera", "http://c/m"]
    )
    st = build_settings(args)
    assert st.hardware == ["a=/dev/ttyACM0", "b=socket://h:7"] and st.camera == "http://c/m"
    with pytest.raises(SystemExit):
        parse_args(["--hardware", "no-port"])
    # end to end: the server says it is read-only, and lists the connected controller
    emu = emulator()
    port, lab_port = _free_port(), _free_port()
    env = {k: v for k, v in os.environ.items() if k != "PAROLAB_HARDWARE_TOKEN"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(port), "--lab-port", str(lab_port)]
        + ["--hardware", f"bench={emu.link}"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**env, "PYTHONUNBUFFERED": "1"},
    )
    try:
        out = LineReader(proc)
        out.wait_for(lambda line: "Press Ctrl-C" in line, 90.0)
        lines = list(out.lines)
        assert any("READ-ONLY" in line and "bench on" in line for line in lines), lines
        import json
        import urllib.request

        def listed() -> bool:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/hardware", timeout=5) as r:
                (hw,) = json.loads(r.read())
            return hw["id"] == "bench" and hw["connected"] and hw["read_only"]

        wait_for(listed, 10.0)
    finally:
        proc.terminate()
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
