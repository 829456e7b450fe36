"""A JSON response encoded with msgspec (several times faster than ``json.dumps`` for the
large FK batches; NaN and infinity raise :class:`~app.api.errors.NonFiniteResult`, answered with a 422)."""

from __future__ import annotations

import math
from typing import Any

import msgspec
from fastapi.responses import JSONResponse

from app.api.errors import NonFiniteResult

_encoder = msgspec.json.Encoder()


class FastJSONResponse(JSONResponse):
    def render(self, content: Any) -> bytes:
        data = _encoder.encode(content)
        # msgspec writes NaN/inf as null; a non-finite number in a response is a bug.
        if b"null" in data and _has_nan(content):
            raise NonFiniteResult("the result contains NaN or infinity")
        return data


def _has_nan(obj: Any) -> bool:
    if isinstance(obj, float):
        return not math.isfinite(obj)
    if isinstance(obj, dict):
        return any(_has_nan(v) for v in obj.values())
    if isinstance(obj, list | tuple):
        return any(_has_nan(v) for v in obj)
    return False
