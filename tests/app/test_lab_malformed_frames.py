"""A malformed websocket message on the lab's port is one warning line, not a traceback
(any client could otherwise flood the log), and the server keeps accepting tabs."""

from __future__ import annotations

import base64
import logging
import os
import socket
from collections.abc import Iterator

import msgspec
import pytest
import viser
from conftest import free_port, wait_for

from app.lab.origin import guard_malformed_frames


@pytest.fixture(scope="module")
def port() -> Iterator[int]:
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    guard_malformed_frames()
    guard_malformed_frames()  # idempotent
    yield server.get_port()
    server.stop()


def _open(port: int) -> socket.socket:
    """A websocket opened by hand (raw socket, viser's subprotocol); the 101 answer read."""
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
            f"Sec-WebSocket-Protocol: viser-v{viser.__version__}\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(4096)
    assert head.startswith(b"HTTP/1.1 101"), head[:200]
    return s


def _frame(opcode: int, payload: bytes) -> bytes:
    """A client frame (masked with a zero key), payload under 126 bytes."""
    assert len(payload) < 126
    return bytes([0x80 | opcode, 0x80 | len(payload)]) + b"\0\0\0\0" + payload


@pytest.mark.parametrize(
    ("opcode", "payload", "error"),
    [
        (0x2, b"\xc1\xff\x00garbage", "DecodeError"),
        (0x2, msgspec.msgpack.encode({"type": "ZzMessage"}), "KeyError"),
        (0x1, b"hello", "AssertionError"),
    ],
    ids=["not-msgpack", "unknown-type", "text-frame"],
)
def test_a_malformed_message_is_one_warning_line(
    port: int, caplog: pytest.LogCaptureFixture, opcode: int, payload: bytes, error: str
) -> None:
    caplog.set_level(logging.INFO, logger="websockets")
    s = _open(port)
    s.sendall(_frame(opcode, payload))
    assert wait_for(lambda: any("malformed" in r.getMessage() for r in caplog.records), timeout=30)
    s.close()
    records = [r for r in caplog.records if r.name.startswith("websockets") and r.levelno >= logging.WARNING]
    assert len(records) == 1, [r.getMessage() for r in records]
    (record,) = records
    assert record.levelno == logging.WARNING and record.exc_info is None
    assert error in record.getMessage() and "\n" not in record.getMessage()
    # the server still opens tabs
    _open(port).close()
