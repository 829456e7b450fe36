"""Request-size limit: a pure ASGI middleware that answers 413 to a body over ``max_bytes``.

It refuses at once when ``Content-Length`` says so, and otherwise counts the chunks as they
arrive, so a client cannot make the server buffer more than ``max_bytes`` (a chunked upload
included). The accepted body is kept in the scope under
:data:`app.api.errors.BODY_KEY` (the numeric-failure handler names a field from it) and
replayed to the app; later ``receive`` calls pass through, so a route can still see the
client disconnect.
"""

from __future__ import annotations

import json
from typing import Any

from app.api.errors import BODY_KEY

#: Default body limit: a batch of 100 000 joint vectors of 10 joints is ~20 MB of JSON.
MAX_BODY_BYTES = 32 * 1024 * 1024

Scope = dict[str, Any]


class BodyLimit:
    """ASGI middleware: 413 for a request body over ``max_bytes``."""

    def __init__(self, app: Any, max_bytes: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("method") in ("GET", "HEAD", "DELETE", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers") or []).get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_bytes:
            await self._too_large(send)
            return
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_bytes:
                await self._too_large(send)
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        scope[BODY_KEY] = body
        replayed = False

        async def replay() -> dict[str, Any]:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _too_large(self, send: Any) -> None:
        detail = {
            "detail": [
                {
                    "loc": ["body"],
                    "msg": f"request body larger than {self.max_bytes} bytes",
                    "type": "value_error.too_large",
                }
            ]
        }
        payload = json.dumps(detail).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"content-length", str(len(payload)).encode()),
                    (b"connection", b"close"),
                ],
            }
        )
        await send({"type": "http.response.body", "body": payload})
