"""Cooperative cancellation of a long computation by its caller.

A caller that may lose interest (a REST client that disconnects) runs the computation
inside :func:`cancellable` with a function telling whether to stop; long loops call
:func:`checkpoint` between their chunks, which raises :class:`Cancelled` once that function
returns true. The function travels in a context variable, so the maths between the caller
and the loop keeps its signatures; outside :func:`cancellable` a checkpoint costs one
look-up and never raises.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from threading import Event, Thread

import numpy as np

CancelFn = Callable[[], bool]

_CANCEL: ContextVar[CancelFn | None] = ContextVar("parolab_cancel", default=None)


class Cancelled(Exception):
    """The caller of the computation asked it to stop."""


def cancel_requested() -> bool:
    """Whether the caller of the running computation asked it to stop."""
    cancel = _CANCEL.get()
    return cancel is not None and cancel()


def checkpoint() -> None:
    """Raise :class:`Cancelled` if the caller asked to stop."""
    if cancel_requested():
        raise Cancelled("the caller cancelled the computation")


@contextmanager
def cancellable(cancel: CancelFn) -> Iterator[None]:
    """Run the body with ``cancel`` as the stop condition of its checkpoints."""
    token = _CANCEL.set(cancel)
    try:
        yield
    finally:
        _CANCEL.reset(token)


#: seconds between two looks at the stop condition by :func:`stop_flag`'s watcher
WATCH_PERIOD = 0.02


@contextmanager
def stop_flag() -> Iterator[np.ndarray]:
    """A one-element bool array that turns true once the caller asks to stop, for a compiled
    loop that cannot call :func:`checkpoint` (it reads the flag between its chunks).

    The flag is true at once when the stop is already requested; otherwise a watcher thread
    looks at the stop condition every :data:`WATCH_PERIOD` s while the body runs. Outside
    :func:`cancellable` the flag stays false and no thread starts."""
    flag = np.zeros(1, dtype=np.bool_)
    cancel = _CANCEL.get()
    if cancel is None:
        yield flag
        return
    flag[0] = cancel()
    done = Event()

    def watch() -> None:
        while not flag[0] and not done.wait(WATCH_PERIOD):
            flag[0] = cancel()

    watcher = Thread(target=watch, name="cancel-watch", daemon=True)
    watcher.start()
    try:
        yield flag
    finally:
        done.set()
        watcher.join()
