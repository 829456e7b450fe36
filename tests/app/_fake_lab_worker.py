"""A stand-in for a lab worker process (:func:`app.lab.workers._worker_main`) that speaks its
pipe protocol without a lab (stdlib only, so a spawned one starts in a fraction of a second):
``serve`` says ready and answers every command until "stop" or the pipe closes; ``hang``
never says ready (a restart stuck starting); ``mute`` says ready, then never answers (a
restart stuck in an ``on_restart`` call)."""

from __future__ import annotations

import time
from multiprocessing.connection import Connection

#: seconds a stand-in lives at most (a test that forgets one does not leave it for long)
LIFETIME_S = 120.0


def main(conn: Connection, mode: str) -> None:
    deadline = time.monotonic() + LIFETIME_S
    if mode == "hang":
        while time.monotonic() < deadline:
            time.sleep(0.05)
        return
    conn.send(("ready", 1))
    while time.monotonic() < deadline:
        try:
            if not conn.poll(0.05):
                continue
            cmd, _arg = conn.recv()
        except (EOFError, OSError):
            return
        if cmd == "stop":
            return
        if mode == "serve":
            conn.send(("ok", []))
