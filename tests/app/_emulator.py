"""The controller emulator on a pty for the hardware tests that are not about the protocol
(those, and the firmware builds, are in ``test_hardware.py``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "correct-horse-battery-staple"  #: a server token long enough to be accepted
KIND = "5r"


def start_emulator(link: Path, kind: str = KIND) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.hardware.emulator", "--robot", kind, "--link", str(link)],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stdout.readline().startswith("PTY ")
    return proc


def stop_emulator(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
