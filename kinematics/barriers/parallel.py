"""Algorithm 8 spread over a Dask cluster (the parallelisation suggested at the end of 7.2.4).

The grid is cut into strips along its first task axis (:func:`kinematics.barriers.grid.strips`,
the partition of fig. 7.9); each strip is one task on a ``distributed.Client`` (a LocalCluster
or a remote scheduler; the workers need this package). Results are assembled as strips
finish, so a cancelled run still returns the strips already computed (``done`` marks them).
"""

from __future__ import annotations

from typing import Any

from kinematics.barriers.grid import (
    DEFAULT_PARAMS,
    BarrierParams,
    BarrierResult,
    CancelFn,
    ProgressFn,
    StripResult,
    TaskGrid,
    assemble,
    find_barriers_strip,
    strips,
)
from kinematics.barriers.sampling import RedundantProblem

#: strips per worker: several, so a slow strip (one crossing many manifolds) does not leave
#: the other workers idle at the end
STRIPS_PER_WORKER = 4


def default_parts(client: Any, n0: int) -> int:
    """Number of strips for ``client``'s workers (at least one, at most one row each)."""
    workers = max(1, len(client.scheduler_info().get("workers", {})))
    return max(1, min(n0, STRIPS_PER_WORKER * workers))


def find_barriers_dask(
    client: Any,
    problem: RedundantProblem,
    grid: TaskGrid,
    params: BarrierParams = DEFAULT_PARAMS,
    parts: int | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> BarrierResult:
    """Algorithm 8 with one Dask task per strip; ``progress`` gets the fraction of strips
    done, ``cancel`` is polled between strips (cancelling the rest and returning the partial
    result)."""
    from distributed import as_completed

    spans = strips(grid.counts[0], parts if parts is not None else default_parts(client, grid.counts[0]))
    futures = [client.submit(find_barriers_strip, problem, grid, params, a, b, pure=False) for a, b in spans]
    done: list[StripResult] = []
    try:
        pending = as_completed(futures, with_results=False)
        for fut in pending:
            done.append(fut.result())
            if progress is not None:
                progress(len(done) / len(spans))
            if cancel is not None and cancel():
                break
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
    return assemble(grid, done)
