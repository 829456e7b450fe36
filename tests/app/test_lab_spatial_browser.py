"""The delta and stewart labs in a real headless Chromium: a joint slider moves the robot in
3D, another assembly mode can be selected, the slice and workspace boards are filled, the
slice point drives the FK (fig. 4.10d), and (Stewart) collisions turn links red and the
joint table edits the design."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import wait_for

pytestmark = pytest.mark.browser

#: kind -> (slider label shown once the robot is loaded, boards its panels add)
ROBOTS = {
    "delta": ("theta1 [rad]", {"complex", "slice", "workspace"}),
    "stewart": ("rho1 [m]", {"complex", "slice", "workspace"}),
}


def _shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(timeout=120000))).convert("RGB")).astype(int)


def _open(browser, lab, kind):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before, 90)
    (cid,) = set(lab.sessions) - before
    first = lab.sessions[cid]
    assert wait_for(lambda: getattr(first, "panels", None) is not None, 90)
    lab.switch_robot(first.client, kind)
    assert wait_for(
        lambda: lab.sessions[cid].robot.kind == kind and hasattr(lab.sessions[cid], "panels"), 180
    )
    page.wait_for_selector(f"text={ROBOTS[kind][0]}", timeout=180000)
    page.wait_for_timeout(2500)
    return page, lab.sessions[cid]


def _changed(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a[:, :900] - b[:, :900]).sum(axis=-1) > 30).sum())


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


@pytest.mark.parametrize("kind", list(ROBOTS))
def test_slider_and_assembly_mode(browser, lab, kind):
    page, s = _open(browser, lab, kind)
    assert ROBOTS[kind][1] <= set(s.boards)
    assert not s.robot.planar
    q0 = s.q.copy()
    x0 = np.real(s.x).copy()
    img0 = _shot(page)
    slider = page.get_by_role("slider").first
    slider.focus()
    for _ in range(15):
        slider.press("ArrowRight")
    assert wait_for(lambda: s.q[0] > q0[0] + 1e-3, 60)
    assert wait_for(lambda: not np.allclose(np.real(s.x), x0), 60)
    page.wait_for_timeout(2000)
    assert np.array_equal(s.q[1:], q0[1:])
    img1 = _shot(page)
    assert _changed(img0, img1) > 200
    # another real assembly mode from the list
    real = s.real_labels
    assert len(real) >= 2
    x_first = np.real(s.x).copy()
    target = next(lab_ for lab_ in real if lab_ != s.selected)
    page.locator("input[value^='σ']").first.click()
    page.get_by_role("option", name=s.solution_label(target)).click()
    assert wait_for(lambda: s.selected == target, 60)
    page.wait_for_timeout(1500)
    assert not np.allclose(np.real(s.x), x_first)
    assert np.allclose(np.real(s.x), np.real(s.fk.pose[s.order[target]]))
    page.close()


def test_delta_slice_point_runs_the_fk(browser, lab):
    page, s = _open(browser, lab, "delta")
    sl = _panel(s, "DeltaPanel").slice
    assert sl.worker.wait_idle(60)
    assert sl._drawn is not None and sl._drawn[0] == 2 and sl._drawn[1] == pytest.approx(s.q[2])
    sl._goto(np.array([0.3, 0.9]))
    assert np.allclose(s.q, [0.3, 0.9, sl.value])
    assert s.fk.real.any()
    ws = _panel(s, "DeltaPanel")
    assert ws.ws_worker.wait_idle(60)
    assert "reachable" in ws.ws_info.content
    page.close()


def test_stewart_collisions_red_table_and_slices(browser, lab):
    page, s = _open(browser, lab, "stewart")
    panel = _panel(s, "StewartPanel")
    assert panel.slice_worker.wait_idle(120) and panel.ws_worker.wait_idle(120)
    assert "singular curve" in panel.slice_info.content
    assert "free" in panel.ws_info.content
    assert s.highlight == set() and "none" in panel.collision_md.content
    img0 = _shot(page)
    # IK to the example pose of 7.3.1 (x = 0.3, alpha = 0.63): inner legs interfere -> red
    s.mode = "IK"
    s.set_pose(np.array([0.3, -0.1, 0.6, 0.63, 0.0, 0.0]))
    assert wait_for(lambda: s.highlight == {"leg2", "leg4", "leg6"}, 60)
    assert "leg2–leg4" in panel.collision_md.content
    page.wait_for_timeout(2000)
    assert _changed(img0, _shot(page)) > 100
    # dragging the slice point runs the FK with the two legs of the slice plane
    q = s.q.copy()
    panel._goto(q[:2] + 0.01)
    assert np.allclose(s.q[:2], q[:2] + 0.01) and np.allclose(s.q[2:], q[2:])
    # platform pushed into the base: both discs get the red overlay, which goes away again
    s.set_pose(np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.5]))
    discs = {"base", "platform"}
    assert wait_for(lambda: discs <= s.highlight and set(panel._red) == discs, 60)
    s.set_pose(np.array([0.0, 0.0, 0.74, 0.0, 0.0, 0.5]))
    assert wait_for(lambda: s.highlight == set() and panel._red == {}, 60)
    # the joint table edits the design: move a1 outward by 1 cm
    ha, _ = panel.rows[0]
    a1 = np.array(s.g.a[0])
    ha.value = tuple(a1 + [0.01, 0.0, 0.0])
    panel._apply_table()
    assert wait_for(lambda: np.allclose(s.g.a[0], a1 + [0.01, 0.0, 0.0]), 60)
    page.close()
