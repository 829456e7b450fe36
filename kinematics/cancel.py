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
