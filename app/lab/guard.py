"""A guard for GUI callbacks: while the server writes widget values itself (``with guard:``),
the callbacks those writes trigger see ``bool(guard)`` true and ignore them. Nested and
thread-safe (viser runs callbacks on a thread pool)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TypeVar

from viser import GuiInputHandle
from viser._gui_handles import GuiProgressBarHandle  # not re-exported by viser 1.1.1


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


_T = TypeVar("_T")


def set_value(handle: GuiInputHandle[_T], value: _T) -> None:
    """``handle.value = value`` for a viser GUI input, typed: viser defines the ``value``
    setter apart from its getter, which mypy reads as a read-only property."""
    handle.value = value  # type: ignore[misc]


def set_progress(bar: GuiProgressBarHandle, percent: float) -> None:
    """:func:`set_value` for a progress bar (a button-like input in viser)."""
    bar.value = percent  # type: ignore[misc]


def on_event(action: Callable[[], object]) -> Callable[[object], None]:
    """A viser callback that runs ``action()`` and drops its result (viser's callbacks
    return None or a coroutine)."""

    def callback(_event: object) -> None:
        action()

    return callback
