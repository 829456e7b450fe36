"""Trusted-hosts middleware: a request whose ``Host`` is not localhost, an IP address or a
configured name (``PAROLAB_TRUSTED_HOSTS``, the host of ``lab_url``, the bind host) gets 400,
so a DNS-rebinding page cannot use the API or see its own host reflected into the landing page."""

from __future__ import annotations

from collections.abc import Iterable

from starlette.responses import PlainTextResponse
from starlette.types import ASGIApp, Receive, Scope, Send

from app.lab.origin import host_name, host_trusted, trusted_names

__all__ = ["TrustedHostMiddleware", "trusted_names"]


class TrustedHostMiddleware:
    def __init__(self, app: ASGIApp, trusted: Iterable[str]) -> None:
        self.app = app
        self.trusted = list(trusted)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            raw = dict(scope["headers"]).get(b"host", b"").decode("latin-1")
            if not host_trusted(host_name(raw), self.trusted):
                response = PlainTextResponse(
                    "Invalid host header: add the name to PAROLAB_TRUSTED_HOSTS", status_code=400
                )
                await response(scope, receive, send)
                return
        await self.app(scope, receive, send)
