"""Server CPU per slider move of one lab tab, in one process: a script, not a test.

    .venv/bin/python tests/bench/bench_slider_cpu.py [--robots 2rpr-pr,5r,3rpr,stewart,hyrecro]
        [--moves 50] [--rate 5]

A :class:`app.lab.server.LabServer` and one raw websocket tab (viser's protocol, decoded in
a thread of this process) run here; the tab's first joint slider is set and its event
handler (``Session._on_joint_slider``) is called ``--moves`` times at ``--rate`` per second,
sweeping a triangle wave around home as ``bench_classroom.py`` does. Printed per robot: the
process CPU time (every thread: the move itself, the background refresh and panel workers,
viser's serialisation and sending, and the tab's decoding) per move, minus the CPU of as
long an idle stretch, and the viser messages queued per move. One tab at 5 moves per second
is never coalesced, so the figure depends little on the machine's load, unlike the class
benchmark's round trips; compare two versions by running both at the same time of day.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "app"))

from _viser_client import RawTab  # noqa: E402
from conftest import free_port, wait_for  # noqa: E402
from viser.infra import _async_message_buffer as buffer  # noqa: E402

import robots  # noqa: E402
from app.lab.server import LabServer  # noqa: E402

SWEEP = 40


def count_messages() -> list[int]:
    """Count every message viser queues for a client (one list cell, read by the caller)."""
    counter = [0]
    push = buffer.AsyncMessageBuffer.push

    def counting(self: buffer.AsyncMessageBuffer, message: object) -> None:
        counter[0] += 1
        push(self, message)  # type: ignore[arg-type]

    buffer.AsyncMessageBuffer.push = counting  # type: ignore[method-assign]
    return counter


def one_robot(kind: str, moves: int, rate: float, counter: list[int]) -> tuple[float, float]:
    """(CPU ms per move, messages per move) of one tab of ``kind``."""
    lab = LabServer("127.0.0.1", free_port(), kind=kind)
    tab = RawTab(lab.port)
    try:
        if not wait_for(lambda: len(lab.sessions) == 1 and all(s.panels for s in lab.sessions.values()), 120):
            raise RuntimeError(f"{kind}: the tab got no session")
        s = next(iter(lab.sessions.values()))
        r = robots.get(kind)
        q0 = r.home(r.default_geometry)
        spec = r.joint_specs(r.default_geometry)[0]
        amp = 0.04 * (spec.max - spec.min)

        def move(k: int) -> None:
            v = q0[0] + amp * (abs(2.0 * (k % SWEEP) / SWEEP - 1.0) - 0.5)
            with s._syncing:  # as the tab's message sets it; then viser calls the handler
                s.joint_sliders[0].value = float(v)
            s._on_joint_slider(None)

        time.sleep(3.0)  # the build's background work
        for k in range(10):  # warm: first moves compile and fill caches
            move(k)
            time.sleep(1.0 / rate)
        time.sleep(1.0)
        idle_n = min(moves, 25)
        c = time.process_time()
        time.sleep(idle_n / rate)
        idle = (time.process_time() - c) / idle_n
        m0, c0 = counter[0], time.process_time()
        for k in range(moves):
            move(k)
            time.sleep(1.0 / rate)
        cpu = (time.process_time() - c0) / moves - idle
        return 1e3 * cpu, (counter[0] - m0) / moves
    finally:
        tab.close()
        lab.stop()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="2rpr-pr,5r,3rpr,stewart,hyrecro")
    ap.add_argument("--moves", type=int, default=50)
    ap.add_argument("--rate", type=float, default=5.0)
    args = ap.parse_args()
    kinds = args.robots.split(",")
    unknown = [k for k in kinds if k not in robots.REGISTRY]
    if unknown or args.moves < 1 or args.rate <= 0:
        ap.error(f"unknown robot(s) {unknown}" if unknown else "--moves and --rate must be positive")
    counter = count_messages()
    rows = [(k, *one_robot(k, args.moves, args.rate, counter)) for k in kinds]
    print(f"\n| robot | CPU per slider move | messages per move |  (load {os.getloadavg()[0]:.1f})")
    print("|---|---|---|")
    for k, ms, msgs in rows:
        print(f"| {k} | {ms:.1f} ms | {msgs:.1f} |")


if __name__ == "__main__":
    main()
