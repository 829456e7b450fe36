"""The Stewart FK's compiled kernels and start system made ready in a background thread at
start, one process at a time: the main process and every lab worker warm up, and a file lock
lets the first compile numba's kernels into its on-disk cache while the others wait and then
load them (three processes compiling at once on a fresh checkout took 3x the CPU)."""

from __future__ import annotations

import os
import tempfile

try:
    import fcntl
except ImportError:  # not POSIX: no lock, each process compiles or loads on its own
    fcntl = None  # type: ignore[assignment]

#: the lock file, shared by the processes of one machine
LOCK_PATH = os.path.join(tempfile.gettempdir(), "parolab-stewart-warm-up.lock")


def warm_up_stewart(lock_path: str = LOCK_PATH) -> float:
    """:func:`kinematics.stewart.warm_up` under an exclusive lock on ``lock_path``; returns
    its seconds (the wait for another process's compile not included)."""
    from kinematics.stewart import warm_up

    if fcntl is None:
        return warm_up()
    with open(lock_path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            return warm_up()
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
