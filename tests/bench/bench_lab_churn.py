"""Open, switch robot and close N lab tabs quickly (raw websocket clients), then report how
many sessions and panel threads are left behind and how long the server took to settle.

    python tests/bench/bench_lab_churn.py [--tabs 50] [--workers 10] [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "app"))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from conftest import free_port  # noqa: E402
from test_lab_sessions import _app_threads, _churn  # noqa: E402

from app.hardware.driver import HardwareSet  # noqa: E402
from app.lab.server import LabServer  # noqa: E402


def one_run(tabs: int, workers: int, seed: int) -> tuple[int, int, float]:
    with tempfile.TemporaryDirectory() as tmp:
        hw = HardwareSet([f"ghost={Path(tmp) / 'absent'}"])
        hw.start()
        lab = LabServer("127.0.0.1", free_port())
        lab.services["hardware"] = hw
        try:
            baseline = _app_threads()
            _churn(lab.port, tabs, workers, seed)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 20.0:
                if not lab.sessions and _app_threads() == baseline:
                    break
                time.sleep(0.1)
            settle = time.monotonic() - t0
            leaked_threads = len(_app_threads()) - len(baseline)
            return len(lab.sessions), leaked_threads, settle
        finally:
            lab.stop()
            hw.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tabs", type=int, default=50)
    ap.add_argument("--workers", type=int, default=10)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    results = [one_run(a.tabs, a.workers, seed) for seed in range(a.runs)]
    for sessions, threads, settle in results:
        print(
            f"left behind: {sessions} sessions, {threads} threads (settled or gave up after {settle:.1f} s)"
        )
    print(
        f"median over {a.runs} runs of {a.tabs} tabs: {statistics.median(r[0] for r in results)} sessions, "
        f"{statistics.median(r[1] for r in results)} threads"
    )


if __name__ == "__main__":
    main()
