"""``python -m app`` starts both servers, prints both URLs and the hardware banner, stops
cleanly on Ctrl-C or SIGTERM, and exits with an error when its port is taken. Output is read
on a thread with timeouts (``childproc``), so a hung child fails the test instead of CI."""

import os
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

from childproc import LineReader
from conftest import free_port

ROOT = Path(__file__).resolve().parents[2]
#: long enough for the start-up rule on hardware tokens (at least 16 characters)
TOKEN = "cli-test-token-0123456789"


def start(*args: str, token: str | None = None) -> tuple[subprocess.Popen, LineReader]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("PAROLAB_HARDWARE_TOKEN", None)
    if token is not None:
        env["PAROLAB_HARDWARE_TOKEN"] = token
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", "127.0.0.1", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    return proc, LineReader(proc)


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait(10)


def test_cli_starts_prints_urls_and_stops_on_sigint():
    port, lab_port = free_port(), free_port()
    proc, out = start("--port", str(port), "--lab-port", str(lab_port))
    try:
        out.wait_for(lambda line: "Press Ctrl-C" in line, 90.0)
        text = out.text()
        assert f"http://127.0.0.1:{port}/" in text
        assert f"http://127.0.0.1:{lab_port}/" in text
        assert "Hardware:" not in text  # no banner without --hardware
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            page = r.read().decode()
        assert "ParoLab" in page and f":{lab_port}" in page
        with urllib.request.urlopen(f"http://127.0.0.1:{lab_port}/", timeout=10) as r:
            assert r.status == 200
        # the Stewart FK's kernels and start system are made ready in the background
        out.wait_for(lambda line: "Stewart FK kernels ready" in line, 120.0)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        assert "ParoLab stopped." in out.wait_closed(10.0)
    finally:
        stop(proc)


def test_cli_control_banner_and_sigterm(tmp_path):
    """With a token the banner says control is enabled (and that the browser stop is not an
    emergency stop); SIGTERM stops both servers like Ctrl-C."""
    port, lab_port = free_port(), free_port()
    absent = tmp_path / "no-such-port"
    proc, out = start(
        "--port", str(port), "--lab-port", str(lab_port), "--hardware", f"bench={absent}", token=TOKEN
    )
    try:
        out.wait_for(lambda line: "Press Ctrl-C" in line, 90.0)
        (banner,) = [line for line in out.lines if line.startswith("Hardware:")]
        assert f"bench on {absent}" in banner and "control enabled" in banner
        assert "READ-ONLY" not in banner and "emergency stop" in banner
        assert TOKEN not in out.text()  # the secret is never printed
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/hardware", timeout=10) as r:
            assert b'"read_only":false' in r.read().replace(b" ", b"")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
        assert "ParoLab stopped." in out.wait_closed(10.0)
        for p in (port, lab_port):  # nothing listens any more (TIME_WAIT from our requests is fine)
            with socket.socket() as s:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.bind(("127.0.0.1", p))
                s.listen()
    finally:
        stop(proc)


def test_cli_port_in_use_exits_with_an_error():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc, out = start("--port", str(port), "--lab-port", str(free_port()))
        try:
            assert proc.wait(timeout=90) == 1
            text = out.wait_closed(10.0)
            assert f"could not start on 127.0.0.1:{port}" in text
            assert "Press Ctrl-C" not in text
        finally:
            stop(proc)
