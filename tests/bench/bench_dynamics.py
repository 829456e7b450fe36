"""Dynamic simulation speed and energy drift (thesis 4.4.7). A script, not a test: prints
medians.

    .venv/bin/python tests/bench/bench_dynamics.py

1. Simulated seconds per wall second of the 5R under PID (fig. 4.14c: a reference outside
   the singularity locus, repeated reflections), dt = 1 ms and 2 ms, one thread (CPU time
   and wall time). The lab animates in real time at 30 fps when this is > 1 (each frame
   integrates 1/30 s).
2. Energy drift with the controller off and no friction (gravity on, two swings through
   parallel singularities, 5 s): max |E - E0| / |E0| for dt = 0.5, 1, 2 ms.
3. The same for the 3RRR (numba kernels) and the Delta (lumped forearm masses).
4. REST: one 5 s simulate request, median wall seconds.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from kinematics.dynamics import FiveBarInertia, FiveBarModel, Gains, Reference, Simulation  # noqa: E402

G5 = (1.0, 1.0, 1.0, 1.0, 1.0)
START = (0.0, math.pi)
F = (2.0, 2.0 - math.pi)


def bench_speed(dt: float, seconds: float = 5.0, repeats: int = 5) -> None:
    model = FiveBarModel(G5, FiveBarInertia(b=0.1, b_passive=0.02))
    s = model.assemble(START, 0)
    cpu, wall = [], []
    for _ in range(repeats):
        sim = Simulation(model, Gains.uniform(2, 20, 0, 5, 20), "pid", s.q, s.qd, dt=dt)
        t, w = time.thread_time(), time.perf_counter()
        sim.run(round(seconds / dt), [Reference(0.0, F)], every=10)
        cpu.append(time.thread_time() - t)
        wall.append(time.perf_counter() - w)
    c, w = statistics.median(cpu), statistics.median(wall)
    print(
        f"5R PID, dt {dt * 1e3:g} ms: {seconds / c:.1f} simulated s per CPU s, "
        f"{seconds / w:.1f} per wall s ({c / round(seconds / dt) * 1e6:.0f} us per step)"
    )


def bench_drift() -> None:
    model = FiveBarModel(G5, FiveBarInertia(g=9.81, mP=0.5))
    s = model.assemble(START, 0, (2.0, -1.0))
    for dt in (5e-4, 1e-3, 2e-3):
        sim = Simulation(model, Gains.uniform(2, 0, 0, 0, 1), "off", s.q, s.qd, dt=dt)
        tr = sim.run(round(5.0 / dt), every=1)
        print(
            f"energy drift, controller off, no friction, 5 s, dt {dt * 1e3:g} ms: "
            f"{tr.energy_drift:.2e} ({len(tr.mode_changes)} singularity crossings)"
        )


def bench_threerrr(seconds: float = 3.0, repeats: int = 3) -> None:
    """The 3RRR (thesis 7.3.3 design): PID speed, and drift with the motors off."""
    import numpy as np

    import robots
    from kinematics.dynamics import ThreeRRRInertia, ThreeRRRModel

    r = robots.get("3rrr")
    home = r.home(r.default_geometry)
    mode = int(np.flatnonzero(r.fk(r.default_geometry, home).real)[0])
    m = ThreeRRRModel(r.default_geometry.g, ThreeRRRInertia(b=0.01, b_passive=0.002))
    s = m.assemble(tuple(home), mode)
    ref = tuple(home + np.array([0.3, -0.3, 0.2]))
    Simulation(m, Gains.uniform(3, 5, 0, 0.5, 2), "pid", s.q, s.qd).run(10)  # compile the kernels
    cpu = []
    for _ in range(repeats):
        sim = Simulation(m, Gains.uniform(3, 5, 0, 0.5, 2), "pid", s.q, s.qd)
        t = time.thread_time()
        sim.run(round(seconds / 1e-3), [Reference(0.0, ref)], every=10)
        cpu.append(time.thread_time() - t)
    print(f"3RRR PID, dt 1 ms: {seconds / statistics.median(cpu):.1f} simulated s per CPU s")
    m = ThreeRRRModel(r.default_geometry.g, ThreeRRRInertia(g=9.81))
    s = m.assemble(tuple(home), mode, (1.0, -0.5, 0.3))
    for dt in (5e-4, 1e-3):
        tr = Simulation(m, Gains.uniform(3, 0, 0, 0, 1), "off", s.q, s.qd, dt=dt).run(round(1.0 / dt))
        print(
            f"3RRR energy drift, motors off, no friction, 1 s, dt {dt * 1e3:g} ms: {tr.energy_drift:.2e} "
            f"({len(tr.mode_changes)} singularity crossings)"
        )


def bench_delta(seconds: float = 3.0, repeats: int = 3) -> None:
    """The Delta (default design): PID speed, and drift with the motors off."""
    import numpy as np

    import robots
    from kinematics.dynamics.delta import DeltaInertia, DeltaModel

    r = robots.get("delta")
    home = r.home(r.default_geometry)
    m = DeltaModel(r.default_geometry.g, DeltaInertia(b=0.01))
    s = m.assemble(tuple(home), 0)
    ref = tuple(home + np.array([0.2, -0.1, 0.15]))
    cpu = []
    for _ in range(repeats):
        sim = Simulation(m, Gains.uniform(3, 20, 0, 1, 5), "pid", s.q, s.qd)
        t = time.thread_time()
        sim.run(round(seconds / 1e-3), [Reference(0.0, ref)], every=10)
        cpu.append(time.thread_time() - t)
    print(f"Delta PID, dt 1 ms: {seconds / statistics.median(cpu):.1f} simulated s per CPU s")
    m = DeltaModel(r.default_geometry.g, DeltaInertia(g=9.81))
    s = m.assemble(tuple(home), 0, (3.0, -2.0, 1.0))
    for dt in (5e-4, 1e-3):
        tr = Simulation(m, Gains.uniform(3, 0, 0, 0, 1), "off", s.q, s.qd, dt=dt).run(round(1.0 / dt))
        print(
            f"Delta energy drift, motors off, no friction, 1 s, dt {dt * 1e3:g} ms: {tr.energy_drift:.2e} "
            f"({len(tr.mode_changes)} singularity crossings)"
        )


def bench_rest(repeats: int = 5) -> None:
    from fastapi.testclient import TestClient

    from app.api import create_app

    c = TestClient(create_app(), base_url="http://127.0.0.1")
    body = {
        "start": {"joints": {"theta1": 0.0, "theta2": math.pi}},
        "references": [{"t": 0.0, "joints": {"theta1": F[0], "theta2": F[1]}}],
        "inertia": {"b": 0.1, "b_passive": 0.02},
        "duration": 5.0,
    }
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        r = c.post("/api/v1/robots/5r/simulate", json=body)
        times.append(time.perf_counter() - t)
        assert r.status_code == 200, r.text
    print(f"REST simulate 5 s (5000 steps): median {statistics.median(times):.3f} s wall")


if __name__ == "__main__":
    print("load:", os.getloadavg())
    bench_speed(1e-3)
    bench_speed(2e-3)
    bench_drift()
    bench_threerrr()
    bench_delta()
    bench_rest()
