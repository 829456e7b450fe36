"""The HyReCRo's Barriers tab (thesis 7.4, fig. 7.18) in a real headless Chromium: the branch
workspaces computed from the tab's button, a node of the right component picked on the
board with its branch, and foot B dragged on branch sigma_2 = +1 towards the left component:
it stops at the last node of its branch's workspace, posed there."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import board_world, choose, choose_view, click_world, set_slider, wait_for
from lab_pages import drag_shots

from app import barriers as B
from kinematics import hyrecro as K

pytestmark = pytest.mark.browser

#: nodes per axis of the run: the lab's box -80..80 x -50..50 cm every 8 x 5 cm
NODES = 21
START = np.array([48.0, 5.0])  # right component (sigma_2 = +1 only), just above foot A
TARGET = np.array([-48.0, 5.0])  # left component (sigma_2 = -1 only)


@pytest.mark.timeout(600)
def test_hyrecro_drag_stops_at_the_boundary_of_its_branch(open_lab, lab_jobs):
    tab = open_lab("hyrecro", viewport=(1400, 900), services={"jobs": lab_jobs})
    s, page = tab.s, tab.page
    choose(page, "Preset", "thesis-7.4.2")  # the design of 7.4.2 (drho = 7.5 cm)
    assert wait_for(lambda: s.g.drho == 7.5)
    page.get_by_role("tab", name="Barriers").click()
    choose_view(tab, "Barriers")
    panel = next(p for p in s.panels if type(p).__name__ == "BarriersPanel")
    set_slider(page, "Nodes per axis", NODES)  # typed in the page, as a student does
    assert wait_for(lambda: panel.nodes.value == NODES)
    page.get_by_role("button", name="Run").click()
    assert wait_for(lambda: panel.outcome is not None, timeout=120)
    r = panel.outcome.result
    assert isinstance(r, B.BranchBarrierResult) and r.done.all()
    assert r.sigma.tolist() == [[0, -1], [0, 1]]
    plan = panel.outcome_plan
    start_idx = B.nearest_node(plan, START)
    assert r.masks[start_idx].tolist() == [False, True]  # the right component: sigma_2 = +1
    assert r.masks[B.nearest_node(plan, TARGET)].tolist() == [True, False]

    board = s.boards["barriers"]
    assert click_world(tab, board_world(board, START), lambda: panel.picked is not None)
    assert np.allclose(panel.picked, plan.grid.node(start_idx))
    assert wait_for(lambda: tuple(panel.manifold.options) == ("σ2 = +1",))
    assert wait_for(lambda: "R_f is not empty for σ2 = +1." in panel.drag_info.content)
    page.get_by_label("Drag from this node", exact=True).check()
    assert wait_for(lambda: panel.drag.value)
    assert click_world(tab, board_world(board, TARGET), lambda: panel.walk is not None)
    # the page says where it stopped and why (fig. 7.18b)
    page.wait_for_selector("text=the boundary comes from the legs' interference", timeout=60000)

    # the walk the page asked for, recomputed: the same path, blocked where WS_+1 ends
    w = B.branch_drag(plan, r, panel.picked, 1, panel.drag_target)
    assert w.blocked and w.sigma == (0, 1)
    assert np.array_equal(panel.walk.index, w.index)
    assert np.array_equal(panel.walk.blocked_index, w.blocked_index)
    assert all(r.masks[tuple(i)][1] for i in w.index) and not r.masks[tuple(w.blocked_index)][1]
    assert w.points[-1, 0] < 0 < w.points[0, 0]  # it crossed foot A's column on the branch
    assert r.masks[tuple(w.blocked_index)][0]  # the node beyond is sigma_2 = -1's: interior
    assert w.beyond is not None and w.beyond.legs_collide  # fig. 7.18b: the legs would collide
    assert panel.drag_info.content.startswith(f"**Blocked** after {len(w.points) - 1} steps on σ2 = +1")
    drawn = board._nodes["points/drag-stop"].points
    assert len(drawn) == 1
    assert np.allclose(np.asarray(board._nodes["curve/drag-path"].points).shape[0], len(w.points) - 1)
    assert wait_for(lambda: np.allclose(s.q, w.posture.joints, atol=1e-9))
    # the robot stands with foot B at the last node reached, feet parallel (7.20)
    T = K.forward(s.g.g, s.q).T_B_A
    assert np.allclose(np.real(T)[:2, 3], w.points[-1], atol=1e-9)
    assert np.allclose(np.real(T)[:3, :3], np.eye(3), atol=1e-9)
    if shots := os.environ.get("BARRIER_SHOTS"):  # the docs/barriers pictures of the drag
        page.get_by_role("tab", name="Climb").click()
        page.get_by_label("Show collision cuboids", exact=True).check()  # fig. 7.18b's cuboids
        page.get_by_role("tab", name="Barriers").click()
        drag_shots(tab, shots, "hyrecro")
        page.set_viewport_size({"width": 1400, "height": 900})
        choose_view(tab, "Robot")  # the posture at the last node, near the collision
        page.wait_for_timeout(800)
        page.screenshot(path=f"{shots}/lab-hyrecro-desktop-drag-robot.png")
