"""Where a route's computation runs: inline on the event loop when it is known to be cheap,
else in the thread pool.

A single 2RPR-PR FK costs ~0.3 ms of CPU, while handing it to a pool thread and back costs
about as much again (a queue put, a thread wake-up and a GIL hand-off per request), and 40
pool threads contending for the GIL make the latency tail long. :class:`Offload` keeps, per
route key, a moving average of the CPU time per row (``time.thread_time``: the waiting for
the GIL on a loaded machine is not counted) and runs a call inline when ``rows`` times that
average is under ``inline_s``. Unknown keys, and any call predicted to be long, go to the
pool, so the event loop is never blocked for more than ``inline_s`` by a prediction.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

from starlette.concurrency import run_in_threadpool
from starlette.requests import Request

from app.api.cancel import run_cancellable

T = TypeVar("T")

#: Longest computation (CPU seconds) run on the event loop.
INLINE_S = 0.002


class Offload:
    """Runs ``fn`` inline or in the thread pool by its measured cost per row."""

    def __init__(self, inline_s: float = INLINE_S, alpha: float = 0.2) -> None:
        self.inline_s = inline_s
        self.alpha = alpha
        self._per_row: dict[Hashable, float] = {}
        self._lock = threading.Lock()

    def estimate(self, key: Hashable, rows: int) -> float | None:
        """Predicted CPU seconds of a call of ``rows`` rows, or None if never measured."""
        per_row = self._per_row.get(key)
        return None if per_row is None else per_row * max(1, rows)

    def _measured(self, key: Hashable, rows: int, fn: Callable[..., T], *args: Any) -> T:
        t = time.thread_time()
        try:
            return fn(*args)
        finally:
            per_row = (time.thread_time() - t) / max(1, rows)
            with self._lock:
                old = self._per_row.get(key)
                self._per_row[key] = per_row if old is None else old + self.alpha * (per_row - old)

    async def run(
        self, key: Hashable, rows: int, fn: Callable[..., T], *args: Any, request: Request | None = None
    ) -> T:
        """``fn(*args)``, inline or in the pool; in the pool, stopped at its next
        cancellation checkpoint if the client of ``request`` disconnects."""
        est = self.estimate(key, rows)
        if est is not None and est <= self.inline_s:
            return self._measured(key, rows, fn, *args)
        if request is not None:
            return await run_cancellable(request, self._measured, key, rows, fn, *args)
        return await run_in_threadpool(self._measured, key, rows, fn, *args)


def batch_rows(values: Any) -> int:
    """Rows of a ``{name: number | [numbers]}`` body (1 for a single configuration), read
    without parsing it."""
    if not isinstance(values, dict):
        return 1
    return max([len(v) for v in values.values() if isinstance(v, list)], default=1)
