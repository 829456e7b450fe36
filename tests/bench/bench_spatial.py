"""Spatial-robot timings and FK completeness (a script, not a test):
``PYTHONPATH=. .venv/bin/python tests/bench/bench_spatial.py [--designs N] [--seed S]``.

Prints, for the Stewart platform:

* the one-off cost of the start system (128-path total-degree homotopy -> 40 solutions);
* the complete FK (40-path parameter homotopy) time per solve, median, single and batched;
* completeness on random general 6-6 designs: how often all 40 complex solutions come out
  (the known count for a general design), how often the pose the leg lengths came from is
  among the real ones, duplicates (path jumping) and the worst residual;
* the same for the double ring of table 7.2 and the 6-3 preset (16 solutions);
* a vectorised multi-start Newton baseline (random starts, no hint) measured against the
  homotopy: the fraction of the real assembly modes it recovers;
* the tracking solver (continuing one mode from the previous pose) per step, median.

And the Delta's closed-form FK and IK throughput.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from kinematics import delta as D
from kinematics import stewart as K
from robots.stewart import Stewart


def ring(radius: float, degrees: np.ndarray, z: float) -> np.ndarray:
    t = np.deg2rad(degrees)
    return np.stack([radius * np.cos(t), radius * np.sin(t), np.full(len(t), z)], axis=-1)


def random_design(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    a = ring(0.6, rng.uniform(0, 360, 6), 0.0)
    b = ring(0.35, rng.uniform(0, 360, 6), 0.0)
    a[:, 2] = rng.uniform(-0.1, 0.1, 6)
    b[:, 2] = rng.uniform(-0.1, 0.1, 6)
    return a, b


def random_pose(rng: np.random.Generator) -> np.ndarray:
    return np.array([*rng.uniform(-0.1, 0.1, 2), rng.uniform(0.5, 0.8), *rng.uniform(-0.3, 0.3, 3)])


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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=20, help="random designs for completeness")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--starts", type=int, default=500, help="multi-start baseline starts")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)

    t0 = time.perf_counter()
    st = K.start_system()
    print(
        f"start system: {len(st.z)} solutions from {st.total_degree_paths} paths "
        f"in {time.perf_counter() - t0:.2f} s"
    )

    full = found = dup = 0
    worst = 0.0
    times = []
    ms_cover = ms_total = 0
    ms_times = []
    for _ in range(args.designs):
        a, b = random_design(rng)
        x = random_pose(rng)
        rho = K.inverse(a, b, x)
        t = time.perf_counter()
        f = K.forward(a, b, rho)
        times.append(time.perf_counter() - t)
        full += int(f.success.sum() == 40)
        real = f.pose[f.real].real
        found += int(np.min(np.linalg.norm(real - x, axis=-1)) < 1e-8)
        dup += int(np.any(f.multiplicity[f.success] > 1))
        worst = max(worst, float(np.max(f.residual[f.real])))
        t = time.perf_counter()
        ms = multistart(a, b, rho, args.starts, rng)
        ms_times.append(time.perf_counter() - t)
        ms_cover += covered(ms, real)
        ms_total += len(real)
    n = args.designs
    print(
        f"random general 6-6 designs: {n}; all 40 solutions found in {full}/{n} ({100 * full / n:.0f} %); "
        f"IK pose recovered without hint in {found}/{n} ({100 * found / n:.0f} %); "
        f"solves with duplicates: {dup}; "
        f"worst real residual {worst:.1e}"
    )
    print(
        f"  complete FK: median {1e3 * np.median(times):.0f} ms per solve "
        f"(min {1e3 * min(times):.0f}, max {1e3 * max(times):.0f})"
    )
    print(
        f"  multi-start Newton ({args.starts} random starts, median {1e3 * np.median(ms_times):.0f} ms): "
        f"recovers {ms_cover}/{ms_total} real modes "
        f"({100 * ms_cover / max(ms_total, 1):.0f} %) of the homotopy's"
    )

    # Batched complete FK.
    a, b = random_design(rng)
    X = np.stack([random_pose(rng) for _ in range(20)])
    t = time.perf_counter()
    fb = K.forward(a, b, K.inverse(a, b, X))
    dt = time.perf_counter() - t
    print(
        f"  batch of 20: {1e3 * dt / 20:.0f} ms per solve; "
        f"all 40 in {int(np.sum(fb.success.sum(-1) == 40))}/20"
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

    # Warm start: continuing a complete solution set to nearby leg lengths (the lab's sliders).
    g = robot.default_geometry
    x0 = robot.home_pose(g)
    rho0 = K.inverse(g.A, g.B, x0)
    f0 = K.forward(g.A, g.B, rho0)
    warm_times, same = [], 0
    for _ in range(10):
        rho1 = rho0 + rng.uniform(-0.02, 0.02, 6)
        t = time.perf_counter()
        fw = K.forward(g.A, g.B, rho1, K.WarmStart(rho0, f0.soma, f0.success))
        warm_times.append(time.perf_counter() - t)
        fc = K.forward(g.A, g.B, rho1)
        same += int(np.array_equal(fw.real, fc.real) and fw.success.sum() == fc.success.sum())
    print(
        f"warm-started complete FK (|d rho| <= 0.02): median {1e3 * np.median(warm_times):.0f} ms per solve, "
        f"same solution set as the full solve in {same}/10"
    )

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
