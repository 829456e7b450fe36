"""HyReCRo timings (a script, not a test): ``.venv/bin/python tests/bench/bench_hyrecro.py``.

Prints the median over repeats of Algorithm 1 (R_f) for examples 5.4.6.1 (four branches) and
5.4.6.2 (two branches) at 5e4 samples per branch (target <= 50 ms; the thesis needed 2.35 s
and 4.47 s), the collision-filtered R_f, and FK / closed-form IK / PSIK throughput.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from kinematics import hyrecro as K
from kinematics.hyrecro import collision as C

G = (4.0, 4.0, 19.0, 6.0, 15.6, 16.0)
T_EX1 = np.array(
    [
        [0, 0, -1, -20],
        [np.sin(np.pi / 3), np.cos(np.pi / 3), 0, 5],
        [np.cos(np.pi / 3), -np.sin(np.pi / 3), 0, 30],
        [0, 0, 0, 1.0],
    ]
)
T_EX2 = np.array([[0, 1, 0, 11], [-1, 0, 0, -11], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def median_ms(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median wall ms, median CPU ms of this process): on a shared machine the CPU time is
    what the timing targets bound; the wall time includes waiting for a core."""
    fn()  # warm-up
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return 1e3 * float(np.median(wall)), 1e3 * float(np.median(cpu))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--samples", type=int, default=50_000)
    args = ap.parse_args()
    n = args.samples
    rng = np.random.default_rng(0)
    print(f"R_f (Algorithm 1), {n} samples per branch, medians of {args.repeats}:")
    for name, T in (("5.4.6.1 (Case 1, 4 branches)", T_EX1), ("5.4.6.2 (Case 2, 2 branches)", T_EX2)):
        med, lo = median_ms(lambda T=T: K.feasible_region(G, T, n, rng), args.repeats)
        sizes = [len(r.points) for r in K.feasible_region(G, T, n, np.random.default_rng(0))]
        print(f"  {name}: {med:7.1f} ms wall, {lo:.1f} ms CPU  points per branch {sizes}")

    def rf_collisions() -> None:
        for r in K.feasible_region(G, T_EX1, n, rng):
            if len(r.points):
                s = K.posture_at(G, T_EX1, r.points, float(r.sigma1), float(r.sigma2))
                C.postures_collide(G, s.intermediate, s.joints[:, 8:])

    med, lo = median_ms(rf_collisions, max(3, args.repeats // 3))
    print(f"  5.4.6.1 with leg collisions (SAT): {med:7.1f} ms wall, {lo:.1f} ms CPU")

    m = 100_000
    q = np.empty((m, 10))
    q[:, :8] = 19 + 6 * rng.random((m, 8))
    q[:, 8:] = rng.uniform(-np.pi, np.pi, (m, 2))
    f = K.forward(G, q)
    med, _ = median_ms(lambda: K.forward(G, q), 5)
    print(f"FK: {m / med * 1e3:,.0f} configurations/s ({med:.1f} ms for {m})")
    it = f.intermediate
    T = f.T_B_A
    med, _ = median_ms(lambda: K.inverse(G, T, it[:, 4], it[:, 9], it[:, 1], it[:, 5], -1.0, 1.0), 5)
    print(f"IK (closed form, one branch): {m / med * 1e3:,.0f} poses/s ({med:.1f} ms for {m})")
    mu, om = 10 + 20 * rng.random(m), rng.uniform(0.3, 2.8, m)
    med, _ = median_ms(lambda: K.psik(G, "A", mu, om, 22.0, 22.0), 5)
    print(f"PSIK: {m / med * 1e3:,.0f} problems/s ({med:.1f} ms for {m})")
    k = 2000
    med, _ = median_ms(lambda: C.postures_collide(G, it[:k], q[:k, 8:]), 5)
    print(f"Leg collisions (SAT, batch): {k / med * 1e3:,.0f} postures/s")
    cub = C.robot_cuboids(G, K.leg_frames(G, it[0], q[0, 8:]), it[0])
    med, _ = median_ms(lambda: C.self_collisions(cub), 20)
    print(f"Leg collisions (python-fcl, one posture): {med * 1e3:.0f} us")


if __name__ == "__main__":
    main()
