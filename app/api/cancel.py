"""Long synchronous routes stop when their client disconnects.

:func:`run_cancellable` runs a computation in the thread pool under
:func:`kinematics.cancel.cancellable` and meanwhile waits for the ASGI ``http.disconnect``
message. When the client goes first, it sets the computation's stop flag, waits for the
computation to reach its next :func:`kinematics.cancel.checkpoint` (which raises
:class:`kinematics.cancel.Cancelled`) and answers 499 (nobody reads it), so the worker
thread is free again instead of computing a result for nobody.

:func:`cancellable_route` turns a plain ``def`` route into such an ``async`` route, with
the same signature for FastAPI (plus the ``Request`` when the route has none).
"""

from __future__ import annotations

import asyncio
import functools
import inspect
import threading
import typing
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

from fastapi import Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from kinematics.cancel import Cancelled, cancellable

T = TypeVar("T")

#: status of the answer to a client that disconnected (nginx's "client closed request")
CLIENT_CLOSED = 499

_REQUEST = "_parolab_request"


class ClientGone(Exception):
    """The client disconnected before its computation finished."""


async def _disconnected(request: Request) -> None:
    """Return once the client has disconnected (the body was already read)."""
    while (await request.receive())["type"] != "http.disconnect":
        pass


def _run(stop: threading.Event, fn: Callable[..., T], args: tuple[Any, ...], kwargs: dict[str, Any]) -> T:
    with cancellable(stop.is_set):
        return fn(*args, **kwargs)


async def run_cancellable(request: Request, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` in the thread pool, stopped at its next checkpoint when the
    client disconnects (then :class:`ClientGone` is raised, once the thread is done)."""
    stop = threading.Event()
    work = asyncio.ensure_future(run_in_threadpool(_run, stop, fn, args, kwargs))
    watch = asyncio.ensure_future(_disconnected(request))
    try:
        await asyncio.wait({work, watch}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        watch.cancel()
    if work.done():
        return work.result()
    stop.set()
    try:
        await work
    except Cancelled:
        pass
    raise ClientGone(request.url.path)


def client_gone_response() -> Response:
    return Response(status_code=CLIENT_CLOSED)


def cancellable_route(endpoint: Callable[..., T]) -> Callable[..., Awaitable[T]]:
    """An ``async`` route running the plain ``def`` route ``endpoint`` with
    :func:`run_cancellable`. FastAPI reads the wrapper's signature: the endpoint's, with
    its annotations resolved, plus a ``Request`` parameter if it has none."""
    hints = typing.get_type_hints(endpoint, include_extras=True)
    sig = inspect.signature(endpoint)
    params = [p.replace(annotation=hints.get(p.name, p.annotation)) for p in sig.parameters.values()]
    request_name = next((p.name for p in params if p.annotation is Request), None)
    if request_name is None:
        params.append(inspect.Parameter(_REQUEST, inspect.Parameter.KEYWORD_ONLY, annotation=Request))

    @functools.wraps(endpoint)
    async def route(**kwargs: Any) -> T:
        request = kwargs.pop(_REQUEST) if request_name is None else kwargs[request_name]
        return await run_cancellable(request, endpoint, **kwargs)

    route.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=params, return_annotation=hints.get("return", sig.return_annotation)
    )
    del route.__wrapped__  # FastAPI must read __signature__, not the endpoint's
    return route
