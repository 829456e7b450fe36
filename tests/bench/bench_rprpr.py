"""2RPR-PR speed figures. A script, not a test: prints medians.

    .venv/bin/python tests/bench/bench_rprpr.py

1. FK of 10^5 joint pairs, all 6 solutions, one core: solutions per second.
2. Server time per lab slider event (FK + every panel update), measured inside a real
   session driven by headless Chromium: median ms (target <= 5 ms).
3. REST batch FK of 10^4 pairs: median seconds (target <= 1 s).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "app"))

import numpy as np  # noqa: E402

from kinematics import rprpr as K  # noqa: E402

G = (0.3, -0.7, 0.6, 0.5)


def bench_fk(n: int = 100_000, repeats: int = 5) -> None:
    l = np.random.default_rng(0).uniform(0.05, 2.0, (n, 2))
    times = []
    for _ in range(repeats):
        t = time.thread_time()
        K.forward(G, l)
        times.append(time.thread_time() - t)
    med = statistics.median(times)
    print(
        f"FK 1e5 pairs: median {med * 1e3:.1f} ms -> {6 * n / med / 1e6:.2f} M solutions/s "
        f"({n / med / 1e3:.0f} k joint pairs/s), one thread"
    )


def bench_rest(n: int = 10_000, repeats: int = 5) -> None:
    from fastapi.testclient import TestClient

    from app.api import create_app

    c = TestClient(create_app())
    l = np.random.default_rng(1).uniform(0.05, 2.0, (n, 2))
    body = {"joints": {"l1": l[:, 0].tolist(), "l2": l[:, 1].tolist()}}
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        r = c.post("/api/v1/robots/2rpr-pr/fk", json=body)
        times.append(time.perf_counter() - t)
        assert r.status_code == 200 and len(r.json()["batch"]) == n
    print(f"REST batch FK 1e4 pairs: median {statistics.median(times):.3f} s (target <= 1 s)")


def bench_slider(events: int = 200) -> None:
    from conftest import CHROMIUM, CHROMIUM_ARGS, free_port
    from playwright.sync_api import sync_playwright

    from app.lab.server import LabServer

    lab = LabServer("127.0.0.1", free_port())
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
            page = b.new_page(viewport={"width": 1280, "height": 800})
            page.goto(f"http://127.0.0.1:{lab.port}/")
            page.wait_for_selector("text=l1 [u]", timeout=90_000)
            s = next(iter(lab.sessions.values()))
            path = K.transition_trajectory(np.linspace(0, 2 * np.pi, events))
            ms, cpu = [], []
            for q in path:
                t, c = time.perf_counter(), time.thread_time()
                s.set_joints(q)
                ms.append(1e3 * (time.perf_counter() - t))
                cpu.append(1e3 * (time.thread_time() - c))
            b.close()
    finally:
        lab.stop()
    print(
        f"lab slider event (FK + tracking + robot, ghosts, complex plane, joint plane, real "
        f"plane): median wall {statistics.median(ms):.2f} ms (p90 {np.percentile(ms, 90):.2f}), "
        f"median CPU {statistics.median(cpu):.2f} ms over {events} events (target <= 5 ms median)"
    )


if __name__ == "__main__":
    bench_fk()
    bench_rest()
    bench_slider()
