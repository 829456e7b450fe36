"""The gallery's geometric checks in Chromium: every plot face-on, whole, legible and inside
the part of the canvas that the control panel does not cover (desktop and phone)."""

from __future__ import annotations

import pytest
from conftest import free_port

from app.lab import gallery
from app.lab.server import LabServer
from app.settings import Settings

pytestmark = pytest.mark.browser


@pytest.mark.parametrize(
    ("kind", "viewport", "lighting"),
    [
        # the product's default lighting (the HDRI; the suite's other lab pages use "lights",
        # tests/conftest.py), as docs/gallery is taken
        ("2rpr-pr", gallery.DESKTOP, "environment"),
        ("delta", gallery.DESKTOP, "lights"),
        ("hyrecro", gallery.DESKTOP, "lights"),
        ("3rpr", gallery.PHONE, "lights"),
    ],
    ids=["2rpr-pr-desktop", "delta-desktop", "hyrecro-desktop", "3rpr-phone"],
)
def test_views_pass_the_geometric_checks(browser, kind, viewport, lighting):
    lab = LabServer("127.0.0.1", free_port(), settings=Settings(lab_lighting=lighting))
    try:
        _check_views(browser, lab, kind, viewport)
    finally:
        lab.stop()


def _check_views(browser, lab, kind, viewport):
    page, s = gallery.open_robot(browser, lab, kind, viewport)
    try:
        first_plot = next(iter(s.boards.values())).title
        views = ["Robot", first_plot, "All"] if viewport is gallery.DESKTOP else ["Robot", first_plot]
        for view in views:
            gallery.show(page, s, view)
            shown = gallery.plot_rects(s, s.viewport())
            assert len(shown) == len(s.view_boards(view)) == (0 if view == "Robot" else len(shown))
            problems = gallery.check_view(s, *gallery.dom_rects(page))
            assert problems == [], f"{kind} {view}: {problems}"
            hidden = [b for b in s.boards.values() if b not in s.view_boards(view)]
            assert all(not b.visible for b in hidden)  # no half-seen plots at the edges
        if viewport is gallery.PHONE:
            # the sheet opens as a bar: the controls row is collapsed, the status line shows
            assert not page.get_by_role("combobox", name="View").first.is_visible()
    finally:
        page.close()
