"""Timings of the HyReCRo workspace maps (a script, not a test):

    .venv/bin/python tests/bench/bench_hyrecro_map.py [--samples 1000000] [--repeats 7]

Prints the median wall time of :func:`kinematics.hyrecro.workspace.actuated_map` (with and
without leg collisions) on samples drawn uniformly in the joint limits of the thesis design
6.5.1 (b = p = 4, h = 16, t = 15.6, rho0 = 19, drho = 6; hip angles in [-pi, pi]), warm
(after the first JIT compile), with 1 and with all numba threads, then the first-call time of
a fresh interpreter with an empty numba cache (compiles) and with a filled one (loads).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from kinematics.hyrecro import workspace as H  # noqa: E402

G = (4.0, 4.0, 19.0, 6.0, 15.6, 16.0)
FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from kinematics.hyrecro import workspace as H
t1 = time.perf_counter()
q = np.concatenate([19 + 6 * np.random.default_rng(0).random((1000, 8)), np.zeros((1000, 2))], 1)
H.actuated_map({g}, q, True)
t2 = time.perf_counter()
H.intermediate_map({g}, np.zeros((10, 8)), True)
H.planar_map({g}, 19 + np.zeros((10, 7)), True)
H.narrow_map({g}, q, collisions=True)
t3 = time.perf_counter()
print(f"{{t1 - t0:.2f}} {{t2 - t1:.2f}} {{t3 - t2:.2f}}")
"""


def joints(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([19 + 6 * rng.random((n, 8)), rng.uniform(-np.pi, np.pi, (n, 2))], 1)


def median_s(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (JIT compile or cache load)
    wall = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t0)
    return float(np.median(wall))


def first_call(cache_dir: str) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir, "PYTHONPATH": str(ROOT)}
    code = FIRST_CALL.format(g=G)
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(out.stderr)
    imp, act, rest = out.stdout.split()
    return f"import {imp} s, first actuated_map {act} s, first of the other three maps {rest} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    n = args.samples
    q = joints(n)
    default = numba.get_num_threads()
    print(f"actuated_map on {n:,} samples, median of {args.repeats} (cores: {os.cpu_count()}):")
    for threads in sorted({1, default}):
        numba.set_num_threads(threads)
        for collisions in (True, False):
            t = median_s(lambda c=collisions: H.actuated_map(G, q, c), args.repeats)
            print(
                f"  {threads} thread(s), collisions={collisions!s:5}: {t * 1e3:7.1f} ms"
                f" = {t / n * 1e9:6.0f} ns/sample"
            )
    numba.set_num_threads(default)
    valid = H.actuated_map(G, q, True)[1].mean()
    print(f"  valid fraction (no interference): {valid:.3f}")
    with tempfile.TemporaryDirectory() as d:
        print(f"first call, empty cache:  {first_call(d)}")
        print(f"first call, filled cache: {first_call(d)}")


if __name__ == "__main__":
    main()
