"""Spatial-robot timings and FK completeness (a script, not a test):
``PYTHONPATH=. .venv/bin/python tests/bench/bench_spatial.py [--designs N] [--seed S]``.

Prints the machine load and, for the Stewart platform:

* the one-off cost of the start system (128-path total-degree homotopy -> 40 solutions);
* completeness over ``--designs`` (default 500) seeded random designs of each family
  (general 6-6, 6-5, 6-4, planar base and platform, planar base only): how often the
  family's count of finite solutions (40; 32 for the 6-4) comes out, how often the pose the
  leg lengths came from is among the real ones, solutions restored by the symmetry checks,
  and the cold-solve medians (wall and CPU);
* the complete FK's cold, warm (|d rho| <= 0.02) and batched (20) medians against the
  targets (25 ms and 5 ms on one core) and the published elimination-template solver's
  34-66 ms;
* the thesis presets (double ring of table 7.2, symmetric 6-6, 6-3: 16 solutions);
* a vectorised multi-start Newton baseline (random starts, no hint) measured against the
  homotopy: the fraction of the real assembly modes it recovers;
* the tracking solver (continuing one mode from the previous pose) per step, median, and the
  lab's checked continuation of the shown mode per slider move (target 1 ms).

And the Delta's closed-form FK and IK throughput.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

from kinematics import delta as D
from kinematics import stewart as K
from kinematics.stewart._families import FAMILY_COUNTS, random_design
from robots.stewart import Stewart

#: Speed targets (ms, one core): complete cold solve and warm start (|d rho| <= 0.02).
COLD_TARGET_MS = 25
WARM_TARGET_MS = 5
#: The lab's slider path: the displayed mode continued per move (checked), one core.
TRACK_TARGET_MS = 1
#: The figures the comparison quoted: the published elimination-template solver (all 40
#: postures of a general 6-6 by an eigenvalue problem, 2025) took 34-66 ms per solve, and
#: this homotopy then 79 ms median (59-96), on a quiet 2-core machine.
PUBLISHED_MS = (34.0, 66.0)
BEFORE_MS = 79.0


def multistart(
    a: np.ndarray, b: np.ndarray, rho: np.ndarray, starts: int, rng: np.random.Generator
) -> np.ndarray:
    """Real FK solutions from ``starts`` random poses (vectorised Newton), deduplicated."""
    x0 = np.concatenate(
        [
            rng.uniform(-1, 1, (starts, 2)),
            rng.uniform(-1.2, 1.2, (starts, 1)),
            rng.uniform(-np.pi, np.pi, (starts, 3)),
        ],
        axis=-1,
    )
    x, _, res, _ = K._newton(a, b, np.broadcast_to(rho, (starts, 6)), x0, max_iter=40)
    x = K.wrap_angles(x[res < 1e-10])
    keep: list[np.ndarray] = []
    for p in x:
        if all(np.linalg.norm(p - q) > 1e-6 for q in keep):
            keep.append(p)
    return np.array(keep).reshape(-1, 6)


def covered(found: np.ndarray, reference: np.ndarray) -> int:
    if len(found) == 0:
        return 0
    return int(sum(np.min(np.linalg.norm(found - r, axis=-1)) < 1e-6 for r in reference))


def _cpu_ms(fn: Callable[[], object], repeat: int) -> tuple[float, float, list[float]]:
    """Median wall and CPU milliseconds of ``fn`` over ``repeat`` calls, and the CPU times."""
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu)), cpu


def completeness(family: str, designs: int, seed: int) -> None:
    """Random designs of one family (:func:`kinematics.stewart._families.random_design`):
    how often the family's count of finite solutions comes out, the pose the legs came from
    is among the real ones, every conjugate is present; cold-solve medians."""
    rng = np.random.default_rng(seed)
    want = FAMILY_COUNTS[family]
    full = found = repaired = 0
    wall, cpu, counts = [], [], []
    for _ in range(designs):
        a, b, rho, x = random_design(rng, family)
        t, c = time.perf_counter(), time.process_time()
        f = K.forward(a, b, rho)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        n = int(f.success.sum())
        counts.append(n)
        full += int(n == want)
        repaired += int(f.repaired > 0)
        d = f.pose[f.real].real - x
        d[:, 3:] = (d[:, 3:] + np.pi) % (2 * np.pi) - np.pi
        found += int(len(d) > 0 and np.min(np.linalg.norm(d, axis=-1)) < 1e-7)
    short = sorted({n for n in counts if n != want})
    print(
        f"  {family:12s} {designs} designs: {want} finite in {full}/{designs} ({100 * full / designs:.1f} %)"
        f"{'; short: ' + str(short) if short else ''}; legs' pose among the real ones {found}/{designs}; "
        f"restored by symmetry in {repaired}; cold solve median {1e3 * np.median(wall):.1f} ms wall, "
        f"{1e3 * np.median(cpu):.1f} ms CPU (p90 {1e3 * np.percentile(cpu, 90):.1f})"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=500, help="random designs per family for completeness")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--starts", type=int, default=500, help="multi-start baseline starts")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"load average (1, 5, 15 min): {os.getloadavg()}; {os.cpu_count()} CPUs; one thread")

    t0 = time.perf_counter()
    st = K.start_system()
    print(
        f"start system: {len(st.z)} solutions from {st.total_degree_paths} paths "
        f"in {time.perf_counter() - t0:.2f} s (once per process)"
    )
    K.forward(*random_design(rng, "general")[:3])  # numba's cached kernels loaded

    print(f"completeness (targets: the family's count in 100 %; cold median <= {COLD_TARGET_MS} ms):")
    for family in FAMILY_COUNTS:
        completeness(family, args.designs, args.seed)

    # Cold, warm and batched medians on one general design.
    a, b, rho, x = random_design(rng, "general")
    w, c, _ = _cpu_ms(lambda: K.forward(a, b, rho), 30)
    lo, hi = PUBLISHED_MS
    print(
        f"cold complete FK: median {w:.1f} ms wall, {c:.1f} ms CPU (target {COLD_TARGET_MS} ms; the "
        f"published solver {lo:.0f}-{hi:.0f} ms: {lo / c:.1f}-{hi / c:.1f}x; this solver before: "
        f"{BEFORE_MS:.0f} ms)"
    )
    f0 = K.forward(a, b, rho)
    start = K.WarmStart(rho, f0.soma, f0.success)
    steps = [rho + rng.uniform(-0.02, 0.02, 6) for _ in range(30)]
    it = iter(steps)
    w, c, _ = _cpu_ms(lambda: K.forward(a, b, next(it), start), len(steps))
    same = sum(
        int(np.array_equal(K.forward(a, b, r, start).real, K.forward(a, b, r).real)) for r in steps[:10]
    )
    print(
        f"warm complete FK (|d rho| <= 0.02): median {w:.1f} ms wall, {c:.1f} ms CPU "
        f"(target {WARM_TARGET_MS} ms); same real modes as the cold solve in {same}/10"
    )
    X = np.stack([random_design(rng, "general")[3] for _ in range(20)])
    R = K.inverse(a, b, X)
    t, cpu0 = time.perf_counter(), time.process_time()
    fb = K.forward(a, b, R)
    dt, dc = time.perf_counter() - t, time.process_time() - cpu0
    singles = [_cpu_ms(lambda r=r: K.forward(a, b, r), 1)[1] for r in R]
    print(
        f"batch of 20: {1e3 * dt / 20:.1f} ms wall, {1e3 * dc / 20:.1f} ms CPU per solve "
        f"(20 single solves: {np.mean(singles):.1f} ms CPU each); "
        f"all 40 in {int(np.sum(fb.success.sum(-1) == 40))}/20"
    )

    # Multi-start Newton baseline: the share of the homotopy's real modes it recovers.
    ms_cover = ms_total = 0
    ms_times = []
    for _ in range(10):
        a, b, rho, x = random_design(rng, "general")
        real = K.forward(a, b, rho)
        real = real.pose[real.real].real
        t = time.perf_counter()
        ms = multistart(a, b, rho, args.starts, rng)
        ms_times.append(time.perf_counter() - t)
        ms_cover += covered(ms, real)
        ms_total += len(real)
    print(
        f"multi-start Newton ({args.starts} random starts, median {1e3 * np.median(ms_times):.0f} ms): "
        f"recovers {ms_cover}/{ms_total} real modes ({100 * ms_cover / max(ms_total, 1):.0f} %) "
        "of the homotopy's"
    )

    robot = Stewart()
    for name in ("double-ring (table 7.2)", "symmetric 6-6", "6-3"):
        g = robot.presets[name]
        counts, reals, ok = [], [], 0
        for _ in range(5):
            x = robot.home_pose(g) + np.array([*rng.uniform(-0.05, 0.05, 3), *rng.uniform(-0.2, 0.2, 3)])
            f = K.forward(g.A, g.B, K.inverse(g.A, g.B, x))
            counts.append(int(f.success.sum()))
            reals.append(int(f.real.sum()))
            ok += int(np.min(np.linalg.norm(f.pose[f.real].real - x, axis=-1)) < 1e-8)
        print(f"{name}: finite solutions {counts}, real {reals}, IK pose recovered {ok}/5")

    # Tracking along a smooth path (one assembly mode, previous pose as the start).
    g = robot.default_geometry
    x0 = robot.home_pose(g)
    s = np.linspace(0, 2 * np.pi, 400)
    path = x0 + 0.03 * np.stack(
        [np.sin(s), np.cos(s), np.sin(2 * s), np.sin(s), np.cos(s), np.sin(3 * s)], axis=-1
    )
    rho = K.inverse(g.A, g.B, path)
    step_times = []
    x = x0
    its = []
    for k in range(1, len(path)):
        t = time.perf_counter()
        r = K.forward_tracking(g.A, g.B, rho[k], x)
        step_times.append(time.perf_counter() - t)
        x = r.pose
        its.append(int(r.iterations))
    err = np.max(np.abs(x - path[-1]))
    print(
        f"tracking: median {1e3 * np.median(step_times):.2f} ms per step, "
        f"{np.mean(its):.1f} Newton iterations, "
        f"end error {err:.1e} (same mode)"
    )
    # The lab's slider path: the checked continuation of the displayed mode per move.
    moves = [(path[k - 1], rho[k]) for k in range(1, len(path), 4)]
    it_moves = iter(moves)
    w, c, _ = _cpu_ms(lambda: robot.track_mode(g, *next(it_moves)), len(moves))
    ok = sum(int(robot.track_mode(g, xk, rk).success) for xk, rk in moves)
    print(
        f"lab slider move (checked continuation of the shown mode, |d rho| ~0.005): median "
        f"{w:.2f} ms wall, {c:.2f} ms CPU (target {TRACK_TARGET_MS} ms); accepted {ok}/{len(moves)}"
    )

    # Delta.
    gd = (0.2, 0.05, 0.25, 0.5)
    th = rng.uniform(-0.5, 1.2, (100_000, 3))
    t = time.perf_counter()
    fd = D.forward(gd, th)
    t_fk = time.perf_counter() - t
    t = time.perf_counter()
    D.inverse_modes(gd, fd.pose[:, 0].real)
    t_ik = time.perf_counter() - t
    print(
        f"delta: FK {1e6 * t_fk / len(th):.2f} us per configuration, "
        f"IK (8 modes) {1e6 * t_ik / len(th):.2f} us per pose"
    )


if __name__ == "__main__":
    main()
