"""3UPS-PU speed and completeness figures. A script, not a test: prints medians.

    .venv/bin/python tests/bench/bench_tricept.py

1. FK of batches of 200 joint vectors (all 28 solutions), one core: median ms per row.
2. Completeness on 60 seeded Tricept-like random designs x 10 poses: rows where a solution
   is missing or repeated (a pair of solutions at nearly the same height).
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

from kinematics import tricept as K  # noqa: E402


def _triangle(rng: np.random.Generator, r0: float, r1: float) -> np.ndarray:
    t = np.radians([90.0, 210.0, 330.0]) + rng.uniform(-0.45, 0.45, 3)
    r = rng.uniform(r0, r1, 3)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.c_[rng.uniform(-2.0, 2.0, n), rng.uniform(-np.pi, np.pi, (n, 2))]


def main() -> None:
    rng = np.random.default_rng(0)
    g = (_triangle(rng, 0.8, 1.2), _triangle(rng, 0.25, 0.7))
    times = []
    for _ in range(5):
        q = K.inverse(g, _poses(rng, 200))
        t0 = time.perf_counter()
        K.forward(g, q)
        times.append((time.perf_counter() - t0) / 200 * 1e3)
    print(
        f"FK, 28 solutions: median {statistics.median(times):.1f} ms per row (load {os.getloadavg()[0]:.1f})"
    )
    bad = rows = designs_bad = 0
    for _ in range(60):
        g = (_triangle(rng, 0.8, 1.2), _triangle(rng, 0.25, 0.7))
        x = _poses(rng, 10)
        f = K.forward(g, K.inverse(g, x))
        d = x[:, None, :] - f.pose
        dist = np.maximum(np.abs(d[..., 0]), np.abs(np.angle(np.exp(1j * d[..., 1:]))).max(-1)).min(-1)
        fail = (f.residual.max(-1) > 1e-9) | (f.multiplicity.max(-1) > 1) | (dist > 1e-8)
        bad += int(fail.sum())
        rows += len(x)
        designs_bad += bool(fail.any())
    print(f"completeness: {rows - bad} of {rows} rows with 28 distinct solutions, residual < 1e-9;")
    print(f"  {designs_bad} of 60 designs have failing rows")


if __name__ == "__main__":
    main()
