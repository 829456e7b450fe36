"""Compute one experiment of table 7.1 over a Dask LocalCluster and write its npz export.

    .venv/bin/python docs/barriers/compute.py stewart-2d 80 out.npz [--workers 2]

Runs :data:`robots._barriers.EXAMPLES` ``name`` on its task box with ``nodes`` nodes per axis
(the thesis's N_s, sigma_c, sigma_m) and saves the npz of :func:`app.barriers.export_barriers`,
which ``render.py`` draws. Prints the wall time, the CPU seconds per node of the workers are
not measured here (see ``tests/bench/bench_barriers.py --cpu``).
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
            t0 = time.perf_counter()
            result = find_barriers_dask(
                client, plan.problem(), plan.grid, plan.params, parts=4 * args.workers
            )
            seconds = time.perf_counter() - t0
    data, _ = export_barriers(result, plan, "npz")
    Path(args.out).write_bytes(data)
    nodes = args.nodes**2
    print(
        f"{args.name}: {nodes} nodes in {seconds:.1f} s ({seconds / nodes * 1e3:.1f} ms/node wall, "
        f"{args.workers} workers), load {os.getloadavg()[0]:.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
