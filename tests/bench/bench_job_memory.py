"""Memory held by finished workspace jobs: resident memory of the server process and of the
Dask workers after ``--jobs`` large 2RPR-PR workspaces have finished and been polled. A
script, not a test: prints megabytes.

    .venv/bin/python tests/bench/bench_job_memory.py [--jobs 10] [--points 2000000] [--budget-mb 128]

Run it with ``PYTHONPATH=<older checkout>`` to measure that checkout the same way.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if not os.environ.get("PYTHONPATH"):
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import psutil  # noqa: E402


def rss_mb(pid: int) -> float:
    return psutil.Process(pid).memory_info().rss / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=10)
    ap.add_argument("--points", type=int, default=2_000_000)
    ap.add_argument("--budget-mb", type=float, default=None, help="memory budget of kept results")
    args = ap.parse_args()
    import app
    from app.jobs import JobManager

    body = {
        "method": "uniform",
        "box": {"min": [-3.2, -2.2], "max": [3.2, 2.2], "cells": [500, 400]},
        "points": args.points,
        "cell_capacity": 10,
        "time_budget_s": 600,
    }
    extra = {} if args.budget_mb is None else {"results_budget_bytes": int(args.budget_mb * 2**20)}
    manager = JobManager(n_workers=2, processes=True, **extra)
    manager.start()
    try:
        workers = list(manager.client.run(os.getpid).values())
        before = rss_mb(os.getpid()), sum(rss_mb(p) for p in workers)
        t = time.perf_counter()
        ids = [manager.submit_workspace("2rpr-pr", {**body, "seed": i}) for i in range(args.jobs)]
        states = [manager.wait(j, timeout=1200) for j in ids]
        seconds = time.perf_counter() - t
        gc.collect()
        time.sleep(2)  # let the workers drop released keys
        after = rss_mb(os.getpid()), sum(rss_mb(p) for p in workers)
        points = sum(s.get("result", {}).get("points", 0) for s in states)
        final = [manager.status(j) for j in ids]  # where each result lives now
        stored = [s.get("result", {}).get("stored", "memory (always)") for s in final]
        print(f"checkout: {Path(app.__file__).parents[1]}")
        print(f"{args.jobs} jobs, {points / 1e6:.1f} M points in all, {seconds:.0f} s")
        print(f"server RSS   {before[0]:7.0f} -> {after[0]:7.0f} MB")
        print(f"workers RSS  {before[1]:7.0f} -> {after[1]:7.0f} MB (both workers)")
        print(f"results stored: {', '.join(sorted(set(stored)))} ({stored.count('disk')} on disk)")
    finally:
        manager.close()


if __name__ == "__main__":
    main()
