"""A class on one server: N lab tabs (websocket clients speaking viser's protocol), each on a
robot of a realistic mix, each moving its first joint slider 5 times per second. A script,
not a test: prints the slider round trip (p50/p95/p99, from the send to the first frame
that reflects the value or a newer one), each client's p95 against the median, the server's
CPU and RSS, the memory per session and the memory after every tab has closed.

    .venv/bin/python tests/bench/bench_classroom.py [--clients 60] [--seconds 60] [--rate 5]
        [--levels 1,10,30,60] [--mix 2rpr-pr:20,5r:16,3rpr:16,stewart:4,hyrecro:4]
        [--profile FILE] [--per-robot N] [--lab-workers N] [--dump PREFIX]
        [--lockstep]

The lab runs in a child process on a free 127.0.0.1 port (stopped at the end). A frame
"reflects" value v when the IK tab's pose numbers it carries (sent with the robot drawing in
one batch) equal an FK solution (its real part) at the joints with v, to their 4 decimals; the expected
solutions are computed here before the run. Targets: p95 <= 150 ms, p99 <= 300 ms, every
client's p95 <= 2 x the median client's, <= 15 MB per session, RSS after closing within
10 % of the start. ``--profile FILE`` runs the server under cProfile (every thread, CPU time;
builds included: read the slider path under ``_on_joint_slider``) and writes its top
functions by own time to FILE (and the pstats data to FILE.prof). ``--per-robot N``
first runs N clients of each robot alone and prints the server CPU per slider move (CPU
seconds of the slider phase / moves sent: independent of the load while no move is
coalesced). ``--lab-workers N`` serves the tabs from N worker processes behind the one port.

The slider phase starts once every tab has its robot and the server has gone quiet (under 15 %
of a core for 0.5 s, at most 30 s: the tabs' opening work done; the wait is printed). Each
tab then sends its moves every 1/rate s from its own phase, drawn once per level (seeded, so
every run of a level uses the same phases): students do not move in step. ``--lockstep``
starts every tab at the same instant instead, so the server gets a burst of N moves at the
top of each period and the last move of each burst waits for the N - 1 before it: the worst
case, not a class. ``--dump PREFIX`` writes every round trip of each level to PREFIX.N.csv and
prints in which seconds of the run the slowest 1 % fell (a server-wide stall shows as a few
busy seconds, a slow robot as one robot).

The clients share the machine with the server, so their own CPU is printed too (the bench
process's CPU time over the slider phase). To keep it small, a tab that has found its slider
and pose numbers decompresses each frame but decodes (msgpack) only the frames that contain
one of its pose numbers' uuids or a localStorage read (which it answers): a frame without a
pose number cannot reflect a value, so the round trip (send -> first frame whose pose numbers
reflect the value) is the same, and every frame still counts in the bytes and frames received.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import itertools
import os
import socket
import statistics
import subprocess
import sys
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "app"))

import msgspec  # noqa: E402
import numpy as np  # noqa: E402
import psutil  # noqa: E402
import viser  # noqa: E402
import zstandard  # noqa: E402
from _viser_client import CAMERA, decode_batch  # noqa: E402
from websockets.asyncio.client import connect  # noqa: E402
from websockets.exceptions import ConnectionClosed  # noqa: E402

import robots  # noqa: E402

MIX = "2rpr-pr:20,5r:16,3rpr:16,stewart:4,hyrecro:4"
#: the server is quiet (done with the tabs' opening) below this fraction of a core
QUIET_CPU = 0.15
SETTLE_MAX_S = 30.0
#: distinct slider values a client cycles through (a triangle wave around home)
SWEEP = 40

SERVER = """
import sys, threading
{profile}
import tempfile
from app.lab.server import LabServer
from app.lab.workers import LabWorkers
from app.settings import Settings
if {workers} == 1:
    lab = LabServer("127.0.0.1", {port})
else:
    settings = Settings(data_dir=tempfile.mkdtemp(prefix="bench-classroom-"), lab_port={port})
    lab = LabWorkers("127.0.0.1", {port}, {workers}, settings=settings)
print("ready", flush=True)
for line in sys.stdin:  # "mark": the slider phase starts; "stop"
    if line.strip() != "mark":
        break
    print("marked", flush=True)
lab.stop()
{dump}
print("stopped", flush=True)
"""

PROFILE_ON = """
import cProfile, threading, time
_profs = []
def _trace(*a):  # each thread's CPU time (not wall time: a thread waiting for the GIL is idle)
    p = cProfile.Profile(time.thread_time); _profs.append(p); p.enable()
threading.setprofile(_trace)
"""
PROFILE_DUMP = """
import pstats, io
threading.setprofile(None)
stats = None
for p in _profs:  # create_stats() disables the profiler itself
    try:
        p.create_stats()
        stats = pstats.Stats(p) if stats is None else (stats.add(p) or stats)
    except Exception as exc:  # a thread's profile that cannot be read: say so, keep the rest
        print(f"profile of one thread skipped: {{exc!r}}", file=sys.stderr)
out = io.StringIO()
if stats is not None:
    stats.stream = out
    stats.sort_stats("tottime").print_stats(45)
    stats.sort_stats("cumulative").print_stats(45)
open({file!r}, "w").write(out.getvalue())
if stats is not None:
    stats.dump_stats({file!r} + ".prof")  # for pstats' callers/callees
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class Plan:
    """What one client does: its robot, the values it sends and the poses they give."""

    kind: str
    values: list[float]
    #: per value, the FK poses' real parts (rows) at the joints with that value
    poses: list[np.ndarray]

    @staticmethod
    def make(kind: str) -> Plan:
        r = robots.get(kind)
        g = r.default_geometry
        q0 = r.home(g)
        spec = r.joint_specs(g)[0]
        step = 10.0 ** -max(0, 3 - int(np.floor(np.log10(max(abs(spec.min), abs(spec.max), 1e-12)))))
        # consecutive values at least two slider steps apart: a value equal to the one before
        # (the Stewart's 4 % of its 0.45 m range in 20 steps of 1 mm rounded to 0 or 1 mm) is
        # no move, draws nothing new, and would count as a round trip of one move period
        amp = max(0.04 * (spec.max - spec.min), SWEEP * step)
        values, poses = [], []
        for k in range(SWEEP):
            tri = 1.0 - abs(2.0 * k / SWEEP - 1.0)  # 0 .. 1 .. 0
            v = round(float(np.clip(q0[0] + amp * (tri - 0.5), spec.min, spec.max)) / step) * step
            q = q0.copy()
            q[0] = v
            fk = r.fk(g, q)
            values.append(v)
            # every solution: a tab showing a complex mode draws (and shows) its real part
            poses.append(np.real(fk.pose).reshape(fk.count, -1))
        if any(u == v for u, v in zip(values, values[1:] + values[:1], strict=True)):
            raise RuntimeError(f"{kind}: the sweep repeats a slider value")
        return Plan(kind, values, poses)


@dataclass
class Client:
    plan: Plan
    #: seconds after the slider phase opens that this tab's first move is sent: a class's
    #: students do not move in step (0 for every tab with ``--lockstep``)
    offset: float = 0.0
    rtts: list[float] = field(default_factory=list)
    #: the send time (time.monotonic) of each round trip in ``rtts``, in the same order
    sent_at: list[float] = field(default_factory=list)
    switch_s: float = float("nan")
    error: str = ""
    bytes_in: int = 0
    frames_in: int = 0


class Phase:
    """The slider phase of a class: it starts once every tab has its GUI (or has failed) and
    ends when the last tab has its last answer; ``on_start``/``on_end`` run at those instants
    (the server's CPU time is read there, so builds and closes are not counted per move).
    Between the last tab's arrival and the start, ``settle`` is awaited (the server finishing
    the tabs' opening work)."""

    def __init__(
        self,
        tabs: int,
        on_start: Callable[[], None],
        on_end: Callable[[], None],
        settle: Callable[[], Awaitable[None]] | None = None,
    ) -> None:
        self.waiting, self.left = tabs, tabs
        self.on_start, self.on_end, self.settle = on_start, on_end, settle
        self.go = asyncio.Event()
        self._opening: asyncio.Task[None] | None = None
        self._done: set[int] = set()

    async def ready(self) -> None:
        self._arrive()
        await self.go.wait()

    def _arrive(self) -> None:
        self.waiting -= 1
        if self.waiting == 0 and self._opening is None:
            self._opening = asyncio.get_running_loop().create_task(self._open())

    async def _open(self) -> None:
        if self.settle is not None:
            await self.settle()
        self.on_start()
        self.go.set()

    def finished(self) -> None:
        """Called when a tab's drive ends (twice is once; a tab that failed before the
        phase started also releases the others)."""
        key = id(asyncio.current_task())
        if key in self._done:
            return
        self._done.add(key)
        if not self.go.is_set():
            self._arrive()
        self.left -= 1
        if self.left == 0:
            self.on_end()


class Tab:
    """One websocket tab: finds its widgets, switches robot, then drives its slider."""

    def __init__(self, port: int, client: Client, rate: float, seconds: float, phase: Phase) -> None:
        self.port, self.c, self.rate, self.seconds, self.phase = port, client, rate, seconds, phase
        self.names = robots.get(client.plan.kind).pose_names
        self.dropdown: str | None = None
        self.slider: str | None = None
        self.any_slider = False  #: the first tab's GUI has arrived
        self.pose_uuid: dict[str, str] = {}  # pose name -> uuid of its number box
        self.pose_val: dict[str, float] = {}
        self._needle_cache: list[bytes] | None = None
        self._zstd = zstandard.ZstdDecompressor()
        self.changed = asyncio.Event()
        self.sent: list[tuple[int, float]] = []  # (sweep index, send time)
        self.answered = 0  # sends before this index have their round trip
        robot = robots.get(client.plan.kind)
        self.spec_name = robot.joint_specs(robot.default_geometry)[0].name

    async def run(self) -> None:
        async with connect(
            f"ws://127.0.0.1:{self.port}",
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            max_size=None,
            open_timeout=120,
            ping_timeout=None,
        ) as ws:
            self.ws = ws
            reader = asyncio.create_task(self._read())
            await ws.send(msgspec.msgpack.encode(CAMERA))
            try:
                await self._drive()
            finally:
                reader.cancel()

    async def _wait(self, predicate: Any, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not predicate():
            left = end - time.monotonic()
            if left <= 0:
                return False
            self.changed.clear()
            try:
                await asyncio.wait_for(self.changed.wait(), left)
            except TimeoutError:
                return bool(predicate())
        return True

    async def _drive(self) -> None:
        ready = lambda: self.slider is not None and len(self.pose_uuid) == len(self.names)  # noqa: E731
        if not await self._wait(lambda: self.dropdown is not None and self.any_slider, 180):
            self.c.error = "no GUI"
            return
        t0 = time.monotonic()
        if self.c.plan.kind != self.default_kind:
            self.slider, self.pose_uuid, self.pose_val = None, {}, {}
            self._needle_cache = None
            await self._send_gui(self.dropdown, self.c.plan.kind)
            if not await self._wait(ready, 180):
                self.c.error = "robot switch timed out"
                return
        elif not await self._wait(ready, 60):
            self.c.error = "no pose numbers"
            return
        self.c.switch_s = time.monotonic() - t0
        await asyncio.sleep(0.5)
        await self.phase.ready()
        start = time.monotonic() + self.c.offset
        period = 1.0 / self.rate
        for n in itertools.count():
            at = start + n * period
            if at - start >= self.seconds:
                break
            await asyncio.sleep(max(0.0, at - time.monotonic()))
            k = (n + 1) % SWEEP  # index 0 is where the plan starts; first send moves
            self.sent.append((k, time.monotonic()))
            await self._send_gui(self.slider, self.c.plan.values[k])
        await self._wait(lambda: self.answered >= len(self.sent), 10.0)
        self.phase.finished()
        now = time.monotonic()
        self._answer(now, len(self.sent))  # unanswered: timed out

    async def _send_gui(self, uuid: str | None, value: Any) -> None:
        msg = {"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}}
        await self.ws.send(msgspec.msgpack.encode(msg))

    async def _read(self) -> None:
        try:
            async for data in self.ws:
                if not isinstance(data, bytes):
                    continue
                now = time.monotonic()
                self.c.bytes_in += len(data)
                self.c.frames_in += 1
                posed = False
                if self._needles and not self._relevant(data):
                    continue  # no pose number and no localStorage read: nothing to decode
                for m in decode_batch(data):
                    posed |= self._handle(m)
                if posed and len(self.pose_val) == len(self.names):
                    self._match(now)
                self.changed.set()
        except ConnectionClosed:
            pass

    @property
    def _needles(self) -> list[bytes]:
        """Once the tab has its slider and pose numbers: the byte strings a frame must contain
        to matter (a pose number's uuid, or a localStorage read to answer)."""
        if self.slider is None or len(self.pose_uuid) != len(self.names):
            return []
        if self._needle_cache is None:
            self._needle_cache = [u.encode() for u in self.pose_uuid.values()] + [
                b"LocalStorageGetItemRequest"
            ]
        return self._needle_cache

    def _relevant(self, data: bytes) -> bool:
        inner_len = int.from_bytes(data[0:8], "little")
        n = int.from_bytes(data[8:16], "little")
        inner = self._zstd.decompress(data[16 : 16 + n], max_output_size=inner_len)
        return any(needle in inner for needle in self._needles)

    @property
    def default_kind(self) -> str:
        return next(iter(robots.REGISTRY))

    def _handle(self, m: dict[str, Any]) -> bool:
        kind = m.get("type")
        if kind == "GuiDropdownMessage" and m["props"]["label"] == "Robot":
            self.dropdown = m["uuid"]
        elif kind == "GuiSliderMessage":
            self.any_slider = True
            if m["props"]["label"].startswith(self.spec_name + " ["):
                self.slider = m["uuid"]
        elif kind == "GuiNumberMessage" and m["props"]["label"] in self.names:
            self.pose_uuid[m["props"]["label"]] = m["uuid"]
            self.pose_val[m["props"]["label"]] = float(m["value"])
        elif kind == "GuiUpdateMessage" and "value" in m.get("updates", {}):
            for name, uuid in self.pose_uuid.items():
                if uuid == m["uuid"]:
                    self.pose_val[name] = float(m["updates"]["value"])
                    return True
        elif kind == "LocalStorageGetItemRequestMessage":
            asyncio.get_running_loop().create_task(
                self.ws.send(
                    msgspec.msgpack.encode(
                        {
                            "type": "LocalStorageGetItemResponseMessage",
                            "value": None,
                            "error": None,
                            "request_uuid": m["request_uuid"],
                        }
                    )
                )
            )
        return False

    def _match(self, now: float) -> None:
        """The newest send this frame reflects answers it and every older unanswered send."""
        x = np.array([self.pose_val[n] for n in self.names])
        for i in range(len(self.sent) - 1, self.answered - 1, -1):
            poses = self.c.plan.poses[self.sent[i][0]]
            if len(poses) and np.abs(poses - x).max(axis=-1).min() <= 1.5e-4:
                self._answer(now, i + 1)
                return

    def _answer(self, now: float, upto: int) -> None:
        """Sends ``answered .. upto - 1`` got their answer at ``now``."""
        times = [t for _, t in self.sent[self.answered : upto]]
        self.c.rtts += [now - t for t in times]
        self.c.sent_at += times
        self.answered = upto


def pct(values: list[float], p: float) -> float:
    return float(np.percentile(values, p)) if values else float("nan")


def mix_kinds(mix: str, n: int) -> list[str]:
    """``n`` robots in the proportions of ``mix`` (largest remainder, so a small class gets
    the common robots first and every prefix keeps the shares)."""
    weights = [(k, int(w)) for k, w in (e.split(":") for e in mix.split(","))]
    total = sum(w for _, w in weights)
    counts = {k: 0 for k, _ in weights}
    out: list[str] = []
    for i in range(n):
        k = max(weights, key=lambda kw: kw[1] / total * (i + 1) - counts[kw[0]])[0]
        counts[k] += 1
        out.append(k)
    return out


def start_server(port: int, profile: str | None, workers: int) -> subprocess.Popen:
    code = SERVER.format(
        port=port,
        workers=workers,
        profile=PROFILE_ON if profile else "",
        dump=PROFILE_DUMP.format(file=profile) if profile else "",
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    for line in proc.stdout:  # viser may print its own lines first
        if line.strip() == "ready":
            break
    else:
        raise RuntimeError("the lab server did not start")
    return proc


def stop_server(proc: subprocess.Popen) -> None:
    assert proc.stdin is not None and proc.stdout is not None
    try:
        proc.stdin.write("stop\n")
        proc.stdin.flush()
        proc.wait(120)
    except (subprocess.TimeoutExpired, BrokenPipeError):
        proc.kill()
        proc.wait()


async def warm_up(port: int, kinds: list[str], plans: dict[str, Plan], workers: int) -> None:
    """One tab per robot of the mix and worker (open at once, so each worker gets one),
    opened and closed: imports, numba compilation and caches count as the server's start,
    not as a session's memory."""
    for kind in dict.fromkeys(kinds):
        phase = Phase(workers, lambda: None, lambda: None)
        await run_class(port, [Client(plans[kind]) for _ in range(workers)], 5.0, 0.6, phase)


async def run_class(port: int, clients: list[Client], rate: float, seconds: float, phase: Phase) -> None:
    tabs = [Tab(port, c, rate, seconds, phase) for c in clients]

    async def one(tab: Tab) -> None:
        try:
            await tab.run()
        finally:
            phase.finished()

    results = await asyncio.gather(*(one(t) for t in tabs), return_exceptions=True)
    for c, r in zip(clients, results, strict=True):
        if isinstance(r, BaseException):
            c.error = f"{type(r).__name__}: {r}"


def tree_cpu(ps: psutil.Process) -> float:
    """CPU seconds (user + system) of the server and its worker processes."""
    total = 0.0
    for p in [ps, *ps.children(recursive=True)]:
        try:
            total += sum(p.cpu_times()[:2])
        except psutil.NoSuchProcess:
            pass
    return total


def tree_rss(ps: psutil.Process) -> int:
    """Resident bytes of the server and its worker processes."""
    total = 0
    for p in [ps, *ps.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total


async def settle(ps: psutil.Process, took: list[float]) -> None:
    """Wait until the server has finished the work of the tabs' opening (their background
    panels), i.e. uses less than QUIET_CPU of a core over a 0.5 s window, for at most
    SETTLE_MAX_S; append the seconds waited to ``took``. Without it the first moves queue
    behind 60 tabs' opening work, which is the class's start, not its sliding."""
    t0 = time.monotonic()
    cpu, t = tree_cpu(ps), t0
    while time.monotonic() - t0 < SETTLE_MAX_S:
        await asyncio.sleep(0.5)
        cpu2, t2 = tree_cpu(ps), time.monotonic()
        quiet = (cpu2 - cpu) / (t2 - t) < QUIET_CPU
        cpu, t = cpu2, t2
        if quiet:
            break
    took.append(time.monotonic() - t0)


def mark(proc: subprocess.Popen) -> None:
    """Tell the server the slider phase starts (and wait for its answer)."""
    assert proc.stdin is not None and proc.stdout is not None
    proc.stdin.write("mark\n")
    proc.stdin.flush()
    for line in proc.stdout:
        if line.strip() == "marked":
            return


def level(
    n: int, args: argparse.Namespace, plans: dict[str, Plan], mix: str | None = None
) -> dict[str, float]:
    port = free_port()
    profile = args.profile if mix is None and n == max(args.levels) else None
    proc = start_server(port, profile, args.lab_workers)
    ps = psutil.Process(proc.pid)
    try:
        kinds = mix_kinds(mix or args.mix, n)
        asyncio.run(warm_up(port, kinds, plans, args.lab_workers))
        time.sleep(2.0)
        rss0 = tree_rss(ps)
        rng = np.random.default_rng(n)  # the same phases in every run of a level
        clients = [
            Client(plans[k], offset=0.0 if args.lockstep else rng.uniform(0, 1 / args.rate)) for k in kinds
        ]
        cpu0, t0 = tree_cpu(ps), time.monotonic()
        peak = [rss0]
        settled: list[float] = []  #: seconds the server took to go quiet after the last tab opened
        phase_cpu: list[float] = []
        client_cpu: list[tuple[float, float]] = []  #: this process (the clients): CPU, wall

        def at_phase() -> None:
            if not phase_cpu:
                mark(proc)
            phase_cpu.append(tree_cpu(ps))
            client_cpu.append((time.process_time(), time.monotonic()))

        async def sample() -> None:
            while True:
                peak[0] = max(peak[0], tree_rss(ps))
                await asyncio.sleep(0.5)

        async def main() -> None:
            sampler = asyncio.create_task(sample())
            try:
                phase = Phase(n, at_phase, at_phase, settle=lambda: settle(ps, settled))
                await run_class(port, clients, args.rate, args.seconds, phase)
            finally:
                sampler.cancel()

        asyncio.run(main())
        cpu = (tree_cpu(ps) - cpu0) / (time.monotonic() - t0)
        rss_peak = peak[0]
        deadline = time.monotonic() + 60.0
        rss_end = tree_rss(ps)
        while time.monotonic() < deadline and rss_end > 1.10 * rss0:
            time.sleep(1.0)
            rss_end = tree_rss(ps)
    finally:
        stop_server(proc)
    moves = sum(len(c.rtts) for c in clients)
    cpu_ms_per_move = (
        1e3 * (phase_cpu[-1] - phase_cpu[0]) / moves if len(phase_cpu) == 2 and moves else float("nan")
    )
    client_load = (
        100 * (client_cpu[1][0] - client_cpu[0][0]) / max(client_cpu[1][1] - client_cpu[0][1], 1e-9)
        if len(client_cpu) == 2
        else float("nan")
    )
    errors = [c.error for c in clients if c.error]
    all_rtt = [1e3 * r for c in clients for r in c.rtts]
    per_p95 = [1e3 * pct(c.rtts, 95) for c in clients if c.rtts]
    med_p95 = statistics.median(per_p95) if per_p95 else float("nan")
    switches = [c.switch_s for c in clients if c.switch_s == c.switch_s]
    by_kind: dict[str, list[float]] = {}
    for c in clients:
        by_kind.setdefault(c.plan.kind, []).extend(1e3 * r for r in c.rtts)
    kb = [c.bytes_in / max(c.frames_in, 1) / 1e3 for c in clients if c.frames_in]
    row = {
        "clients": n,
        "p50": pct(all_rtt, 50),
        "p95": pct(all_rtt, 95),
        "p99": pct(all_rtt, 99),
        "worst_client_p95": max(per_p95, default=float("nan")),
        "median_client_p95": med_p95,
        "cpu": 100 * cpu,
        "rss0": rss0 / 2**20,
        "rss_peak": rss_peak / 2**20,
        "rss_end": rss_end / 2**20,
        "mb_per_session": (rss_peak - rss0) / 2**20 / max(n, 1),
        "switch_max": max(switches, default=float("nan")),
        "settle_s": settled[0] if settled else float("nan"),
        "kb_per_frame": statistics.median(kb) if kb else float("nan"),
        "cpu_ms_per_move": cpu_ms_per_move,
        "client_cpu": client_load,
        "load": os.getloadavg()[0],
    }
    print(
        f"\n{n} clients ({', '.join(f'{k} {kinds.count(k)}' for k in dict.fromkeys(kinds))}), "
        f"{args.seconds:g} s at {args.rate:g}/s; load {os.getloadavg()[0]:.1f}"
    )
    print(
        f"  round trip  p50 {row['p50']:.0f} ms  p95 {row['p95']:.0f} ms  p99 {row['p99']:.0f} ms  "
        f"({len(all_rtt)} moves)"
    )
    for k, v in by_kind.items():
        print(f"    {k:8s} p50 {pct(v, 50):6.0f}  p95 {pct(v, 95):6.0f}  p99 {pct(v, 99):6.0f} ms")
    print(f"  per-client p95: worst {row['worst_client_p95']:.0f} ms, median {med_p95:.0f} ms")
    print(f"  server CPU per slider move: {cpu_ms_per_move:.1f} ms (slider phase only, {moves} moves sent)")
    print(f"  the {n} bench clients (one process): {client_load:.0f} % of a core in the slider phase")
    print(
        f"  robot switch: at most {row['switch_max']:.1f} s, then the server went quiet in "
        f"{row['settle_s']:.1f} s;  frames: median {row['kb_per_frame']:.1f} kB"
    )
    print(
        f"  server CPU {row['cpu']:.0f} %  RSS start {row['rss0']:.0f} MB, peak {row['rss_peak']:.0f} MB, "
        f"after close {row['rss_end']:.0f} MB  ({row['mb_per_session']:.1f} MB/session)"
    )
    if errors:
        print(f"  {len(errors)} clients failed: {sorted(set(errors))[:3]}")
    if args.dump:
        dump_round_trips(f"{args.dump}.{n}.csv", clients)
    return row


def dump_round_trips(path: str, clients: list[Client]) -> None:
    """Write every round trip (client, robot, send time from the first send, ms) as CSV and
    print how the slowest 1 % spread over time: a stall of the whole server shows as a few
    seconds holding most of them, a slow robot or client as one robot or client."""
    t0 = min((t for c in clients for t in c.sent_at), default=0.0)
    rows = [
        (i, c.plan.kind, t - t0, 1e3 * r)
        for i, c in enumerate(clients)
        for t, r in zip(c.sent_at, c.rtts, strict=True)
    ]
    with open(path, "w") as f:
        f.write("client,robot,sent_s,rtt_ms\n")
        f.writelines(f"{i},{k},{t:.4f},{r:.2f}\n" for i, k, t, r in rows)
    if not rows:
        return
    cut = pct([r for *_, r in rows], 99)
    slow = [(i, k, t, r) for i, k, t, r in rows if r >= cut]
    by_s = sorted(collections.Counter(int(t) for _, _, t, _ in slow).items(), key=lambda kv: -kv[1])
    by_client = collections.Counter(i for i, *_ in slow)
    print(
        f"  slowest 1 % (>= {cut:.0f} ms, {len(slow)} moves): busiest seconds "
        f"{', '.join(f'{s_}s:{m}' for s_, m in by_s[:5])}; {len(by_client)} clients; -> {path}"
    )


def verdict(row: dict[str, float]) -> str:
    checks = [
        ("p95 <= 150 ms", row["p95"] <= 150),
        ("p99 <= 300 ms", row["p99"] <= 300),
        ("no starved client", row["worst_client_p95"] <= 2 * row["median_client_p95"]),
        ("<= 15 MB/session", row["mb_per_session"] <= 15),
        ("memory back within 10 %", row["rss_end"] <= 1.10 * row["rss0"]),
    ]
    return ", ".join(f"{name}: {'ok' if ok else 'MISSED'}" for name, ok in checks)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=60, help="the class size (when --levels is not given)")
    ap.add_argument("--levels", type=lambda s: [int(x) for x in s.split(",")], default=None)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=5.0, help="slider moves per second per client")
    ap.add_argument("--mix", default=MIX, help="robot:weight,... (the class cycles through it)")
    ap.add_argument("--profile", default=None, metavar="FILE", help="cProfile the largest level's server")
    ap.add_argument(
        "--per-robot",
        type=int,
        default=0,
        metavar="N",
        help="first run N clients of each robot of the mix alone: the server CPU per slider move",
    )
    ap.add_argument("--lab-workers", type=int, default=1, help="lab worker processes behind the one port")
    ap.add_argument(
        "--lockstep",
        action="store_true",
        help="every tab moves at the same instants (a burst of N moves each period; default: "
        "each tab at its own random phase within the period)",
    )
    ap.add_argument("--dump", default=None, metavar="PREFIX", help="each level's round trips to PREFIX.N.csv")
    args = ap.parse_args()
    if args.clients < 1 or args.seconds <= 0 or args.rate <= 0:
        ap.error("--clients, --seconds and --rate must be positive")
    if args.profile and args.lab_workers > 1:
        # the sessions would live in the worker processes, which the profiler does not see
        ap.error("--profile profiles the lab in one process: use it with --lab-workers 1")
    args.levels = args.levels or [args.clients]
    kinds = sorted({k for n in args.levels for k in mix_kinds(args.mix, n)})
    unknown = [k for k in kinds if k not in robots.REGISTRY]
    if unknown:
        ap.error(f"--mix: unknown robot(s) {unknown}")
    plans = {k: Plan.make(k) for k in kinds}
    if args.per_robot:
        alone = {k: level(args.per_robot, args, plans, mix=f"{k}:1") for k in kinds}
        print("\n| robot | CPU per slider move | p50 | p95 |\n|---|---|---|---|")
        for k, r in alone.items():
            print(f"| {k} | {r['cpu_ms_per_move']:.1f} ms | {r['p50']:.0f} ms | {r['p95']:.0f} ms |")
    rows = [level(n, args, plans) for n in args.levels]
    print(
        "\n| clients | p50 | p95 | p99 | worst/median client p95 | server CPU | server CPU per move "
        "| client CPU | MB/session | RSS end/start | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['clients']} | {r['p50']:.0f} ms | {r['p95']:.0f} ms | {r['p99']:.0f} ms | "
            f"{r['worst_client_p95']:.0f}/{r['median_client_p95']:.0f} ms | {r['cpu']:.0f} % | "
            f"{r['cpu_ms_per_move']:.1f} ms | {r['client_cpu']:.0f} % | "
            f"{r['mb_per_session']:.1f} | {r['rss_end']:.0f}/{r['rss0']:.0f} MB | {r['load']:.1f} |"
        )
    for r in rows:
        print(f"{r['clients']} clients: {verdict(r)}")


if __name__ == "__main__":
    main()
