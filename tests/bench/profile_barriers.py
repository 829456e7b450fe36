"""Where the CPU time of the interior-barrier search goes, per node (thesis ch. 7, Algorithm 8).

    .venv/bin/python tests/bench/profile_barriers.py [--only 3rrr-collisions] [--rows 4] [--bands 4]

Runs :func:`kinematics.barriers.grid.find_barriers_strip` in this process on ``--bands``
strips of ``--rows`` full rows of the thesis grid of an experiment of table 7.1 (spread over
its first task axis, so the block holds nodes outside the workspace, on its boundary and on
its barriers, in the proportions of the full grid), with the stages wrapped in
``time.process_time`` counters: the compiled sweep of Algorithm 5 (with the collision test
fused in when collisions are on), its Python wrapper, the clustering of Algorithm 6, the
Jacobians (7.5) of the first visits, the matching of Algorithm 7 (the compiled kernel and its
Python wrapper) and the rest (the strip loop of Algorithm 8). Prints ms of CPU per node for
each stage and the load average. Not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import kinematics.barriers._lazy_match as lazy  # noqa: E402
import kinematics.barriers.clustering as clustering  # noqa: E402
import kinematics.barriers.grid as grid_mod  # noqa: E402
import kinematics.barriers.sampling as sampling  # noqa: E402
import kinematics.barriers.threerrr as threerrr  # noqa: E402
from kinematics.barriers import TaskGrid, find_barriers, find_barriers_strip  # noqa: E402
from robots._barriers import EXAMPLES  # noqa: E402

SPENT: dict[str, float] = defaultdict(float)
CALLS: dict[str, int] = defaultdict(int)


def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        c0 = time.process_time()
        try:
            return fn(*args, **kwargs)
        finally:
            SPENT[name] += time.process_time() - c0
            CALLS[name] += 1

    return wrapper


def instrument() -> None:
    """Wrap the stages (module attributes, so the callers pick up the wrappers)."""
    threerrr.rrr_sweep = timed("sweep kernel", threerrr.rrr_sweep)  # type: ignore[assignment]
    threerrr.rrr_jacobians = timed("jacobians kernel", threerrr.rrr_jacobians)  # type: ignore[assignment]
    grid_mod.sample_manifolds = timed("sampling (all)", sampling.sample_manifolds)  # type: ignore[assignment]
    clustering.scaled_components = timed("clustering kernel", clustering.scaled_components)  # type: ignore[assignment]
    grid_mod.cluster = timed("clustering (all)", clustering.cluster)  # type: ignore[assignment]
    grid_mod.node_manifolds = timed("node (sample + cluster)", grid_mod.node_manifolds)  # type: ignore[assignment]
    lazy._partial_omega = timed("matching kernel", lazy._partial_omega)  # type: ignore[assignment]
    grid_mod.partial_omega = timed("matching (partial_omega)", lazy.partial_omega)  # type: ignore[assignment]
    grid_mod.compare = timed("pairs (compare)", grid_mod.compare)  # type: ignore[assignment]
    # the strip loop's own per-grid sampler and pair matching (this branch on)
    if hasattr(grid_mod, "_match_pair"):
        grid_mod._match_pair = timed("pairs (_match_pair)", grid_mod._match_pair)
        grid_mod.scaled_components = timed("clustering kernel", grid_mod.scaled_components)  # type: ignore[attr-defined]
        sampler = grid_mod._node_sampler

        def node_sampler(*args: Any) -> Callable[..., Any]:
            return timed("node (sample + cluster)", sampler(*args))

        grid_mod._node_sampler = node_sampler


def bands(n0: int, rows: int, count: int) -> list[tuple[int, int]]:
    """``count`` strips of ``rows`` rows spread evenly over 0 .. n0 - 1."""
    starts = [round((k + 0.5) * n0 / count - rows / 2) for k in range(count)]
    return [(max(0, s), min(n0, max(0, s) + rows)) for s in starts]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", default=["3rrr-collisions", "3rrr"], choices=list(EXAMPLES))
    ap.add_argument("--rows", type=int, default=4)
    ap.add_argument("--bands", type=int, default=4)
    ap.add_argument("--plain", action="store_true", help="no stage counters (total only)")
    args = ap.parse_args(argv)
    for ex in EXAMPLES.values():  # compile or load the kernels
        if ex.r == 1:
            find_barriers(ex.problem(), TaskGrid(ex.grid.lower, ex.grid.upper, (3, 3)), ex.params)
    if not args.plain:
        instrument()
    for name in args.only:
        ex = EXAMPLES[name]
        SPENT.clear()
        CALLS.clear()
        nodes = 0
        points = 0
        c0 = time.process_time()
        for a, b in bands(ex.grid.counts[0], args.rows, args.bands):
            r = find_barriers_strip(ex.problem(), ex.grid, ex.params, a, b)
            nodes += r.counts.size
            points += len(r.barriers.point)
        total = time.process_time() - c0
        print(f"{name}: {nodes} nodes, {points} barrier points, {total / nodes * 1e3:.3f} ms CPU/node")
        for key in sorted(SPENT, key=lambda k: -SPENT[k]):
            per, calls = SPENT[key] / nodes * 1e3, CALLS[key] / nodes
            print(f"  {key:<28} {per:7.3f} ms/node  {calls:6.2f} calls/node")
    print(f"load average {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
