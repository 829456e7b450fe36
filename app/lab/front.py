"""The lab's one port in front of several worker processes.

:class:`LabFront` accepts the lab's HTTP requests and websockets on the public port and
relays each connection, byte for byte, to one worker's viser server on 127.0.0.1. It reads
only the request head to choose the worker: a websocket (a tab) goes to the worker with the
fewest open tabs, a plain HTTP request (the page, its scripts) to the next worker in turn.
A connection stays with its worker until it closes, so a tab's session lives in one process
and the ``Host``, ``Origin`` and request path (a share link's ``/design/<id>``) reach the
worker unchanged: its Origin check and share links work as on a single server.

The relay runs on its own asyncio loop in a daemon thread; its cost is a copy of each frame
(the lab sends about 1 kB per slider move).
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import threading
from collections.abc import Sequence

#: request heads longer than this are refused (a browser's is well under 8 kB)
MAX_HEAD_BYTES = 64 * 1024
#: seconds a client may take to send its request head
HEAD_TIMEOUT_S = 30.0
#: bytes relayed per read
CHUNK = 256 * 1024


def is_websocket(head: bytes) -> bool:
    """Whether an HTTP request head asks for a websocket upgrade."""
    for line in head.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"upgrade" and b"websocket" in value.strip().lower():
            return True
    return False


class LabFront:
    """Relay connections on ``host:port`` to the viser servers on 127.0.0.1 ``ports``."""

    def __init__(self, host: str, port: int, ports: Sequence[int]) -> None:
        if not ports:
            raise ValueError("ports: a front needs at least one worker")
        self.host = host
        self.ports = list(ports)
        #: open websockets (tabs) per worker
        self.tabs = [0] * len(self.ports)
        #: per worker slot, how often its process was replaced (a tab of an earlier process
        #: that closes late is not counted against the new one)
        self._gen = [0] * len(self.ports)
        self._turn = itertools.cycle(range(len(self.ports)))
        self._mu = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._server: asyncio.Server | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(port,), name="lab-front", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    @property
    def port(self) -> int:
        assert self._server is not None
        return int(self._server.sockets[0].getsockname()[1])

    def _run(self, port: int) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(asyncio.start_server(self._serve, self.host, port))
        except OSError as exc:  # the port is taken
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        self._loop.run_forever()
        self._server.close()
        self._loop.run_until_complete(self._server.wait_closed())
        self._loop.close()

    def replace(self, w: int, port: int) -> None:
        """Worker ``w`` now listens on ``port`` (a restarted process): new connections go
        there, and it starts with no tabs (those of the dead process are not counted)."""
        with self._mu:
            self.ports[w] = port
            self.tabs[w] = 0
            self._gen[w] += 1

    def _choose(self, websocket: bool, skip: frozenset[int] = frozenset()) -> tuple[int, int, int] | None:
        """The worker for a new connection, none of ``skip`` (workers that refused it), as
        (worker, its port, its generation); None when every worker has refused."""
        with self._mu:
            alive = [i for i in range(len(self.ports)) if i not in skip]
            if not alive:
                return None
            if not websocket:
                for _ in range(len(self.ports)):
                    w = next(self._turn)
                    if w not in skip:
                        return w, self.ports[w], self._gen[w]
            w = min(alive, key=lambda i: (self.tabs[i], i))
            self.tabs[w] += 1
            return w, self.ports[w], self._gen[w]

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), HEAD_TIMEOUT_S)
        except (asyncio.IncompleteReadError, asyncio.LimitOverrunError, TimeoutError, ConnectionError):
            writer.close()
            return
        if len(head) > MAX_HEAD_BYTES:
            writer.close()
            return
        ws = is_websocket(head)
        refused: set[int] = set()
        while True:  # a worker that has died refuses: the next one takes the connection
            chosen = self._choose(ws, frozenset(refused))
            if chosen is None:
                writer.write(
                    b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
                )
                with contextlib.suppress(ConnectionError):
                    await writer.drain()
                writer.close()
                return
            w, port, gen = chosen
            try:
                up_reader, up_writer = await asyncio.open_connection("127.0.0.1", port)
                break
            except OSError:
                refused.add(w)
                if ws:
                    self._left(w, gen)
        try:
            up_writer.write(head)
            await asyncio.gather(_pipe(reader, up_writer), _pipe(up_reader, writer))
        finally:
            for wr in (writer, up_writer):
                wr.close()
            if ws:
                self._left(w, gen)

    def _left(self, w: int, gen: int) -> None:
        with self._mu:
            if self._gen[w] == gen:
                self.tabs[w] -= 1

    def stop(self) -> None:
        """Stop accepting and relaying (the workers are stopped by their owner)."""
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10)


async def _pipe(src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
    """Copy ``src`` to ``dst`` until ``src`` ends, then end ``dst``'s sending side."""
    try:
        while data := await src.read(CHUNK):
            dst.write(data)
            await dst.drain()
    except (ConnectionError, OSError):
        pass
    finally:
        with contextlib.suppress(OSError, RuntimeError):
            if dst.can_write_eof():
                dst.write_eof()
