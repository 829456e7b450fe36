"""The design sweep of the workspace tab in a real headless Chromium (thesis 6.2.1.3, figs.
6.2-6.3): bad ranges are refused with a notice, three strokes of the 2RPR-PR give three
overlaid boundaries that grow with l_max, a failing job leaves the others drawn, and a long
sweep is cancelled from the GUI."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import choose, open_workspace_tab, received, wait_for

pytestmark = pytest.mark.browser


def _type(page, label: str, value: float, handle) -> None:
    box = page.get_by_label(label, exact=True)
    box.fill(f"{value:g}")
    box.press("Enter")
    assert received(handle, f"{value:g}"), (label, value, handle.value)


def _sweep(page, sweep, start: float, stop: float, count: int) -> None:
    _type(page, "Sweep from", start, sweep.start)
    _type(page, "Sweep to", stop, sweep.stop)
    _type(page, "Sweep values", count, sweep.count)

    def shown() -> tuple[float, float, float]:
        return sweep.start.value, sweep.stop.value, sweep.count.value

    assert wait_for(lambda: shown() == (start, stop, count)), shown()
    page.get_by_role("button", name="Run sweep").click()


def _refused(page, sweep, text: str) -> None:
    page.wait_for_selector(f"text={text}", timeout=30000)  # the notification
    assert sweep._thread is None or not sweep._thread.is_alive()


def test_sweep_overlays_grow_with_the_stroke_and_cancel(open_lab, lab_jobs, monkeypatch):
    page, s, panel = open_workspace_tab(open_lab, lab_jobs)
    sweep = panel.sweep
    panel.budget.value = 3.0
    panel.cells.value = 30
    # the parameter is picked in the browser; its default range is +-20 % around l_max = 2
    page.get_by_label("Sweep parameter").click()
    page.get_by_role("option", name="l_max", exact=True).click()
    assert wait_for(lambda: sweep.parameter.value == "l_max")
    assert wait_for(lambda: (sweep.start.value, sweep.stop.value) == (1.6, 2.4))

    # bad inputs: a notice, no job, no traceback
    _sweep(page, sweep, 2.5, 1.5, 3)
    _refused(page, sweep, "must be greater than 'from'")
    _sweep(page, sweep, 1.5, 2.5, 9)
    _refused(page, sweep, "whole number from 2 to 8")
    assert sweep.completed == 0 and sweep.sweep_id is None
    _sweep(page, sweep, -1.0, 2.5, 3)  # l_max = -1 is no design
    assert wait_for(lambda: sweep.completed == 1, timeout=60)
    page.wait_for_selector("text=l_max = -1 is not a valid design", timeout=30000)
    assert sweep.sweep_id is None and "**Error**" in sweep.legend.content

    # three strokes, one colour each, overlaid on one board
    _sweep(page, sweep, 1.5, 2.5, 3)
    assert wait_for(lambda: sweep.completed == 2, timeout=120)
    assert [e.value for e in sweep.entries] == [1.5, 2.0, 2.5]
    assert [e.status for e in sweep.entries] == ["done"] * 3, sweep.legend.content
    counts = [e.result.boundary_cells for e in sweep.entries]
    assert min(counts) > 0 and len(set(counts)) == 3
    assert len({e.result.grid.lo.tobytes() + e.result.grid.hi.tobytes() for e in sweep.entries}) == 1
    span_y = [np.ptp(e.result.boundary_points()[:, 1]) for e in sweep.entries]  # axes (phi, y)
    assert span_y[0] < span_y[1] < span_y[2], span_y  # a longer actuator reaches farther
    reached = [e.result.cells_reached for e in sweep.entries]
    assert reached[0] < reached[1] < reached[2], reached
    board = s.boards["design-sweep"]
    # the board is drawn once shown: the View menu frames it
    camera = np.array(s.client.camera.position)
    choose(page, "View", "Design sweep")
    assert wait_for(lambda: not np.allclose(s.client.camera.position, camera))
    assert wait_for(lambda: all(f"points/sweep-{i}" in board._nodes for i in range(3)))
    nodes = [board._nodes[f"points/sweep-{i}"] for i in range(3)]
    assert [len(n.points) for n in nodes] == counts
    assert [tuple(n.colors[0]) for n in nodes] == [(228, 26, 28), (55, 126, 184), (77, 175, 74)]
    assert all(n.visible for n in nodes)
    for hexcode in ("#e41a1c", "#377eb8", "#4daf4a"):
        assert hexcode in sweep.legend.content
    page.wait_for_selector("text=l_max = 2 (blue)", timeout=30000)
    # one toggle per value, and one for the whole sweep
    page.get_by_label("l_max = 2 (blue)").click()
    assert wait_for(lambda: not nodes[1].visible and nodes[0].visible and nodes[2].visible)
    page.get_by_label("Show sweep").click()
    assert wait_for(lambda: not any(n.visible for n in nodes))
    page.get_by_label("Show sweep").click()
    page.get_by_label("l_max = 2 (blue)").click()
    assert wait_for(lambda: all(n.visible for n in nodes))

    # one job fails on its worker: it is listed as failed, the other two are drawn
    submit = lab_jobs._submit  # each value of a sweep goes through it (after the caps' check)
    plans: list = []

    def broken_second(plan, owner):
        plans.append(plan)
        return submit(dataclasses.replace(plan, kind="no-such-robot") if len(plans) == 2 else plan, owner)

    monkeypatch.setattr(lab_jobs, "_submit", broken_second)
    page.get_by_role("button", name="Run sweep").click()
    assert wait_for(lambda: sweep.completed == 3, timeout=120)
    monkeypatch.undo()
    assert [e.status for e in sweep.entries] == ["done", "failed", "done"]
    assert "**failed**" in sweep.legend.content and "no-such-robot" in sweep.legend.content
    assert board._nodes["points/sweep-0"].visible and board._nodes["points/sweep-2"].visible
    assert not board._nodes["points/sweep-1"].visible
    assert sweep.toggles[1].disabled

    # a long classical sweep is cancelled from the GUI; running jobs keep partial workspaces
    panel.method.value = "uniform"
    panel.budget.value = 120.0
    page.get_by_role("button", name="Run sweep").click()
    assert wait_for(lambda: sweep.children and sweep.progress.value > 0, timeout=60)
    page.get_by_role("button", name="Cancel sweep").click()
    assert wait_for(lambda: sweep.completed == 4, timeout=30)
    assert [e.status for e in sweep.entries] == ["cancelled"] * 3, sweep.legend.content
    partial = [e.result for e in sweep.entries if e.result is not None]
    assert partial and all(r.status == "cancelled" and r.seconds < 60 for r in partial)
    assert lab_jobs.status(sweep.sweep_id)["status"] == "cancelled"
    page.close()
