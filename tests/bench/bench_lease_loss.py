"""How long a frozen or closed lab tab keeps the hardware lease (and the robot armed).

A real headless Chromium opens the lab, takes the lease in the real-robot panel and arms the
emulated robot; then the tab's JavaScript is frozen (CDP ``Debugger.pause``: the page stops
answering, its websocket stays open) or the tab is closed. Prints the time from the freeze or
close until the controller reports stopped, per run and the median.

    python tests/bench/bench_lease_loss.py [--runs 5]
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

from _emulator import KIND, TOKEN, start_emulator, stop_emulator  # noqa: E402
from conftest import CHROMIUM, CHROMIUM_ARGS, free_port, wait_for  # noqa: E402

from app.hardware.driver import HardwareSet  # noqa: E402
from app.lab.panels.real_robot import RealRobotPanel  # noqa: E402
from app.lab.server import LabServer  # noqa: E402
from app.settings import Settings  # noqa: E402


def armed_page(browser, lab):
    """A page whose panel holds the lease with the robot armed; returns it and how many times
    the lease lapsed while the tab was alive (a round trip slower than the probe timeout, on a
    loaded machine with software rendering) in the 2 s before the freeze."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before, 120)
    (cid,) = set(lab.sessions) - before
    lab.switch_robot(lab.sessions[cid].client, KIND)
    assert wait_for(lambda: cid in lab.sessions and lab.sessions[cid].robot.kind == KIND, 120)
    (panel,) = [p for p in lab.sessions[cid].panels if isinstance(p, RealRobotPanel)]
    panel.token_text.value = TOKEN
    spurious = 0
    t0 = time.monotonic()
    while True:
        if panel.lease is None or not panel.link.state().armed:
            if time.monotonic() - t0 > 0.1:
                spurious += 1
                assert spurious < 20, "the tab cannot keep the lease on this machine"
            panel.release()
            panel.toggle_lease()
            assert panel.lease is not None and panel.arm()
            t0 = time.monotonic()
        if time.monotonic() - t0 > 2.0:
            return page, spurious
        time.sleep(0.05)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        emu = start_emulator(Path(tmp) / "robot")
        hw = HardwareSet([f"bench={Path(tmp) / 'robot'}"], token=TOKEN)
        hw.start()
        lab = LabServer("127.0.0.1", free_port(), settings=Settings(hardware_token=TOKEN))
        lab.services["hardware"] = hw
        link = hw.links["bench"]
        results: dict[str, list[float]] = {"frozen": [], "closed": []}
        lapses: list[int] = []
        try:
            assert wait_for(lambda: link.state().connected, 20)
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                for _ in range(a.runs):
                    for how in ("frozen", "closed"):
                        page, spurious = armed_page(browser, lab)
                        lapses.append(spurious)
                        if how == "frozen":
                            cdp = page.context.new_cdp_session(page)
                            cdp.send("Debugger.enable")
                            cdp.send("Debugger.pause")
                        else:
                            page.close()
                        t0 = time.monotonic()
                        assert wait_for(lambda: not link.state().armed, 60, interval=0.01)
                        results[how].append(time.monotonic() - t0)
                        print(f"{how} tab: robot stopped after {results[how][-1]:.2f} s", flush=True)
                        if how == "frozen":
                            page.close()
                browser.close()
        finally:
            lab.stop()
            hw.close()
            stop_emulator(emu)
    print(f"lease lapses while the tab was alive (before each 2 s hold): {lapses}")
    for how, times in results.items():
        print(f"median over {len(times)} runs, {how} tab -> robot stopped: {statistics.median(times):.2f} s")


if __name__ == "__main__":
    main()
