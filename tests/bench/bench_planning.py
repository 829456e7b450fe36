"""Path-planning speed figures (thesis 4.4.6). A script, not a test: prints medians.

    .venv/bin/python tests/bench/bench_planning.py

Per robot, for the fig. 4.12-like cases of tests/robots/test_robot_planning.py:
- cold: a new lattice (one batched FK of every cell) + A* + the dense FK check;
- warm: the lattice cached (what the lab's drag re-plans cost);
- the lattice FK alone and the A* kernel alone;
- the naive path's unassemblable fraction and the A* path's min |det J| (dimensionless).
Target: <= 0.5 s per cold plan (the 5R on its 256^2 lattice, the others on theirs); the cold
time is printed as wall and CPU (time.process_time) with the load average, since the wall
time on a loaded machine is mostly waiting. Then the nonsingular mode changes around a cusp
(3RPR, 3RRR slices), and the lattice FK of the 3RPR with the compiled and the numpy Newton
polish of the three-circle FK. The smoothed length and the lattice one are printed.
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

import numpy as np  # noqa: E402

import robots  # noqa: E402
from kinematics import planning as P  # noqa: E402
from robots import EndpointSpec  # noqa: E402
from robots import _planning as RP  # noqa: E402

CASES = [
    ("5r", {}, [0.27410391, 2.73364066], 0, [1.98456641, -3.12438615], 0, "none"),
    (
        "3rrr",
        {},
        [-0.374621385, 2.85627631, -6.54621907e-04],
        2,
        [-0.46980241, 0.7553234, 3.11078309],
        2,
        "none",
    ),
    (
        "delta",
        {"la": 0.3, "lb": 0.42},
        [-1.01766177, 0.0359162, -0.81389753],
        0,
        [0.88914888, -0.23467092, 1.03761311],
        0,
        "none",
    ),
    (
        "3rpr",
        {"c2": 1.0, "c3": 0.4, "d3": 0.8, "l2": 0.7, "l3": 0.6, "beta": 0.9},
        [0.4, 1.32524712, 1.46391035],
        3,
        [0.4, 1.32524712, 1.46391035],
        2,
        "nonsingular",
    ),
    ("3rrr", {}, [0.0, 2.77950245, -0.78917059], 0, [0.0, 2.77950245, -0.78917059], 4, "nonsingular"),
]


def _median(f, repeats: int) -> tuple[float, object]:
    return _median_cpu(f, repeats)[::2]


def _median_cpu(f, repeats: int) -> tuple[float, float, object]:
    """Median wall and CPU (time.process_time) seconds of ``f()`` and its last result."""
    times, cpu, out = [], [], None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        out = f()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(times), statistics.median(cpu), out


def main(repeats: int = 5) -> None:
    print(f"load: {os.getloadavg()[0]:.2f} (1-min average), {os.cpu_count()} cores")
    for case in CASES:
        bench_case(case, repeats)
    bench_circle_newton(repeats)


def bench_circle_newton(repeats: int) -> None:
    """The 3RPR slice lattice's FK with the compiled Newton polish and with its numpy
    reference, interleaved (a ratio that survives a loaded machine)."""
    from kinematics import threerpr as K

    r = robots.get("3rpr")
    g = r.geometry(CASES[3][1])
    lat = r._lattice(g, 0, None)
    q = np.empty((lat.size, 3))
    q[:, 0], q[:, 1:] = 0.4, lat.points()
    compiled = K._newton
    fast, slow = [], []
    for _ in range(repeats):
        for impl, times in ((compiled, fast), (K._newton_reference, slow)):
            K._newton = impl  # type: ignore[assignment]
            t = time.perf_counter()
            r.fk(g, q)
            times.append(time.perf_counter() - t)
    K._newton = compiled  # type: ignore[assignment]
    print(
        f"3rpr lattice FK {lat.size} cells: compiled Newton {statistics.median(fast):.3f} s, "
        f"numpy Newton {statistics.median(slow):.3f} s"
    )


def bench_case(case: tuple, repeats: int) -> None:
    kind, geo, qs, ms, qg, mg, change = case
    r = robots.get(kind)
    g = r.geometry(geo)
    s = EndpointSpec(joints=np.array(qs), assembly_mode=ms)
    e = EndpointSpec(joints=np.array(qg), assembly_mode=mg)
    r.plan(g, s, e, allow_mode_change=change)  # compile the kernel, fill the caches

    def cold() -> RP.PlanResult:
        RP._CACHE.clear()
        RP._CUSP_MEMO.clear()
        return r.plan(g, s, e, allow_mode_change=change)

    t_cold, cpu_cold, res = _median_cpu(cold, 3 if kind in ("3rrr", "3rpr") else repeats)
    t_warm, res = _median(lambda: r.plan(g, s, e, allow_mode_change=change), repeats)
    assert isinstance(res, RP.PlanResult)
    fixed = None if res.fixed is None else r.joint_names.index(res.fixed)
    lat = r._lattice(g, fixed, None)
    RP._CACHE.clear()
    t_fk, cg = _median(lambda: r.configuration_grid(g, lat, fixed, np.array(qs)), 1)
    assert isinstance(cg, RP.ConfigurationGrid)
    m = cg.real.shape[1]
    valid = cg.allowed & (np.abs(cg.det) > res.clearance)
    sign = np.sign(cg.det).astype(np.int8)

    def node(q: np.ndarray, sol: int) -> int:
        return lat.nearest(np.asarray(q)[list(cg.free)]) * m + sol

    t_astar, _ = _median(
        lambda: P.astar(
            lat,
            cg.feat,
            cg.real,
            valid,
            sign,
            np.array([node(qs, res.start.solution)]),
            np.array([node(qg, res.goal.solution)]),
        ),
        repeats,
    )
    naive = r.plan(g, s, e, planner="naive")
    cells = "x".join(map(str, lat.shape))
    label = f"{kind} {change}" + (f" slice {res.fixed}" if res.fixed else "")
    print(
        f"{label:24s} lattice {cells:9s} cold {t_cold:6.3f} s (CPU {cpu_cold:6.3f} s, load "
        f"{os.getloadavg()[0]:.1f})  warm {t_warm:6.3f} s  "
        f"(lattice FK {t_fk:6.3f} s, A* {t_astar * 1e3:6.1f} ms, {res.nodes_expanded} nodes)  "
        f"feasible {res.feasible}  length {res.raw_length:.3f} -> {res.length:.3f}  "
        f"min|det| {res.min_det:.3f} (clearance {res.clearance})  "
        f"naive unassemblable {100 * naive.unassemblable_fraction:.1f} %  feasible {naive.feasible}"
        + (f"  cusps {len(res.cusps)}" if change == "nonsingular" else "")
    )


if __name__ == "__main__":
    main()
