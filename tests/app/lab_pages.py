"""Opening the lab in a browser page for the browser tests of the workspace flow, the
Geometry tab and the console (a page on the lab, the tab's session, optionally another
robot)."""

from __future__ import annotations

from conftest import wait_for

DESKTOP = {"width": 1400, "height": 900}


def open_session(browser, lab, kind: str | None = None, viewport: dict | None = None, on_page=None):
    """A new page on ``lab`` showing robot ``kind`` (the default robot if None); returns
    ``(page, session)``. ``on_page(page)`` runs before the page loads (to attach listeners)."""
    page = browser.new_page(viewport=viewport or DESKTOP)
    page.set_default_timeout(90000)  # a loaded 2-core machine renders slowly
    if on_page is not None:
        on_page(page)
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before, timeout=60)
    (cid,) = set(lab.sessions) - before
    s = lab.sessions[cid]
    assert wait_for(lambda: bool(getattr(s, "panels", None)), timeout=60)
    if kind is not None and kind != s.robot.kind:
        lab.switch_robot(s.client, kind)
        s = lab.sessions[cid]
    assert kind is None or s.robot.kind == kind
    return page, s


def drag_shots(tab, shots: str, kind: str) -> None:
    """The docs/barriers pictures of a drag on the Barriers board: ``lab-KIND-desktop-drag.png``
    as the page is, then ``lab-KIND-phone-drag.png`` at 390 x 844 with the control panel
    folded off the board."""
    from conftest import choose_view

    from app.lab.gallery import dismiss_notices

    page = tab.page
    dismiss_notices(page)
    page.wait_for_timeout(800)  # the notice's closing animation
    page.screenshot(path=f"{shots}/lab-{kind}-desktop-drag.png")
    page.set_viewport_size({"width": 390, "height": 844})
    choose_view(tab, "Barriers")
    page.get_by_text("ParoLab", exact=True).first.click()  # fold the panel off the board
    page.wait_for_timeout(800)
    page.screenshot(path=f"{shots}/lab-{kind}-phone-drag.png")
