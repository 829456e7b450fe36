"""The workspace panel in a real headless Chromium: run, progress, cancel, export, compare."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import open_workspace_tab, wait_for

pytestmark = pytest.mark.browser


def test_run_export_compare_and_cancel(open_lab, lab_jobs):
    page, s, panel = open_workspace_tab(open_lab, lab_jobs)
    panel.budget.value = 5.0
    panel.cells.value = 30
    page.get_by_role("button", name="Run workspace").click()
    assert wait_for(lambda: panel.completed == 1, timeout=90)
    res, plan = panel.results["run"]
    assert res.method == "gg" and res.cells_reached > 50 and plan.axes == ("phi", "y")
    assert "mc-workspace-0" in s.boards
    page.wait_for_selector("text=boundary", timeout=20000)
    assert "| gg |" in panel.info.content
    # export from the browser button: the CSV of the stored points (with joints) is sent to
    # the tab (this headless Chromium emits no download event for viser's blob link and the
    # "Received" notice closes itself, so the bytes are read on the way out)
    sent: list[tuple[str, bytes]] = []
    original = s.client.send_file_download
    s.client.send_file_download = lambda name, data, **kw: (
        sent.append((name, data)),
        original(name, data, **kw),
    )
    page.get_by_role("button", name="Download points").click()
    assert wait_for(lambda: bool(sent), timeout=30)
    assert sent[0][0] == "workspace-2rpr-pr-gg.csv"
    text = sent[0][1].decode()
    assert text.splitlines()[0] == "phi,y,l1,l2"
    data = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    assert data.shape == (res.points.shape[0], 4)
    # a long classical job is cancelled from the GUI and keeps its partial workspace
    panel.method.value = "uniform"  # then GG again for the comparison below
    panel.budget.value = 120.0
    page.get_by_role("button", name="Run workspace").click()
    assert wait_for(lambda: panel._active and panel.progress.value > 0, timeout=60)
    page.get_by_role("button", name="Cancel").click()
    assert wait_for(lambda: panel.completed == 2, timeout=30)
    res, _ = panel.results["run"]
    assert res.status == "cancelled" and res.seconds < 60 and res.cells_reached > 0
    # side by side at equal time budget: three boards, one table row each
    panel.budget.value = 2.0
    panel.method.value = "gg"
    page.get_by_role("button", name="Compare uniform / β(0.1) / GG").click()
    assert wait_for(lambda: panel.completed == 3, timeout=90)
    assert len(panel.results) == 3
    assert {"mc-workspace-0", "mc-workspace-1", "mc-workspace-2"} <= set(s.boards)
    rows = [ln for ln in panel.info.content.splitlines() if ln.startswith("| ") and "method" not in ln]
    assert [r.split("|")[1].strip() for r in rows] == ["uniform", "beta(0.1)", "gg"]
    # the GUI stays usable after a comparison: a new run replaces the three views
    page.get_by_role("button", name="Run workspace").click()
    assert wait_for(lambda: panel.completed == 4, timeout=90)
    assert list(panel.results) == ["run"]
    assert not any(n.visible for k, n in s.boards["mc-workspace-2"]._nodes.items() if k.startswith("points/"))
    # a comparison cancelled at once: three jobs on two workers, so one is still queued and
    # has no points; the table says so instead of failing the whole comparison
    panel.budget.value = 60.0
    page.get_by_role("button", name="Compare uniform / β(0.1) / GG").click()
    assert wait_for(lambda: len(panel._active) == 3, timeout=60)
    page.get_by_role("button", name="Cancel").click()
    assert wait_for(lambda: panel.completed == 5, timeout=60)
    assert "**Error**" not in panel.info.content
    rows = [ln for ln in panel.info.content.splitlines() if ln.startswith("| ") and "method" not in ln]
    assert len(rows) == 3, rows
    # the two classical samplers run for their 60 s budget, so the click cancelled them; GG
    # stops by itself once the workspace stops growing (0.2 s here) and may be done first, or
    # is still queued behind them on the two workers: the table says which
    assert all("(cancelled)" in r for r in rows[:2]), rows
    assert "cancelled" in rows[2] or "(done)" in rows[2], rows
    page.close()
