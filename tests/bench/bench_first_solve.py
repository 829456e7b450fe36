"""The first Stewart FK of a fresh process (a script, not a test):
``PYTHONPATH=. .venv/bin/python tests/bench/bench_first_solve.py``.

Prints the machine load and:

* a fresh ``python -c`` process's first complete FK (import, start system, kernels) with an
  empty numba cache (the compiler runs) and with the cache that run left;
* ``python -m app``: seconds from the start until the background warm-up reports the kernels
  ready, and the first REST Stewart FK after it (wall, as a student's first request sees it).
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIRST_FK = """
import time
t0 = time.perf_counter()
from robots.stewart import Stewart
r = Stewart(); g = r.default_geometry; q = r.home(g)
t1 = time.perf_counter()
r.fk(g, q)
t2 = time.perf_counter()
r.fk(g, q + 0.01)
t3 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {t3 - t2:.4f}")
"""


def _env(cache: str) -> dict[str, str]:
    return {**os.environ, "NUMBA_CACHE_DIR": cache, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}


def first_fk(cache: str) -> tuple[float, float, float]:
    out = subprocess.run(
        [sys.executable, "-c", FIRST_FK],
        cwd=ROOT,
        env=_env(cache),
        capture_output=True,
        text=True,
        check=True,
    )
    imp, first, second = (float(v) for v in out.stdout.split())
    return imp, first, second


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def server_first_fk(cache: str) -> tuple[float, float, float]:
    """Seconds from ``python -m app`` to "kernels ready", the first REST FK after it and the
    second (the same joints again: the warm start)."""
    port, lab_port = _free_port(), _free_port()
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(port), "--lab-port", str(lab_port)],
        cwd=ROOT,
        env={**_env(cache), "PYTHONUNBUFFERED": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert proc.stdout is not None
        ready, serving = float("nan"), False
        for line in proc.stdout:
            if "Stewart FK kernels ready" in line:
                ready = time.perf_counter() - t0
            serving = serving or "Press Ctrl-C" in line  # both servers accept connections
            if serving and not math.isnan(ready):
                break
        body = json.dumps({"joints": {f"rho{i + 1}": 0.8 for i in range(6)}}).encode()
        req = urllib.request.Request(
            f"http://127.0.0.1:{port}/api/v1/robots/stewart/fk",
            data=body,
            headers={"content-type": "application/json"},
        )
        times = []
        for _ in range(2):
            t = time.perf_counter()
            with urllib.request.urlopen(req, timeout=120) as r:
                assert len(json.loads(r.read())["solutions"]) == 40
            times.append(time.perf_counter() - t)
        return ready, times[0], times[1]
    finally:
        proc.terminate()
        proc.wait(30)


def main() -> None:
    print(f"load average (1, 5, 15 min): {os.getloadavg()}; {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as cache:
        imp, first, second = first_fk(cache)
        print(
            f"python -c, empty numba cache: import {imp:.2f} s, first FK {first:.2f} s "
            f"(compiles), second {1e3 * second:.1f} ms"
        )
        imp, first, second = first_fk(cache)
        print(
            f"python -c, cached kernels: import {imp:.2f} s, first FK {first:.2f} s, "
            f"second {1e3 * second:.1f} ms"
        )
    with tempfile.TemporaryDirectory() as cache:
        for what in ("empty cache", "cached"):
            ready, fk, fk2 = server_first_fk(cache)
            print(
                f"python -m app, {what}: kernels ready {ready:.1f} s after start; first REST FK "
                f"{1e3 * fk:.0f} ms, second {1e3 * fk2:.0f} ms"
            )


if __name__ == "__main__":
    main()
