"""The workspace flow in a real headless Chromium: the run shows a percentage and the time
left next to the Run button, the result is drawn at once with a notice saying where, and it
can be hidden and cleared; a 3D workspace is a translucent surface with the fig. 6.9 slice
beside it; the Stewart runs from the lab with the only mode it offers."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from conftest import choose, set_slider, wait_for
from lab_pages import open_session

from kinematics.workspace_views import slice_cells

pytestmark = pytest.mark.browser

TAB = "MC workspace (sampling)"


def _open(browser, lab, jobs, kind: str | None = None):
    lab.services["jobs"] = jobs
    page, s = open_session(browser, lab, kind)
    page.get_by_role("tab", name=TAB).click()
    panel = next(p for p in s.panels if type(p).__name__ == "WorkspacePanel")
    return page, s, panel


def test_run_shows_progress_then_the_result_which_hides_and_clears(browser, lab, lab_jobs):
    page, s, panel = _open(browser, lab, lab_jobs)
    panel.budget.value = 4.0
    panel.cells.value = 30
    seen: list[str] = []
    page.get_by_role("button", name="Run workspace").click()
    # the percentage and the time left are shown while the job runs
    assert wait_for(lambda: seen.append(panel.state.content) or panel.completed == 1, timeout=90)
    running = [t for t in seen if re.search(r"\*\*\d+ %\*\* · about \d+ s left", t)]
    assert running, seen[-5:]
    # drawn at once, with a notice naming the view, and the view switched to it
    assert "mc-workspace-0" in s.boards and list(panel.results) == ["run"]
    board = s.boards["mc-workspace-0"]
    node = board._nodes["points/workspace"]
    assert node.visible and len(node.points) == panel.results["run"][0].boundary_cells
    assert "Sampled workspace 1" in panel.where()
    page.wait_for_selector("text=Workspace ready: in the view 'Sampled workspace 1'", timeout=30000)
    assert s.view_dropdown.value == "Sampled workspace 1"
    assert board.xlabel == "phi [rad]" and board.ylabel == "y [u]"
    # the budget counts from the click: 4 s budget, done within 4 + 2 s
    total = float(re.search(r"Click to done \*\*([\d.]+) s\*\*", panel.info.content).group(1))
    assert total <= 6.0, panel.info.content
    # hide, show, clear from the GUI
    page.get_by_label("Show workspace").click()
    assert wait_for(lambda: not node.visible, timeout=30)
    page.get_by_label("Show workspace").click()
    assert wait_for(lambda: node.visible, timeout=30)
    page.get_by_role("button", name="Clear workspace").click()
    assert wait_for(lambda: not panel.results and not board._nodes["points/workspace"].visible, timeout=30)
    page.close()


def test_stewart_workspace_is_a_surface_with_a_slice_plot(browser, lab, lab_jobs):
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        _stewart_workspace_flow(browser, lab, lab_jobs)
    # each redraw removed the slice's plane once (it was a child of the surface, removed with
    # it, and then removed again: viser warned "already removed")
    assert [str(w.message) for w in seen if "already removed" in str(w.message)] == []


def _stewart_workspace_flow(browser, lab, lab_jobs):
    page, s, panel = _open(browser, lab, lab_jobs, "stewart")
    # only what the Stewart can compute is offered: IK-based constant orientation
    assert list(panel.type.options) == ["constant-orientation"]
    assert list(panel.constraint.options) == ["solve"]
    panel.budget.value = 5.0
    panel.cells.value = 24
    page.get_by_role("button", name="Run workspace").click()
    assert wait_for(lambda: panel.completed == 1, timeout=120)
    assert "**Error**" not in panel.info.content, panel.info.content
    res, plan = panel.results["run"]
    assert res.cells_reached > 50 and plan.axes == ("x", "y", "z")
    mesh = panel._nodes[0]
    assert type(mesh).__name__ == "MeshHandle" and 0 < mesh.opacity < 1
    # "Surface opacity" typed in the page: the surface drawn with it
    set_slider(page, "Surface opacity", 0.6)
    assert wait_for(lambda: mesh.opacity == pytest.approx(0.6), timeout=30), mesh.opacity
    # the surface encloses the reached cells: its vertices span their box (within a cell)
    occ = np.argwhere(res.occupied)
    lo = res.grid.lo + occ.min(axis=0) * res.grid.cell_size
    hi = res.grid.lo + (occ.max(axis=0) + 1) * res.grid.cell_size
    v = np.asarray(mesh.vertices)
    assert np.all(v.min(axis=0) >= lo - res.grid.cell_size) and np.all(
        v.max(axis=0) <= hi + res.grid.cell_size
    )
    # the robot is still drawn, and the slice plot is a board with labelled axes
    assert all(h.visible for h in s._drawing._segments.values())
    board = s.boards["mc-slice-0"]
    assert board.xlabel == "x [m]" and board.ylabel == "y [m]"
    choose(page, "View", board.title)  # a board is drawn once shown
    assert wait_for(lambda: "points/boundary" in board._nodes, 30)
    assert len(board._nodes["points/boundary"].points) > 0
    assert np.isclose(board.xrange[1] - board.xrange[0], board.yrange[1] - board.yrange[0])
    # a slice across x: the plot shows (y, z), at the layer with most cells
    page.get_by_label("Slice across").click()
    page.get_by_role("option", name="x", exact=True).click()
    assert wait_for(lambda: board.xlabel == "y [m]" and board.ylabel == "z [m]", timeout=30)
    counts = res.occupied.reshape(res.grid.cells[0], -1).sum(axis=1)
    k = int((panel.slice_value.value - res.grid.lo[0]) / res.grid.cell_size[0])
    assert counts[k] == counts.max()

    # another layer typed beside "Slice at": the plot shows that layer's boundary cells
    def shows(value: float) -> bool:  # the drawn boundary cells are those of the layer at value
        node = board._nodes.get("points/boundary")  # replaced while a redraw is under way
        if node is None:
            return False
        want = board.to_world(slice_cells(res, 0, value)[1])[:, :2]
        half_cell = 0.5 * res.grid.cell_size[1] * board.size / (board.xrange[1] - board.xrange[0])
        points = np.asarray(node.points)[:, :2]
        return points.shape == want.shape and bool(np.allclose(points, want, atol=half_cell))

    assert wait_for(lambda: shows(float(panel.slice_value.value)), timeout=30)  # layer k, drawn
    k2 = max((j for j in range(len(counts)) if counts[j] and j != k), key=lambda j: counts[j])
    at = float(res.grid.lo[0] + (k2 + 0.5) * res.grid.cell_size[0])
    assert not shows(at)
    set_slider(page, "Slice at", at)
    assert wait_for(lambda: abs(panel.slice_value.value - at) < res.grid.cell_size[0] / 4, timeout=30)
    assert wait_for(lambda: shows(float(panel.slice_value.value)), timeout=30)
    page.get_by_role("button", name="Clear workspace").click()
    assert wait_for(lambda: not panel._nodes and not panel._plane, timeout=30)
    page.close()
