"""Benchmark: does a workspace job keep its time budget, counted from the request?

    .venv/bin/python tests/bench/bench_workspace_budget.py [--repeats 3]

Runs on an in-process Dask cluster (2 workers, as the lab without the REST API) the same
calls the lab's Run button makes (box search limited to a share of the budget, plan, submit
with the deadline click + budget, watch), and the REST path (plan with an explicit box,
submit, wait). Prints, per case, the median seconds from "click" to done, the median set-up
(box search + queue) and the points, against the target budget + 2 s.

1. HyReCRo reachable GG in the lab, budget 8 s (it once took 17.8 s), with the lab's
   default settings and with those of example 6.5.1 (100^3 cells, N_s = 1e4, Nc = 10).
2. Stewart constant-orientation "solve" GG over REST, budget 5 s (it once took 42.6 s for 0 points).
3. Stewart constant-orientation "solve" GG in the lab (the box found by IK sampling), 5 s.

Not collected by pytest (``norecursedirs``).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app import jobs as J  # noqa: E402
from app.lab.panels.workspace import BOX_SHARE, HANDOVER_S  # noqa: E402

STEWART_BODY = {
    "type": "constant-orientation",
    "constraint": "solve",
    "orientation": {"alpha": 0.0, "beta": 0.0, "gamma": -0.5},
    "method": "gg",
    "collisions": True,
    "gg": {"seeds": 2000, "Nc": 5, "seed_beta": None},
}
HYRECRO_BODY = {"type": "reachable", "method": "gg", "collisions": True, "gg": {"seeds": 2000, "Nc": 5}}
#: example 6.5.1's GG settings (it needs minutes: the budget stops it)
HYRECRO_THESIS = {**HYRECRO_BODY, "gg": {"seeds": 10_000, "Nc": 10}}


def lab_run(manager: J.JobManager, kind: str, body: dict, budget: float, around=None, cells: int = 40):
    """The Run button's calls; returns (click to done, set-up, points)."""
    t0, wall = time.monotonic(), time.time()
    body = {**body, "time_budget_s": budget}
    box = J.suggest_box(kind, body, around=around, time_limit_s=BOX_SHARE * budget)
    box = {**box, "cells": [cells] * len(box["min"])}
    plan = dataclasses.replace(
        J.plan_workspace(kind, {**body, "box": box}), deadline=wall + budget - HANDOVER_S
    )
    t_box = time.monotonic() - t0
    job = manager.submit(plan)
    st = manager.wait(job, timeout=10 * budget + 60)
    total = time.monotonic() - t0
    return total, t_box + st.get("setup_s", 0.0), st.get("result", {}).get("points", 0)


def rest_run(manager: J.JobManager, kind: str, body: dict, budget: float, box: dict):
    t0 = time.monotonic()
    job = manager.submit_workspace(kind, {**body, "time_budget_s": budget, "box": box})
    st = manager.wait(job, timeout=10 * budget + 60)
    return time.monotonic() - t0, st.get("setup_s", 0.0), st.get("result", {}).get("points", 0)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    manager = J.JobManager(n_workers=2, processes=False)
    manager.start()
    # compile the HyReCRo maps and the workspace kernels before timing (the lab's cluster
    # warms up at start; the first HyReCRo call in a process compiles for ~30 s)
    J.suggest_box("hyrecro", HYRECRO_BODY, samples=200)
    stewart_box = J.suggest_box("stewart", STEWART_BODY, around=([0.0, 0.0, 0.74], 1.4))
    stewart_box = {**stewart_box, "cells": [40, 40, 40]}
    cases = [
        ("HyReCRo reachable GG, lab", 8.0, lambda: lab_run(manager, "hyrecro", HYRECRO_BODY, 8.0)),
        (
            "HyReCRo thesis GG 100^3, lab",
            8.0,
            lambda: lab_run(manager, "hyrecro", HYRECRO_THESIS, 8.0, cells=100),
        ),
        ("Stewart solve GG, REST", 5.0, lambda: rest_run(manager, "stewart", STEWART_BODY, 5.0, stewart_box)),
        (
            "Stewart solve GG, lab",
            5.0,
            lambda: lab_run(manager, "stewart", STEWART_BODY, 5.0, around=([0.0, 0.0, 0.74], 1.4)),
        ),
    ]
    print(f"{'case':32s} {'budget':>7s} {'done s':>8s} {'set-up s':>9s} {'points':>8s}  within B + 2 s")
    for name, budget, run in cases:
        rows = np.array([run() for _ in range(args.repeats)], dtype=float)
        done, setup, points = np.median(rows, axis=0)
        worst = rows[:, 0].max()
        ok = "yes" if worst <= budget + 2.0 else "NO"
        print(f"{name:32s} {budget:7.1f} {done:8.2f} {setup:9.2f} {points:8.0f}  {ok} (max {worst:.2f})")
    print(f"load average: {os.getloadavg()}")
    manager.close()


if __name__ == "__main__":
    main()
