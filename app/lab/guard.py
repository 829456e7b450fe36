"""A guard for GUI callbacks: while the server writes widget values itself (``with guard:``),
the callbacks those writes trigger see ``bool(guard)`` true and ignore them. Nested and
thread-safe (viser runs callbacks on a thread pool). :class:`TypedBoxes` keeps the server's
write-backs off the values a student has just typed."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Coroutine, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager, nullcontext
from typing import TypeVar

import numpy as np
from viser import GuiEvent, GuiInputHandle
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


class TabClosed(Exception):
    """Raised on entering :meth:`TabAlive.drawing` once the tab has gone: a background job
    stops there (the :class:`app.lab.panels.blocks.Worker` ends it quietly)."""


class TabAlive:
    """The one guard of a tab's writes from outside its event loop (one per session): a
    write to the tab's GUI or scene from another thread runs inside ``with alive.drawing():``,
    which holds a lock that :meth:`close` also takes, and enters only while the tab is open
    (``connected()``: viser marks the socket done before the lab's disconnect callback runs).
    So no write starts after the close, and none is under way when the tab's widgets are reset.

    The socket may still close in the middle of an admitted write (the browser leaves when it
    likes): the rest of that write goes to a connection nobody reads, which is harmless, so
    an admitted write runs inside ``dead_writes()`` (viser's ``sanctioned_dead_writes``, which
    keeps its "Queued a ... on a closed connection" warning for writes that start on a gone
    tab: those are the bugs). :meth:`admitted` is the same check without the lock, for the
    event path (a redraw under the session's lock, which ``Session.close`` takes instead).

    Reentrant: a drawing may call code that draws (``Session.status``)."""

    def __init__(
        self,
        connected: Callable[[], bool] = lambda: True,
        dead_writes: Callable[[], AbstractContextManager[object]] = nullcontext,
    ) -> None:
        self._connected = connected
        self._dead_writes = dead_writes
        self._lock = threading.RLock()
        self._closed = False

    @property
    def open(self) -> bool:
        """Whether the tab may still be written to (a check without the lock)."""
        return not self._closed and self._connected()

    @contextmanager
    def admitted(self) -> Iterator[None]:
        """A write admitted while the tab is open (:class:`TabClosed` otherwise), without the
        lock: for writes already ordered against the close by another lock."""
        if not self.open:
            raise TabClosed
        with self._dead_writes():
            yield

    @contextmanager
    def drawing(self) -> Iterator[None]:
        """Hold the guard for a write; :class:`TabClosed` instead once the tab has gone."""
        with self._lock, self.admitted():
            yield

    def close(self) -> None:
        """Refuse every later drawing; returns once a drawing under way has finished."""
        with self._lock:
            self._closed = True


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


class TypedBoxes:
    """Number boxes a student types into and the server also writes (the IK pose, shown
    again after every redraw), so that no write-back replaces a value the student typed.

    viser sets a box's value when the tab's message arrives, on its event loop, and runs the
    sync callback that acts on it later, on a thread pool; a redraw under way there, solved
    from the values read before that message, would write its older value over the typed
    one. So each box counts the student's edits on the event loop (an ``async`` callback,
    which viser awaits in the message's own handler); an action marks the edits it
    :meth:`read`; and :meth:`show` writes on the event loop too, between two messages,
    skipping every box with an edit that the action which called it had not read. Call
    :meth:`read` and :meth:`show` under the lock that orders the actions (the session's)."""

    def __init__(self, handles: Sequence[GuiInputHandle[float]], alive: TabAlive | None = None) -> None:
        self.handles = list(handles)
        self._alive = TabAlive() if alive is None else alive  #: the tab's: no write once it has gone
        self._mu = threading.Lock()
        self._edits = [0] * len(self.handles)  #: the student's edits, counted on the event loop
        self._read = [0] * len(self.handles)  #: the edits read by the actions so far
        self._loop: asyncio.AbstractEventLoop | None = (
            self.handles[0]._impl.gui_api._event_loop if self.handles else None
        )
        for i, h in enumerate(self.handles):
            h.on_update(self._counter(i))

    def _counter(self, i: int) -> Callable[[GuiEvent[GuiInputHandle[float]]], Coroutine[None, None, None]]:
        async def count(event: GuiEvent[GuiInputHandle[float]]) -> None:
            if event.client is not None:  # not the server's own write
                with self._mu:
                    self._edits[i] += 1

        return count

    def edits(self) -> tuple[int, ...]:
        """The student's edits per box so far (tests wait on them as the server's receipt)."""
        with self._mu:
            return tuple(self._edits)

    def pending(self) -> set[int]:
        """Boxes with an edit that no action has read yet."""
        with self._mu:
            return {i for i, (e, r) in enumerate(zip(self._edits, self._read, strict=True)) if e != r}

    def read(self) -> np.ndarray:
        """The boxes' values for an action; marks the edits counted so far as read. The counts
        are taken before the values: an edit landing in between stays unread (its own
        callback reads it next), never marked read with its value unseen."""
        with self._mu:
            edits = list(self._edits)
        values = np.array([float(h.value) for h in self.handles])
        with self._mu:
            self._read = [max(r, e) for r, e in zip(self._read, edits, strict=True)]
        return values

    def show(self, values: np.ndarray, digits: int) -> None:
        """Write ``values`` rounded to ``digits`` decimals, on the event loop, into the boxes
        without an edit unread now, and not already showing the value to that precision (a
        typed 0.12345 stays, not 0.1235)."""
        with self._mu:
            seen = list(self._read)
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        shown = [round(float(v), digits) for v in values]
        try:
            loop.call_soon_threadsafe(self._write, seen, shown, 0.5 * 10.0**-digits)
        except RuntimeError:  # the server's loop has stopped: no tab to show it to
            return

    def _write(self, seen: list[int], values: list[float], tol: float) -> None:
        # on the event loop, later than show: the tab may have closed in between (its socket
        # is marked done on this loop, so the check holds for the whole write)
        if not self._alive.open:
            return
        for h, n, v, e in zip(self.handles, seen, values, self._edits, strict=True):
            if e == n and abs(float(h.value) - v) > tol:
                set_value(h, v)
