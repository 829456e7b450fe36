"""Error responses of REST API v1: FieldError and request validation -> 422 naming the field,
and the last resort for numeric failures deep inside the maths.

Every value is checked once at the edge (``robots/`` declared ranges, pydantic), so a
numeric failure that still escapes (an overflow, a singular matrix, a non-finite number in a
response) is a bug in those ranges: it is logged with its traceback and answered with a 422
naming the most extreme number of the request, never with a 500 (which would also make
uvicorn drop the keep-alive connection).
"""

from __future__ import annotations

import json
import logging
import math
from typing import Any

import numpy as np
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response

from app.api.cancel import ClientGone, client_gone_response
from kinematics import FieldError

log = logging.getLogger("parolab.api")

#: Scope key under which :class:`app.api.limits.BodyLimit` keeps the request body.
BODY_KEY = "parolab.body"


class NonFiniteResult(ArithmeticError):
    """A response would contain NaN or infinity."""


#: What counts as a numeric failure (ArithmeticError covers OverflowError,
#: ZeroDivisionError, FloatingPointError and :class:`NonFiniteResult`; LinAlgError and the
#: ValueErrors of numpy/scipy are ValueErrors).
NUMERIC_ERRORS: tuple[type[Exception], ...] = (ArithmeticError, np.linalg.LinAlgError, ValueError)


def field_error_response(exc: FieldError) -> JSONResponse:
    loc = ["body", *exc.field.split(".")]
    return JSONResponse(
        status_code=422,
        content={"detail": [{"loc": loc, "msg": exc.message, "type": "value_error"}]},
    )


def _numbers(obj: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], float]]:
    """(path, value) of every finite non-zero number in a decoded JSON body."""
    if isinstance(obj, bool):
        return []
    if isinstance(obj, int | float):
        try:
            v = float(obj)
        except OverflowError:
            return [(path, math.inf)]
        return [(path, v)] if v != 0 else []
    if isinstance(obj, dict):
        return [n for k, v in obj.items() for n in _numbers(v, (*path, str(k)))]
    if isinstance(obj, list):
        return [n for i, v in enumerate(obj) for n in _numbers(v, (*path, str(i)))]
    return []


def suspect_field(body: bytes | None) -> tuple[str, ...]:
    """The path of the number of ``body`` farthest from 1 in orders of magnitude (the one
    most likely to have overflowed or underflowed), or ``()`` if there is none."""
    if not body:
        return ()
    try:
        data = json.loads(body)
    except ValueError:
        return ()
    nums = _numbers(data)
    if not nums:
        return ()
    path, _ = max(nums, key=lambda n: abs(math.log10(abs(n[1]))) if math.isfinite(n[1]) else math.inf)
    # a batch entry is named by its field (``joints.l1``), not by its index
    while path and path[-1].isdigit():
        path = path[:-1]
    return path


def numeric_failure_response(request: Request, exc: BaseException) -> JSONResponse:
    """422 for a numeric failure; logs it as a bug with the traceback."""
    log.error(
        "numeric failure escaped the input checks (a bug in a declared range): %s %s",
        request.method,
        request.url.path,
        exc_info=exc,
    )
    path = suspect_field(request.scope.get(BODY_KEY))
    where = ".".join(path) or "body"
    msg = (
        f"these values cannot be computed ({type(exc).__name__}: {exc}); "
        f"{where} is the most extreme value, try one closer to the design's scale"
    )
    return JSONResponse(
        status_code=422,
        content={"detail": [{"loc": ["body", *path], "msg": msg, "type": "value_error.numeric"}]},
    )


def install(api: FastAPI) -> None:
    """Register the 422 handlers on ``api``."""

    @api.exception_handler(FieldError)
    async def _field_error(_: Request, exc: FieldError) -> JSONResponse:
        return field_error_response(exc)

    @api.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        errors = [
            {"loc": list(e.get("loc", ())), "msg": e.get("msg", ""), "type": e.get("type", "")}
            for e in exc.errors()
        ]
        return JSONResponse(status_code=422, content={"detail": errors})

    @api.exception_handler(ClientGone)
    async def _client_gone(_: Request, exc: ClientGone) -> Response:
        return client_gone_response()

    async def _numeric(request: Request, exc: Exception) -> JSONResponse:
        return numeric_failure_response(request, exc)

    for exc_type in NUMERIC_ERRORS:
        api.add_exception_handler(exc_type, _numeric)
