"""``python -m app`` starts both servers, prints both URLs and stops cleanly on Ctrl-C."""

import os
import signal
import subprocess
import sys
import time
import urllib.request

from conftest import free_port


def test_cli_starts_prints_urls_and_stops_on_sigint():
    port, lab_port = free_port(), free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("PAROLAB_HARDWARE_TOKEN", None)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "app",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--lab-port",
            str(lab_port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if "Press Ctrl-C" in line:
                break
        out = "".join(lines)
        assert f"http://127.0.0.1:{port}/" in out
        assert f"http://127.0.0.1:{lab_port}/" in out
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            page = r.read().decode()
        assert "ParoLab" in page and f":{lab_port}" in page
        with urllib.request.urlopen(f"http://127.0.0.1:{lab_port}/", timeout=10) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        rest = proc.stdout.read()
        assert "stopped" in rest
    finally:
        if proc.poll() is None:
            proc.kill()
