"""Trusted hosts and the lab websocket's ``Origin`` check.

A browser reaching the server by a host name the operator did not configure is either
misconfigured or the victim of DNS rebinding (a page of ``evil.example`` whose name now
resolves to 127.0.0.1). :func:`host_trusted` accepts localhost, IP literals (a page loaded
from an IP address cannot be rebound) and the configured names.

viser 1.1.1 builds its websocket server inside its own thread and offers no hook into the
opening handshake (``websockets``' ``origins=`` or ``process_request``). The nearest point is
the websocket server's connect callbacks: they run for every new connection before viser
creates the client or sends it a single message. :func:`install_origin_check` puts a check
first in that list; a browser connection whose ``Origin`` is not the page's own trusted
host:port is closed there with code 1008 (policy violation), so it never gets a session.
Non-browser clients send no ``Origin`` and are let through (they can forge it anyway; the
check protects browsers from other sites).
"""

from __future__ import annotations

import inspect
import ipaddress
import logging
import time
from collections.abc import Iterable
from http import HTTPStatus
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

if TYPE_CHECKING:
    import viser

log = logging.getLogger("parolab.lab")

LOCAL_NAMES = frozenset({"localhost", "localhost.localdomain"})


def host_trusted(host: str, trusted: Iterable[str]) -> bool:
    """Whether a browser may reach us by ``host`` (a bare name or address, no port)."""
    host = host.strip().lower().rstrip(".")
    if not host:
        return False
    if host in LOCAL_NAMES or host.endswith(".localhost"):
        return True
    try:
        ipaddress.ip_address(host)
        return True
    except ValueError:
        pass
    return host in {t.strip().lower().rstrip(".") for t in trusted}


def host_name(header: str | None) -> str:
    """The bare host name of a ``Host`` header (``""`` when it names none)."""
    try:
        parts = urlsplit("//" + (header or "").strip())
        parts.port  # noqa: B018 (raises on a port that is not one)
        return parts.hostname or ""
    except ValueError:  # a port that is not a number or out of range, a bracket left open
        return ""


def trusted_names(settings: object) -> list[str]:
    """The configured names a browser may use: trusted_hosts, lab_url's host, the bind host."""
    names = list(getattr(settings, "trusted_hosts", None) or [])
    lab_url = getattr(settings, "lab_url", None)
    if lab_url:
        names.append(urlsplit(lab_url).hostname or "")
    host = getattr(settings, "host", "")
    if host and host not in ("0.0.0.0", "::"):
        names.append(host)
    return [n for n in names if n]


def origin_allowed(origin: str | None, host_header: str | None, trusted: Iterable[str]) -> bool:
    """A websocket may be opened by a page of the same host:port that it connects to, when
    that host is trusted; a client without ``Origin`` is not a browser."""
    if origin is None:
        return True
    if not host_header:
        return False
    o = urlsplit(origin.strip().lower())
    h = urlsplit("//" + host_header.strip().lower())
    if o.scheme not in ("http", "https") or not o.hostname or not h.hostname:
        return False
    try:
        default = 443 if o.scheme == "https" else 80
        same = (o.hostname, o.port or default) == (h.hostname, h.port or default)
    except ValueError:  # a port that is not a number
        return False
    return same and host_trusted(h.hostname, trusted)


def install_origin_check(
    server: viser.ViserServer,
    trusted: Iterable[str],
    paths: dict[int, str] | None = None,
    hosts: dict[int, str] | None = None,
) -> dict[int, str]:
    """Refuse cross-origin websockets on ``server``; returns the ``client_id -> peer address``
    table of the accepted connections (the hardware token log names the peer; a client
    missing from it was refused, and the caller builds nothing for it). ``paths``, when
    given, receives each accepted connection's request path (a share link's ``/design/<id>``),
    and ``hosts`` the host name its ``Host`` header named (share links use that name)."""
    trusted = list(trusted)
    ws_server: Any = server._websock_server
    live = ws_server._live_connections
    peers: dict[int, str] = {}

    async def check(conn: Any) -> None:
        connection = live.get(conn.client_id)
        if connection is None:
            return
        headers = connection.request.headers
        address = connection.remote_address
        peers[conn.client_id] = f"{address[0]}:{address[1]}" if address else "unknown"
        if paths is not None:
            paths[conn.client_id] = str(connection.request.path)
        if not origin_allowed(headers.get("Origin"), headers.get("Host"), trusted):
            peers.pop(conn.client_id, None)
            await connection.close(1008, "origin not allowed")
        elif hosts is not None:
            host = host_name(headers.get("Host"))
            if host_trusted(host, trusted):
                hosts[conn.client_id] = host

    ws_server._client_connect_cb.insert(0, check)
    return peers


def install_host_check(server: viser.ViserServer, trusted: Iterable[str]) -> None:
    """Answer 400 to any request to the lab's port (viser's HTTP pages and the websocket
    upgrade) whose ``Host`` is not trusted (:func:`host_trusted`), as the REST app does.

    viser keeps no handle on its ``websockets`` server; the server listening on this
    viser's port is found among the live objects once, and its ``process_request`` (which
    serves viser's pages) wrapped."""
    import gc

    from websockets.asyncio.server import Server

    trusted = list(trusted)
    port = server.get_port()

    def listening() -> Server | None:
        return next(
            (
                o
                for o in gc.get_objects()
                if isinstance(o, Server) and any(k.getsockname()[1] == port for k in o.sockets)
            ),
            None,
        )

    ws, deadline = listening(), time.monotonic() + 10.0
    while ws is None and time.monotonic() < deadline:  # one look has missed it (CI, once)
        time.sleep(0.05)
        ws = listening()
    if ws is None:
        raise RuntimeError(f"the lab's websocket server on port {port} was not found")
    serve_page = ws.process_request

    def process_request(connection: Any, request: Any) -> Any:
        if not host_trusted(host_name(request.headers.get("Host")), trusted):
            return connection.respond(
                HTTPStatus.BAD_REQUEST, "Invalid host header: add the name to PAROLAB_TRUSTED_HOSTS\n"
            )
        return None if serve_page is None else serve_page(connection, request)

    ws.process_request = process_request


def guard_gui_updates(interface: Any) -> None:
    """Make the GUI-update handlers of a viser websocket interface (the server's, or one
    client's) drop an update whose value viser cannot cast to its input's type (a client
    sending ``""`` for a number): viser raises inside a task of its own, which logged a
    traceback per message, so any tab could flood the log. One warning line is logged
    instead, and the input keeps its value. Idempotent."""
    from viser.infra._messages import Message

    handlers: dict[type[Message], list[Any]] = interface._incoming_handlers
    for cls, callbacks in handlers.items():
        if cls.__name__ == "GuiUpdateMessage":
            handlers[cls] = [
                cb if getattr(cb, "_parolab_guarded", False) else _guarded(cb) for cb in callbacks
            ]


def _guarded(callback: Any) -> Any:
    async def guarded(client_id: int, message: Any) -> None:
        try:
            result = callback(client_id, message)
            if inspect.isawaitable(result):
                await result
        except (TypeError, ValueError) as exc:
            log.warning(
                "client %s: GUI update of %s refused (%s)", client_id, getattr(message, "uuid", "?"), exc
            )

    guarded._parolab_guarded = True  # type: ignore[attr-defined]
    return guarded


class _MalformedFrames(logging.Filter):
    """Turn the ``websockets`` record of a connection whose handler failed inside viser's
    message consumer (a frame that is not a viser message: not msgpack, a text frame, an
    unknown message type) into one warning line without a traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        if exc is None or record.getMessage() != "connection handler failed":
            return True
        tb = exc.__traceback__
        names = set()
        while tb is not None:
            names.add(tb.tb_frame.f_code.co_name)
            tb = tb.tb_next
        if "_message_consumer" not in names:
            return True
        record.msg = "lab websocket: a malformed message closed its connection (%s: %s)"
        record.args = (type(exc).__name__, str(exc)[:200])
        record.levelno, record.levelname = logging.WARNING, "WARNING"
        record.exc_info, record.exc_text = None, None
        return True


def guard_malformed_frames() -> None:
    """Log a malformed websocket message on the lab's port as one warning line (viser
    raised in its consumer task, and ``websockets`` logged a traceback per connection, so any
    client could flood the log). The connection is closed as before. Idempotent."""
    logger = logging.getLogger("websockets.server")
    if not any(isinstance(f, _MalformedFrames) for f in logger.filters):
        logger.addFilter(_MalformedFrames())
