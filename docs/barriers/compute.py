"""Compute one experiment of table 7.1 over a Dask LocalCluster and write its npz export.

    .venv/bin/python docs/barriers/compute.py stewart-2d 80 out.npz [--workers 2]

Runs :data:`robots._barriers.EXAMPLES` ``name`` on its task box with ``nodes`` nodes per axis
(the thesis's N_s, sigma_c, sigma_m) and saves the npz of :func:`app.barriers.export_barriers`,
which ``render.py`` draws. Prints the wall time, the CPU seconds the workers spent on the run
(``time.process_time`` in each worker process, after a warm-up that loads the compiled
kernels) and the load average before and after (see also
``tests/bench/bench_barriers.py --cpu``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.barriers import export_barriers, plan_barriers  # noqa: E402
from kinematics.barriers.parallel import find_barriers_dask  # noqa: E402
from robots._barriers import EXAMPLES  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", choices=list(EXAMPLES))
    ap.add_argument("nodes", type=int)
    ap.add_argument("out")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from distributed import Client, LocalCluster

    ex = EXAMPLES[args.name]
    g = ex.grid
    body = {
        "grid": {"min": list(g.lower), "max": list(g.upper), "counts": [args.nodes, args.nodes]},
        "r": ex.r,
        "n_s": ex.params.n_s,
        "sigma_c": ex.params.sigma_c,
        "sigma_m": ex.params.sigma_m,
        "collisions": ex.collisions,
    }
    plan = plan_barriers(ex.kind, body)
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            client.run(_warm_up)
            load0 = os.getloadavg()
            cpu0 = client.run(time.process_time)
            t0 = time.perf_counter()
            result = find_barriers_dask(
                client, plan.problem(), plan.grid, plan.params, parts=4 * args.workers
            )
            seconds = time.perf_counter() - t0
            cpu1 = client.run(time.process_time)
            load1 = os.getloadavg()
    cpu = sum(cpu1[w] - cpu0[w] for w in cpu0)
    data, _ = export_barriers(result, plan, "npz")
    Path(args.out).write_bytes(data)
    nodes = args.nodes**2
    print(
        f"{args.name}: {nodes} nodes in {seconds:.1f} s wall ({seconds / nodes * 1e3:.2f} ms/node, "
        f"{args.workers} workers), {cpu:.1f} s CPU in the workers ({cpu / nodes * 1e3:.2f} ms/node); "
        f"load average {load0[0]:.1f} before, {load1[0]:.1f} after ({load1[1]:.1f} over 5 min)"
    )
    return 0


def _warm_up() -> bool:
    """Load the compiled kernels in a worker (a 3 x 3 run of every example)."""
    from kinematics.barriers import find_barriers
    from kinematics.barriers.grid import TaskGrid

    for ex in EXAMPLES.values():
        if ex.r == 1:
            find_barriers(ex.problem(), TaskGrid(ex.grid.lower, ex.grid.upper, (3, 3)), ex.params)
    return True


if __name__ == "__main__":
    raise SystemExit(main())
