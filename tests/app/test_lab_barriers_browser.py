"""The Barriers tab (thesis ch. 7) in a real headless Chromium: the 3RRR's barrier job run
from the tab's button, the workspace coloured by N(g) with barriers and forbidden vectors on
the board, a node's manifolds in the joint-plane projection and the robot posed on one."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import board_world, choose, choose_view, click_world, set_slider, wait_for
from lab_pages import drag_shots

from app import barriers as B

pytestmark = pytest.mark.browser


@pytest.mark.timeout(600)
def test_3rrr_barriers_tab_runs_and_poses_the_robot_on_a_manifold(open_lab, lab_jobs):
    tab = open_lab("3rrr", viewport=(1400, 900), services={"jobs": lab_jobs})
    s, page = tab.s, tab.page
    page.get_by_role("tab", name="Barriers").click()
    # hidden boards draw nothing: show the barriers board (alone: "All" would also compute
    # every other board of the 3RRR, its planning lattices included)
    choose_view(tab, "Barriers")
    panel = next(p for p in s.panels if type(p).__name__ == "BarriersPanel")
    set_slider(page, "Nodes per axis", 14)  # typed in the page, as a student does
    assert wait_for(lambda: panel.nodes.value == 14)
    page.get_by_role("button", name="Run").click()
    assert wait_for(lambda: panel.outcome is not None, timeout=400)
    r = panel.outcome.result
    assert r.done.all() and r.counts.max() == 8
    board = s.boards["barriers"]
    assert len(board._nodes["points/nodes"].points) == int((r.counts > 0).sum())
    assert len(r.interior.point) > 0
    assert len(board._nodes["curve/forbidden"].points) == len(r.interior.point)
    page.wait_for_selector("text=workspace nodes", timeout=30000)

    # a node with eight manifolds (the four elbow pairs at an orientation circle, 7.3.3),
    # clicked on the board (shown since the run)
    assert board.visible
    node = np.array([0.308, -0.011])
    assert click_world(tab, board_world(board, node), lambda: panel.detail is not None)
    assert panel.detail is not None and np.linalg.norm(panel.detail.t - node) < 0.01
    assert panel.detail.count == 8
    assert wait_for(lambda: len(panel.manifold.options) == 8)
    choose_view(tab, "Manifolds at node")  # the projection board, drawn once shown
    jb = s.boards["barrier-manifolds"]
    assert wait_for(lambda: "points/samples" in jb._nodes)
    assert len(jb._nodes["points/samples"].points) == len(panel.detail.joints)
    choose(page, "Pose on manifold", "manifold 5")
    want = panel.detail.representatives[5]
    assert wait_for(lambda: np.allclose(s.q, want, atol=1e-9))
    # the robot's platform centre is at the picked node in one of its FK solutions
    pos = s.fk.pose[s.fk.real][:, :2].real
    assert np.min(np.linalg.norm(pos - panel.detail.t, axis=1)) < 1e-9

    # fig. 7.18: drag the task point from the node towards the corner outside the workspace;
    # the manifold vanishes at the boundary and the robot stops on this side
    choose_view(tab, "Barriers")
    page.get_by_label("Drag from this node", exact=True).check()
    assert wait_for(lambda: panel.drag.value)
    corner = np.array([0.49, 0.4])  # just inside the board's top-right corner
    assert click_world(tab, board_world(board, corner), lambda: panel.drag_target is not None)
    assert np.linalg.norm(panel.drag_target - corner) < 0.01
    page.wait_for_selector("text=Blocked", timeout=30000)
    assert len(board._nodes["points/drag-stop"].points) == 1
    g = panel.plan.grid
    path = np.asarray(board._nodes["curve/drag-path"].points)
    assert len(path) > 0
    # the stop is half a step beyond the last node reached, which is in the workspace
    res = B.drag_path(panel.plan, panel.detail.t, 5, panel.drag_target)
    assert len(path) == len(res.path.points) - 1  # the drawn path: one segment per step
    last = np.round((res.path.points[-1] - np.array(g.lower)) / g.step).astype(int)
    assert res.path.blocked and r.counts[tuple(last)] > 0
    assert wait_for(lambda: np.allclose(s.q, res.joints, atol=1e-9))
    if shots := os.environ.get("BARRIER_SHOTS"):  # the docs/barriers pictures of the drag
        drag_shots(tab, shots, "3rrr")

    # "Forbid collisions" ticked in the page: the run again, without the postures whose distal
    # links overlap, finds other manifold counts (fig. 7.15: collisions cut manifolds)
    page.get_by_role("tab", name="Barriers").click()
    page.get_by_label("Forbid collisions", exact=True).check()
    first = panel.outcome
    page.get_by_role("button", name="Run").click()
    assert wait_for(lambda: panel.outcome is not first, timeout=400)
    assert panel.outcome.result.done.all()
    assert not np.array_equal(panel.outcome.result.counts, r.counts)
    assert panel.outcome_plan.collisions
