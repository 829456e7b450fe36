"""Results shared by the tabs of one lab process.

Some panel analyses depend only on the robot, its geometry and the request, not on the tab:
the Taylor panel analyses the same default singular point in every 2RPR-PR, 3RPR and 2UPS-U
tab that opens. :class:`SharedResults` computes each such result once per process and hands
the same object to every tab that asks (callers treat it as read-only). Concurrent requests
for one key wait for the first caller's computation instead of repeating it; the cache keeps
the :data:`MAX_ENTRIES` most recently used results.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from typing import Any, Generic, TypeVar

import robots

T = TypeVar("T")

#: results kept per cache (least recently used dropped first)
MAX_ENTRIES = 64


class SharedResults(Generic[T]):
    """A thread-safe LRU cache of results, computed once per key."""

    def __init__(self, max_entries: int = MAX_ENTRIES) -> None:
        self.max_entries = max_entries
        self._done: OrderedDict[Hashable, T] = OrderedDict()
        self._running: dict[Hashable, threading.Event] = {}
        self._mu = threading.Lock()
        self.computed = 0  #: results computed (not served from the cache)

    def get(self, key: Hashable, compute: Callable[[], T]) -> T:
        """The result for ``key``: cached, or computed by ``compute()`` (once, however many
        threads ask at the same time; an exception reaches the caller that computed and the
        others then compute themselves)."""
        while True:
            with self._mu:
                if key in self._done:
                    self._done.move_to_end(key)
                    return self._done[key]
                running = self._running.get(key)
                if running is None:
                    self._running[key] = threading.Event()
                    break
            running.wait()
        try:
            value = compute()
            with self._mu:
                self.computed += 1
                self._done[key] = value
                while len(self._done) > self.max_entries:
                    self._done.popitem(last=False)
            return value
        finally:
            with self._mu:
                self._running.pop(key).set()

    def clear(self) -> None:
        with self._mu:
            self._done.clear()
            self.computed = 0

    def __len__(self) -> int:
        with self._mu:
            return len(self._done)


def design_key(kind: str, g: Any, request: Mapping[str, Any]) -> str:
    """A key naming robot ``kind``, geometry ``g`` and the request (JSON: geometries may
    hold arrays)."""
    return json.dumps([kind, robots.geometry_to_dict(g), request], sort_keys=True, default=_plain)


def _plain(v: Any) -> Any:
    tolist = getattr(v, "tolist", None)
    if callable(tolist):
        return tolist()
    raise TypeError(f"cannot key a {type(v).__name__}")


#: Taylor stability analyses (``robot.taylor_stability``) by robot, geometry and request
TAYLOR: SharedResults[dict[str, Any]] = SharedResults()
