"""The lab's picture gallery and its geometric checks.

``python -m app.lab.gallery --out docs/gallery`` (``make gallery``) opens every robot in
headless Chromium on a desktop (1400 x 900) and a phone (390 x 844), takes a PNG of its
"Robot", first-plot and "All" views, and checks each view geometrically (:func:`check_view`):
from the camera the browser reports and the DOM rectangles of the canvas and the control
panel, every plot with its labels and key lies inside the free part of the canvas, no two
plots overlap, and the plots meet the size floors (a single plot at least 45 % of the free
height on a desktop, every plot of "All" at least 220 px). The browser tests run the same
checks (``tests/app/test_lab_gallery_browser.py``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.lab import layout

DESKTOP = {"width": 1400, "height": 900}
PHONE = {"width": 390, "height": 844}
SINGLE_FLOOR = 0.45  # of the free height, desktop single-plot views
ALL_FLOOR_PX = 220.0  # desktop "All" views
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


@dataclasses.dataclass(frozen=True)
class Rect:
    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: Rect, tol: float = 1.0) -> bool:
        return (
            min(self.x1, other.x1) - max(self.x0, other.x0) > tol
            and min(self.y1, other.y1) - max(self.y0, other.y0) > tol
        )

    def inside(self, other: Rect, tol: float = 2.0) -> bool:
        return (
            self.x0 >= other.x0 - tol
            and self.y0 >= other.y0 - tol
            and self.x1 <= other.x1 + tol
            and self.y1 <= other.y1 + tol
        )


def plot_rects(session: Any, vp: layout.Viewport) -> dict[str, tuple[Rect, float]]:
    """For each board the view shows: the rectangle of the plot with its furniture (title,
    axis names, ticks, key) in canvas pixels, and the side of its square, both from the
    camera the client reported."""
    cam = session.client.camera
    out = {}
    for b in session.view_boards(session.view_dropdown.value):
        px = layout.project(b.corners_world(), cam.position, cam.look_at, cam.up_direction, cam.fov, vp)
        x0, y0 = px.min(axis=0)
        x1, y1 = px.max(axis=0)
        side = float(min(x1 - x0, y1 - y0))
        rows = b.key_rows(b.key_columns)
        full = Rect(
            x0 - layout.MARGIN_LEFT_PX + 8,
            y0 - layout.MARGIN_TOP_PX + 8,
            x1 + 2,
            y1 + layout.MARGIN_BOTTOM_PX + layout.KEY_ROW_PX * rows - 4,
        )
        out[b.title] = (full, side)
    return out


def check_view(session: Any, canvas: dict[str, float], panel: dict[str, float] | None) -> list[str]:
    """Problems with the current view (empty when it is fine). ``canvas`` and ``panel`` are
    DOM rectangles (x, y, width, height) of the 3D canvas and the control panel."""
    vp = session.viewport()
    problems = []
    free = Rect(0.0, 0.0, vp.width, vp.height - vp.covered_bottom)
    if panel is not None and panel["width"] > 0:
        if vp.covered_bottom == 0.0:  # desktop: the docked panel sits beside the canvas
            if canvas["x"] + canvas["width"] > panel["x"] + 1:
                problems.append(f"the control panel (x = {panel['x']:.0f}) covers the canvas")
        elif panel["y"] < canvas["y"] + free.y1 - 1:
            problems.append(f"the control sheet (top {panel['y']:.0f}) covers the framed area")
    rects = plot_rects(session, vp)
    view = session.view_dropdown.value
    for title, (r, side) in rects.items():
        if not r.inside(free):
            problems.append(f"{title!r} {r} leaves the free area {free}")
        if vp.covered_bottom == 0.0:
            floor = ALL_FLOOR_PX if view == "All" else SINGLE_FLOOR * free.y1
            if side < floor:
                problems.append(f"{title!r} is {side:.0f} px, below {floor:.0f} px")
    titles = list(rects)
    for i, a in enumerate(titles):
        for b in titles[i + 1 :]:
            if rects[a][0].overlaps(rects[b][0]):
                problems.append(f"{a!r} overlaps {b!r}")
    return problems


def dom_rects(page: Any) -> tuple[dict[str, float], dict[str, float] | None]:
    """The canvas's and the control panel's (or phone sheet's) DOM rectangles."""
    canvas = page.evaluate(
        "() => { const c = [...document.querySelectorAll('canvas')].filter(c => c.width > 0)[0];"
        " const r = c.getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, height: r.height}; }"
    )
    panel = page.evaluate(
        "() => { const t = [...document.querySelectorAll('*')].find(e => e.children.length === 0 &&"
        " e.textContent.trim() === 'ParoLab'); if (!t) return null; let p = t;"
        " while (p.parentElement && p.getBoundingClientRect().height < 100) p = p.parentElement;"
        " const r = p.getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, height: r.height}; }"
    )
    return canvas, panel


def wait_for(predicate: Any, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return bool(predicate())


def show(page: Any, session: Any, view: str) -> None:
    """Pick ``view`` in the View menu through the page (as a student does) and wait until the
    browser reports the camera of that view's layout."""
    if session.mobile and not page.get_by_role("combobox", name="View").first.is_visible():
        page.get_by_text("Robot ·").first.click()  # open the controls row of the phone sheet
    _pick(page, view)
    if session.mobile:  # close the controls again, as a student would, to see the plot
        page.get_by_role("button", name="Collapse panel").first.click()
        page.get_by_role("combobox", name="View").first.wait_for(state="hidden")
        time.sleep(0.5)  # the sheet's collapse animation
    assert wait_for(lambda: session.view_dropdown.value == view), f"View {view!r} not applied"
    tol = 1e-3 * session.extent

    def framed() -> bool:  # the layout is recomputed: the canvas may change meanwhile
        return bool(np.allclose(session.client.camera.look_at, session.view_layout(view).look_at, atol=tol))

    assert wait_for(framed), (
        f"camera of {view!r} not reported ({session.viewport()}): {session.client.camera.look_at} vs"
        f" {session.view_layout(view).look_at}"
    )


def settle(session: Any, timeout: float = 120.0) -> None:
    """Wait until the session's background workers (``Session.workers``: the panels' and the
    FK refresh) are idle (a board's worker starts when the view shows the board: a planning
    or slice board draws a moment later)."""
    for worker in list(session.workers):
        assert worker.wait_idle(timeout), f"a worker of the tab is still busy after {timeout:.0f} s"


def _pick(page: Any, view: str) -> None:
    """Choose ``view`` in the View dropdown (Mantine: click the input, then the option)."""
    page.get_by_role("combobox", name="View").first.click()
    page.get_by_role("option", name=view, exact=True).first.click()


def dismiss_notices(page: Any) -> None:
    """Close the "software WebGL" notice that headless Chromium gets (it is not the lab's)."""
    try:
        page.get_by_text("Software WebGL rendering detected").first.wait_for(timeout=8000)
    except Exception:  # noqa: BLE001 - no notice (a hardware-accelerated browser)
        return
    close_webgl_notice(page)


def close_webgl_notice(page: Any) -> None:
    """Close the "software WebGL" notice if it is shown (on a loaded machine it can come
    after :func:`dismiss_notices` gave up waiting for it)."""
    page.evaluate(
        "() => { for (const e of document.querySelectorAll('*')) {"
        " if (e.children.length === 0 && e.textContent.trim() === 'Software WebGL rendering detected') {"
        " let p = e; while (p && !p.querySelector('button')) p = p.parentElement;"
        " if (p) p.querySelector('button').click(); } } }"
    )


def open_robot(browser: Any, lab: Any, kind: str, viewport: dict[str, int]) -> tuple[Any, Any]:
    """A new page on ``lab`` showing robot ``kind``; returns (page, session)."""
    page = browser.new_page(viewport=viewport)
    page.set_default_timeout(60000)
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before), "no session"
    (cid,) = set(lab.sessions) - before
    if lab.sessions[cid].robot.kind != kind:
        lab.switch_robot(lab.sessions[cid].client, kind)
    s = lab.sessions[cid]
    assert wait_for(lambda: s.robot.kind == kind and bool(s.panels))
    dismiss_notices(page)
    return page, s


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    import robots
    from app.lab.lighting import LIGHTINGS
    from app.lab.server import LabServer
    from app.settings import Settings

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/gallery")
    ap.add_argument("--robots", nargs="*", default=list(robots.REGISTRY))
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--lighting", choices=LIGHTINGS, default="environment", help="the lab's lighting")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    lab = LabServer("127.0.0.1", _free_port(), settings=Settings(lab_lighting=args.lighting))
    failures = 0
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, args=CHROMIUM_ARGS)
            for kind in args.robots:
                for tag, vp in (("desktop", DESKTOP), ("phone", PHONE)):
                    page, s = open_robot(browser, lab, kind, vp)
                    views = ["Robot", *[b.title for b in s.boards.values()][:1], "All"]
                    for view in views if tag == "desktop" else views[:2]:
                        show(page, s, view)
                        settle(s)
                        close_webgl_notice(page)
                        time.sleep(3.0)  # let the software renderer draw the frame (and its tags)
                        name = f"{kind}-{tag}-{_slug(view)}.png"
                        page.screenshot(path=str(out / name))
                        problems = check_view(s, *dom_rects(page))
                        failures += bool(problems)
                        sides = [side for _r, side in plot_rects(s, s.viewport()).values()]
                        size = f" (plots {min(sides):.0f}-{max(sides):.0f} px)" if sides else ""
                        print(f"{name}: {'ok' if not problems else '; '.join(problems)}{size}")
                    page.close()
            browser.close()
    finally:
        lab.stop()
    return 1 if failures else 0


def _slug(view: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in view.lower()).strip("-")[:32]


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


if __name__ == "__main__":
    sys.exit(main())
