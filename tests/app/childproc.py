"""Reading a child process's output in tests without ever blocking on it: a daemon thread
collects the lines, and every wait has a timeout (a hung child fails the test, not CI)."""

from __future__ import annotations

import subprocess
import threading
import time
from collections.abc import Callable


class LineReader:
    """Collects ``proc.stdout`` line by line (text mode) on a daemon thread."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self.closed = threading.Event()
        self._new = threading.Condition()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._new:
                self.lines.append(line.rstrip("\n"))
                self._new.notify_all()
        with self._new:
            self.closed.set()
            self._new.notify_all()

    def wait_for(self, predicate: Callable[[str], bool], timeout: float) -> str:
        """The first line (old or new) for which ``predicate`` holds; AssertionError with
        everything read so far if none comes within ``timeout`` s or the output ends."""
        deadline = time.monotonic() + timeout
        seen = 0
        with self._new:
            while True:
                for line in self.lines[seen:]:
                    if predicate(line):
                        return line
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if self.closed.is_set() or left <= 0:
                    why = "output ended" if self.closed.is_set() else f"nothing within {timeout} s"
                    raise AssertionError(f"{why}; child printed: {self.lines}")
                self._new.wait(left)

    def text(self) -> str:
        with self._new:
            return "\n".join(self.lines)

    def wait_closed(self, timeout: float) -> str:
        """Everything printed, once the child has closed its output."""
        assert self.closed.wait(timeout), f"output still open after {timeout} s: {self.lines}"
        return self.text()
