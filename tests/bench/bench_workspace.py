"""Benchmark of the workspace engine against the thesis (Peidró 2018, 6.5).

    .venv/bin/python tests/bench/bench_workspace.py [--threads 2] [--budget 600] [--quick] [--gg-only]

The engine and the HyReCRo maps are numba kernels: they are compiled (or loaded from the
on-disk cache) before the timings, and run on ``--threads`` threads (default: every core).

1. Example 6.5.1: HyReCRo (b = p = 4, h = 16, t = 15.6, rho0 = 19, drho = 6 cm), reachable
   workspace of foot B by actuated joints, legs must not interfere; GG with N_s = 1e4 seeds
   from beta(0.1), box [-70, 70] x [-30, 70] x [-45, 45] cm in 100^3 cells, Nc = 10,
   nf_max = 10, omega = 1.01, sigma_init = Delta q / 6. Java: 17.76 min, 3,527,664 points.
2. The same at equal wall time: uniform, beta(0.1) and beta(0.5) classical Monte Carlo
   (cells reached, boundary cells, boundary cells in the slice z = 0.45 cm of fig. 6.9).
3. Example 6.5.2.2: planar constant-orientation workspace (R = Rz(pi/2), z = 0) solving
   q_dep = (thetaA, thetaB, r1A); GG (1000 seeds from beta(0.1), box [-25, 65] x [-20, 60]
   in 200 x 200 cells, Nc = 50, nf_max = 100), then classical methods generating as many
   points as GG did (thesis: 521,212 points, GG 2.95 min).

Not collected by pytest (``norecursedirs``); prints a table and the load average.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import robots  # noqa: E402
from kinematics import workspace as W  # noqa: E402
from robots import WorkspaceSpec  # noqa: E402

THESIS = {"b": 4.0, "p": 4.0, "h": 16.0, "t": 15.6, "rho0": 19.0, "drho": 6.0}
JAVA_S, JAVA_POINTS = 17.76 * 60, 3_527_664
JAVA_PLANAR_S, JAVA_PLANAR_POINTS = 2.95 * 60, 521_212
R_TRANSITION = [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def row(name: str, r: W.WorkspaceResult, extra: str = "") -> None:
    print(
        f"{name:<26} {r.seconds:8.2f} s {r.generated:>11,} {r.points.shape[0]:>11,} "
        f"{r.cells_reached:>9,} {r.boundary_cells:>9,} {extra}",
        flush=True,
    )


def header(title: str, last: str = "") -> None:
    print(f"\n{title}")
    print(f"{'method':<26} {'time':>10} {'generated':>11} {'stored':>11} {'cells':>9} {'boundary':>9} {last}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="numba threads of the kernels")
    ap.add_argument("--budget", type=float, default=600.0, help="time cap of each GG run (s)")
    ap.add_argument("--quick", action="store_true", help="50^3 / 100^2 cells (a smoke run)")
    ap.add_argument("--skip-planar", action="store_true")
    ap.add_argument("--skip-reachable", action="store_true")
    ap.add_argument("--gg-only", action="store_true", help="6.5.1: GG only, no equal-time MC runs")
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    print(f"load average before: {os.getloadavg()}, cores: {os.cpu_count()}, threads: {args.threads}")

    r = robots.get("hyrecro")
    g = r.geometry(THESIS)
    n3 = 50 if args.quick else 100
    grid = W.grid_from([-70, -30, -45], [70, 70, 45], [n3, n3, n3])
    reach = r.workspace_problem(g, WorkspaceSpec(collisions=True))
    params = W.GGParams(seeds=10_000, seed_beta=0.1, Nc=10, nf_max=10, omega=1.01, sigma_init_factor=1 / 6)

    # Compile (or load from numba's cache) the engine and map kernels outside the timings.
    t_warm = time.perf_counter()
    W.warm_up()
    reach.map(reach.space.sample(np.random.default_rng(0), 1000))
    print(f"kernels compiled or loaded from the cache in {time.perf_counter() - t_warm:.2f} s")

    if not args.skip_reachable:
        header(f"6.5.1 reachable workspace, {n3}^3 cells", "slice z=0.45")
        t0, c0 = time.perf_counter(), time.process_time()
        gg = W.gaussian_growth(reach, grid, params, time_budget_s=args.budget, seed=0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        sl = lambda res: res.slice(2, 0.45).shape[0]  # noqa: E731
        row("GG (Algorithm 3, batched)", gg, f"{sl(gg):>9,}  [{gg.status}]")
        print(
            f"  seeds {gg.stats['seed_points']:.0f} in {gg.stats['seed_seconds']:.2f} s, "
            f"{gg.stats['rounds']:.0f} rounds, {gg.samples:,} joint samples, CPU {cpu:.1f} s "
            f"(wall {wall:.1f} s on a shared machine); "
            f"Java: {JAVA_S:.0f} s for {JAVA_POINTS:,} points -> speed-up x{JAVA_S / wall:.1f}, "
            f"points ratio {gg.points.shape[0] / JAVA_POINTS:.3f}"
        )
        results = {"gg": gg}
        for name, beta in () if args.gg_only else (("uniform", None), ("beta(0.1)", 0.1), ("beta(0.5)", 0.5)):
            res = W.monte_carlo(reach, grid, beta=beta, time_budget_s=wall, capacity=10, seed=1)
            results[name] = res
            row(f"{name} (equal wall time)", res, f"{sl(res):>9,}")
        if len(results) > 1:
            print(
                "  cells reached relative to GG: "
                + ", ".join(
                    f"{k} {v.cells_reached / gg.cells_reached:.3f}" for k, v in results.items() if k != "gg"
                )
            )

    if not args.skip_planar:
        n2 = 100 if args.quick else 200
        box = ([-25.0, -20.0], [65.0, 60.0])
        grid2 = W.grid_from(*box, [n2, n2])
        spec = WorkspaceSpec("constant-orientation", {"T": R_TRANSITION}, constraint="solve")
        planar = r.workspace_problem(g, spec)
        p2 = W.GGParams(seeds=1000, seed_beta=0.1, Nc=50, nf_max=100, omega=1.01, sigma_init_factor=1 / 6)
        header(f"6.5.2.2 planar constant orientation (solving q_dep), {n2}^2 cells")
        ggp = W.gaussian_growth(planar, grid2, p2, time_budget_s=args.budget, seed=0)
        row("GG", ggp, f"[{ggp.status}]  Java {JAVA_PLANAR_S:.0f} s for {JAVA_PLANAR_POINTS:,} points")
        target = int(ggp.points.shape[0])
        for name, beta in (("uniform", None), ("beta(0.1)", 0.1), ("beta(0.5)", 0.5)):
            res = W.monte_carlo(
                planar, grid2, beta=beta, points=target, time_budget_s=args.budget, capacity=50, seed=1
            )
            row(f"{name} ({target:,} points)", res, f"[{res.status}]")
    print(f"\nload average after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
