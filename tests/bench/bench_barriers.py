"""Benchmark of the interior-barrier search (thesis ch. 7, table 7.1) on a Dask LocalCluster.

    .venv/bin/python tests/bench/bench_barriers.py [--fraction 1.0] [--workers 1 2] [--only 3rrr]

For each experiment of table 7.1 (Stewart 1D and 2D, 3RRR, each with and without
collisions) the grid of the thesis (400^2 / 160^2 / 200^2 nodes, N_s = 400 / 60 / 200,
sigma_c = 1.5, sigma_m = 15 / 15 / 2) is run with Algorithm 8 over a LocalCluster
of 1 and 2 single-threaded workers; the time is printed next to the thesis's (8 cores, Java,
MPJ Express) and the target on this 2-core machine. ``--fraction f`` runs about f of the
nodes per axis (f^2 of the nodes) and also prints the time scaled to the full grid (the cost
is proportional to the number of nodes), marked "scaled".

``--cpu`` instead measures the CPU time per node in this process (3 blocks of 8 x 8 nodes at
the thesis's spacing, inside the task box) and prints the full grid's CPU minutes and their
ideal share on 2 cores: an estimate that a loaded machine does not distort as much as wall
time.

Not collected by pytest; prints a table and the load average.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from kinematics.barriers import find_barriers  # noqa: E402
from kinematics.barriers.parallel import find_barriers_dask  # noqa: E402
from robots._barriers import EXAMPLES, TaskGrid  # noqa: E402

TARGET_MIN = {"stewart-1d": 2.0, "stewart-2d": 20.0, "3rrr": 1.0}


def target(name: str) -> float:
    """The target minutes on 2 cores of an experiment (collisions share the target)."""
    return TARGET_MIN[name.removesuffix("-collisions")]


def warm_up() -> None:
    """Compile (or load) the numba kernels in this process."""
    for ex in EXAMPLES.values():
        find_barriers(ex.problem(), TaskGrid(ex.grid.lower, ex.grid.upper, (3, 3)), ex.params)


def _worker_warm_up() -> bool:
    warm_up()
    return True


def cpu_estimates(names: list[str]) -> None:
    """CPU time per node of each experiment, extrapolated to the thesis's grid."""
    import numpy as np

    head = ("experiment", "cpu/node", "full grid", "2 cores", "thesis 8c", "target 2c")
    print(f"{head[0]:<24} {head[1]:>9} {head[2]:>12} {head[3]:>9} {head[4]:>9} {head[5]:>9}")
    for name in names:
        ex = EXAMPLES[name]
        g = ex.grid
        step = (np.array(g.upper) - np.array(g.lower)) / (np.array(g.counts) - 1)
        total, nodes = 0.0, 0
        for f in ((0.3, 0.4), (0.5, 0.5), (0.7, 0.6)):
            lo = np.array(g.lower) + step * np.round(np.array(f) * (np.array(g.counts) - 1))
            sub = TaskGrid(tuple(lo), tuple(lo + 7 * step), (8, 8))
            c0 = time.process_time()
            find_barriers(ex.problem(), sub, ex.params)
            total += time.process_time() - c0
            nodes += 64
        per = total / nodes
        full = per * g.counts[0] * g.counts[1]
        print(
            f"{name:<24} {per * 1e3:>7.1f}ms {full / 60:>8.1f}cpu-min {full / 120:>6.1f}min "
            f"{ex.thesis_minutes:>7.1f}min {target(name):>7.1f}min",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fraction", type=float, default=1.0, help="fraction of the nodes per task axis")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--only", nargs="*", default=list(EXAMPLES), choices=list(EXAMPLES))
    ap.add_argument("--cpu", action="store_true", help="CPU time per node, extrapolated (no cluster)")
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from distributed import Client, LocalCluster

    warm_up()
    if args.cpu:
        cpu_estimates(args.only)
        print(f"\nload average {os.getloadavg()}")
        return 0
    print(f"interior barriers, table 7.1; fraction {args.fraction} of the nodes per axis")
    print(
        f"{'experiment':<24} {'fig':>5} {'nodes':>8} {'workers':>7} {'time':>9} {'full grid':>10} "
        f"{'thesis 8c':>9} {'target 2c':>9} {'barrier pts':>11}"
    )
    times: dict[tuple[str, int], float] = {}
    for w in args.workers:
        with LocalCluster(
            n_workers=w, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            with Client(cluster) as client:
                client.run(_worker_warm_up)
                for name in args.only:
                    ex = EXAMPLES[name]
                    grid = ex.scaled(args.fraction)
                    nodes = grid.counts[0] * grid.counts[1]
                    t0 = time.perf_counter()
                    r = find_barriers_dask(client, ex.problem(), grid, ex.params)
                    dt = time.perf_counter() - t0
                    full = dt * (ex.grid.counts[0] * ex.grid.counts[1]) / nodes
                    times[(name, w)] = full
                    scaled = "" if args.fraction == 1.0 else " scaled"
                    thesis, goal = ex.thesis_minutes, target(name)
                    print(
                        f"{name:<24} {ex.figure:>5} {nodes:>8,} {w:>7} {dt:>8.1f}s "
                        f"{full / 60:>7.2f}min{scaled} {thesis:>7.1f}min {goal:>7.1f}min "
                        f"{len(r.barriers.point):>11,}",
                        flush=True,
                    )
    if 1 in args.workers and 2 in args.workers:
        print("\nscaling 1 -> 2 workers (speed-up):")
        for name in args.only:
            print(f"  {name:<24} {times[(name, 1)] / times[(name, 2)]:.2f}x")
    print(f"\nload average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
