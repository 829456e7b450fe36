"""The Dask task that runs one job plan on a worker.

Progress and cancellation go through the scheduler's metadata store
(``["parolab", id, "progress" | "cancel" | "started" | "attempts"]``), polled every
:data:`POLL_S`; the manager reads the same keys.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

from app.jobs.kinds import JobPlan

#: How often a worker reports progress / checks for cancellation (seconds).
POLL_S = 0.2
#: Runs of one job: a worker dying once restarts it (visibly); a second death fails it.
MAX_ATTEMPTS = 2
#: Shortest run of a job whose deadline passed while it was queued or set up (seconds).
MIN_RUN_S = 0.3


class WorkerDied(RuntimeError):
    """A job's worker died more often than :data:`MAX_ATTEMPTS` allows."""


def _task(plan: JobPlan, job_id: str) -> Any:
    """The Dask task: run ``plan`` reporting progress and honouring cancellation, both via
    the scheduler's metadata store (``["parolab", id, "progress" | "cancel"]``)."""
    from distributed import get_client

    client = get_client()
    key = ["parolab", job_id, "attempts"]
    attempt = int(client.get_metadata(key, default=0)) + 1
    client.set_metadata(key, attempt)
    if attempt > MAX_ATTEMPTS:
        raise WorkerDied(f"the worker running this job died {attempt - 1} times; not retried again")
    client.set_metadata(["parolab", job_id, "started"], time.time())
    client.set_metadata(["parolab", job_id, "progress"], 0.0)
    last = {"p": 0.0, "c": 0.0, "cancelled": False}

    def progress(fraction: float) -> None:
        now = time.monotonic()
        if now - last["p"] >= POLL_S:
            last["p"] = now
            client.set_metadata(["parolab", job_id, "progress"], float(fraction))

    def cancel() -> bool:
        now = time.monotonic()
        if not last["cancelled"] and now - last["c"] >= POLL_S:
            last["c"] = now
            flag = client.get_metadata(["parolab", job_id, "cancel"], default=False)
            last["cancelled"] = bool(flag)
        return bool(last["cancelled"])

    if plan.deadline is not None:
        left = max(MIN_RUN_S, plan.deadline - time.time())
        plan = replace(plan, time_budget_s=min(plan.time_budget_s, left))
    result = plan.run(progress, cancel)
    client.set_metadata(["parolab", job_id, "progress"], 1.0)
    return result


# ----------------------------------------------------------------------------- manager
