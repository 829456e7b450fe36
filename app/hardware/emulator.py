"""A controller emulator that behaves like the firmware (``PROTOCOL.md``) on a pseudo-terminal.

    python -m app.hardware.emulator --robot 5r [--link /tmp/parolab-5r] [--drop 0.1]

The first line on stdout is ``PTY <path>`` (the slave end, to be opened by the host like a
serial port). Later stdout lines are events (``EVENT WATCHDOG 301.2ms`` ...). Lines on stdin
change the fault injection at run time: ``drop P``, ``delay S``, ``garble P`` (P a
probability, S seconds), ``mute``/``unmute`` (drop every reply), ``jolt I Q`` (joint I's
measured position jumps to Q, as after a slipping coupling), ``quit``.

Joint names and limits come from ``robots/`` (the default geometry of the robot); each
joint is a first-order actuator (velocity follows the PID output with time constant
``tau``) whose set-point ramps to the target at ``vmax`` (``app/hardware/profile.py``, or a
full stroke in ``--stroke-time``), with the firmware's PID, anti-windup and duty limit.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import select
import signal
import sys
import time
import tty
from dataclasses import dataclass, field

from app.hardware import protocol as P

TICK_S = 0.002  #: physics and watchdog period (the firmware loop runs at 500 Hz too)
RANGE_MARGIN = 0.02  #: measured position may leave the limits by 2 % of the range


@dataclass
class Joint:
    name: str
    lo: float
    hi: float
    vmax: float
    kp: float = 20.0
    ki: float = 0.0
    kd: float = 0.0
    q: float = 0.0  #: measured position
    v: float = 0.0  #: actuator velocity
    target: float = 0.0
    setpoint: float = 0.0  #: ramped towards target at vmax
    integral: float = 0.0
    last_error: float = 0.0


@dataclass
class Controller:
    """The firmware's state machine in Python: ``handle`` one line, ``step`` the physics."""

    robot: str
    joints: list[Joint]
    tau: float = 0.02
    armed: bool = False
    fault: str = "BOOT"
    last_frame: float = field(default_factory=time.monotonic)
    events: list[str] = field(default_factory=list)

    @classmethod
    def for_robot(
        cls, kind: str, stroke_time: float | None = None, tau: float = 0.02, preset: str | None = None
    ) -> Controller:
        """Joints, limits, home and gains as the firmware's ``robot_config.h`` (``profile``);
        ``stroke_time`` (s) overrides vmax with range / stroke_time."""
        from app.hardware.profile import profile

        joints = []
        for j in profile(kind, preset):
            vmax = j.vmax if stroke_time is None else (j.hi - j.lo) / stroke_time
            joints.append(
                Joint(j.name, j.lo, j.hi, vmax, j.kp, j.ki, j.kd, q=j.home, target=j.home, setpoint=j.home)
            )
        return cls(robot=kind, joints=joints, tau=tau)

    # -- protocol -----------------------------------------------------------------------

    def handle(self, line: bytes, now: float) -> bytes:
        """The reply to one request line (always exactly one line)."""
        try:
            f = P.parse(line)
        except P.ProtocolError as exc:
            return P.frame("-", "ERR", exc.code)
        if f.seq == "-":
            return P.frame("-", "ERR", "ARGS", "seq")
        self.last_frame = now
        try:
            data = self._dispatch(f.verb, f.args)
        except _Refused as exc:
            return P.frame(f.seq, "ERR", *exc.args)
        return P.frame(f.seq, "OK", *data)

    def _dispatch(self, verb: str, args: tuple[str, ...]) -> tuple[object, ...]:
        n = len(self.joints)
        if verb == "HELLO":
            _nargs(args, 0)
            return ("PAROLAB", P.VERSION, self.robot, n)
        if verb == "PING":
            _nargs(args, 0)
            return ()
        if verb == "LIM":
            _nargs(args, 1)
            j = self.joints[i := self._index(args[0])]
            return (i, j.name, j.lo, j.hi, j.vmax)
        if verb == "STATE":
            _nargs(args, 0)
            return (
                int(self.armed),
                self.fault,
                *(j.q for j in self.joints),
                *(j.target for j in self.joints),
            )
        if verb == "STOP":
            _nargs(args, 0)
            self.stop("STOP")
            return ()
        if verb == "ARM":
            _nargs(args, 0)
            for j in self.joints:
                j.target = j.setpoint = j.q
                j.integral = j.last_error = 0.0
            self.armed, self.fault = True, "NONE"
            return ()
        if verb == "TGT":
            _nargs(args, n)
            values = [_num(a) for a in args]
            for i, (j, v) in enumerate(zip(self.joints, values, strict=True)):
                if not j.lo <= v <= j.hi:
                    raise _Refused("LIMIT", i)
            if not self.armed:
                raise _Refused("STOPPED", self.fault)
            for j, v in zip(self.joints, values, strict=True):
                j.target = v
            return ()
        if verb == "PID":
            if len(args) not in (1, 4):
                raise _Refused("ARGS", "count")
            j = self.joints[i := self._index(args[0])]
            if len(args) == 4:
                gains = [_num(a) for a in args[1:]]
                if any(g < 0 for g in gains):
                    raise _Refused("ARGS", "negative")
                from app.hardware.profile import GAIN_BOUNDS

                # as the firmware: refused on the controller even when the host's check is skipped
                if not all(g <= GAIN_BOUNDS[k][1] for g, k in zip(gains, ("kp", "ki", "kd"), strict=True)):
                    raise _Refused("ARGS", "bounds")
                j.kp, j.ki, j.kd = gains
                j.integral = 0.0
            return (i, j.kp, j.ki, j.kd)
        raise _Refused("VERB")

    def _index(self, text: str) -> int:
        if not text.isdigit():
            raise _Refused("ARGS", "index")
        i = int(text)
        if i >= len(self.joints):
            raise _Refused("INDEX", i)
        return i

    # -- safety and physics -------------------------------------------------------------

    def stop(self, fault: str) -> None:
        if self.armed:
            self.events.append(f"STOPPED {fault}")
        self.armed = False
        self.fault = fault
        for j in self.joints:
            j.v = 0.0
            j.integral = 0.0

    def step(self, dt: float, now: float) -> None:
        if self.armed and now - self.last_frame > P.WATCHDOG_S:
            self.events.append(f"WATCHDOG {1000 * (now - self.last_frame):.1f}ms")
            self.stop("WATCHDOG")
        if not self.armed:
            return
        for i, j in enumerate(self.joints):
            step = j.vmax * dt
            j.setpoint += max(-step, min(step, j.target - j.setpoint))
            e = j.setpoint - j.q
            j.integral += e * dt
            if j.ki > 0:  # anti-windup, as the firmware
                imax = 1.5 * j.vmax / j.ki
                j.integral = max(-imax, min(imax, j.integral))
            u = j.kp * e + j.ki * j.integral + j.kd * (e - j.last_error) / dt
            j.last_error = e
            u = max(-1.5 * j.vmax, min(1.5 * j.vmax, u))
            j.v += (u - j.v) * (1.0 - math.exp(-dt / self.tau))
            j.q += j.v * dt
            margin = RANGE_MARGIN * (j.hi - j.lo)
            if not j.lo - margin <= j.q <= j.hi + margin:
                self.stop(f"RANGE{i}")
                return


class _Refused(Exception):
    pass


def _nargs(args: tuple[str, ...], n: int) -> None:
    if len(args) != n:
        raise _Refused("ARGS", "count")


def _num(text: str) -> float:
    try:
        return P.parse_float(text)
    except ValueError:
        raise _Refused("ARGS", "number") from None


@dataclass
class Faults:
    drop: float = 0.0
    delay: float = 0.0
    garble: float = 0.0
    mute: bool = False

    def apply(self, line: str) -> None:
        """Change one setting from a stdin line (``drop 0.5``, ``mute``, ...)."""
        words = line.split()
        if words == ["mute"]:
            self.mute = True
        elif words == ["unmute"]:
            self.mute = False
        elif len(words) == 2 and words[0] in ("drop", "delay", "garble"):
            setattr(self, words[0], float(words[1]))
        else:
            raise ValueError(f"unknown fault command {line!r}")


def jolt(ctl: Controller, line: str) -> None:
    """``jolt I Q``: joint I's measured position becomes Q (the RANGE stop's test input)."""
    words = line.split()
    try:
        ctl.joints[int(words[1])].q = float(words[2])
    except (IndexError, ValueError) as exc:
        raise ValueError(f"expected 'jolt INDEX POSITION', got {line!r}") from exc


def garble(reply: bytes, rng: random.Random) -> bytes:
    """Flip one bit of one payload byte (the newline stays, so framing survives)."""
    b = bytearray(reply)
    i = rng.randrange(len(b) - 1)
    b[i] ^= 1 << rng.randrange(7)
    if b[i] == ord("\n"):
        b[i] = ord("#")
    return bytes(b)


def serve(ctl: Controller, faults: Faults, link: str | None, seed: int) -> None:
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    if link:
        tmp = f"{link}.tmp{os.getpid()}"
        os.symlink(path, tmp)
        os.replace(tmp, link)
    print(f"PTY {path}", flush=True)
    rng = random.Random(seed)
    buf = b""
    pending: list[tuple[float, bytes]] = []  # delayed replies (due time, bytes)
    last = time.monotonic()
    stdin = sys.stdin.fileno()
    stdin_open = True
    cmds = b""
    try:
        while True:
            now = time.monotonic()
            timeout = TICK_S
            if pending:
                timeout = max(0.0, min(timeout, pending[0][0] - now))
            fds = [master] + ([stdin] if stdin_open else [])
            ready, _, _ = select.select(fds, [], [], timeout)
            now = time.monotonic()
            # physics and watchdog first: a frame that arrives while this process was not
            # scheduled must not feed a watchdog that should already have fired
            while now - last >= TICK_S:
                last += TICK_S
                ctl.step(TICK_S, last)
            if stdin in ready:
                chunk = os.read(stdin, 1024)
                stdin_open = bool(chunk)  # closed stdin: keep serving without control
                cmds += chunk
                while b"\n" in cmds:
                    cmd, cmds = cmds.split(b"\n", 1)
                    if cmd.strip() == b"quit":
                        return
                    try:
                        if cmd.startswith(b"jolt "):
                            jolt(ctl, cmd.decode(errors="replace"))
                        else:
                            faults.apply(cmd.decode(errors="replace"))
                    except ValueError as exc:
                        print(f"EVENT ERROR {exc}", flush=True)
            if master in ready:
                buf += os.read(master, 4096)
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    reply = ctl.handle(line, now)
                    if faults.mute or rng.random() < faults.drop:
                        continue
                    if rng.random() < faults.garble:
                        reply = garble(reply, rng)
                    pending.append((now + faults.delay, reply))
                if len(buf) > P.MAX_LINE:
                    buf = b""
                    pending.append((now + faults.delay, P.frame("-", "ERR", "LONG")))
            while pending and pending[0][0] <= now:
                os.write(master, pending.pop(0)[1])
            for e in ctl.events:
                print(f"EVENT {e}", flush=True)
            ctl.events.clear()
    finally:
        if link and os.path.islink(link) and os.readlink(link) == path:
            os.unlink(link)
        os.close(master)
        os.close(slave)


def main(argv: list[str] | None = None) -> None:
    import robots

    ap = argparse.ArgumentParser(prog="python -m app.hardware.emulator", description=__doc__)
    ap.add_argument("--robot", required=True, help=f"robot kind, one of {sorted(robots.REGISTRY)}")
    ap.add_argument("--preset", help="geometry preset the robot is built to (default: as the firmware)")
    ap.add_argument("--link", help="also make this path a symlink to the pty (stable across restarts)")
    ap.add_argument(
        "--stroke-time", type=float, default=None, help="seconds for a full stroke (default: profile vmax)"
    )
    ap.add_argument("--tau", type=float, default=0.02, help="actuator time constant, s")
    ap.add_argument("--drop", type=float, default=0.0, help="probability of dropping a reply")
    ap.add_argument("--delay", type=float, default=0.0, help="delay of every reply, s")
    ap.add_argument("--garble", type=float, default=0.0, help="probability of garbling a reply")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if a.robot not in robots.REGISTRY:
        ap.error(f"--robot: unknown robot {a.robot!r}; known: {sorted(robots.REGISTRY)}")
    if (a.stroke_time is not None and a.stroke_time <= 0) or a.tau <= 0:
        ap.error("--stroke-time and --tau must be positive")
    try:
        ctl = Controller.for_robot(a.robot, stroke_time=a.stroke_time, tau=a.tau, preset=a.preset)
    except KeyError as exc:
        ap.error(f"--preset: {exc}")
    # SIGTERM unwinds like Ctrl-C, so the --link symlink is removed: a host still retrying it
    # must not reach whichever process reuses the pty number
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        serve(ctl, Faults(a.drop, a.delay, a.garble), a.link, a.seed)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
