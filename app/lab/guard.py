"""A guard for GUI callbacks: while the server writes widget values itself (``with guard:``),
the callbacks those writes trigger see ``bool(guard)`` true and ignore them. Nested and
thread-safe (viser runs callbacks on a thread pool)."""

from __future__ import annotations

import threading


class SyncGuard:
    def __init__(self) -> None:
        self._depth = 0
        self._lock = threading.Lock()

    def __enter__(self) -> SyncGuard:
        with self._lock:
            self._depth += 1
        return self

    def __exit__(self, *_exc: object) -> None:
        with self._lock:
            self._depth -= 1

    def __bool__(self) -> bool:
        return self._depth > 0
