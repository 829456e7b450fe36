"""The lab in a real headless Chromium (Debian's chromium driven by Playwright)."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import wait_for

pytestmark = pytest.mark.browser


def _shot(page) -> np.ndarray:
    from PIL import Image

    page.bring_to_front()
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def _open(browser, lab, viewport=(1280, 800)):
    page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
    page.set_default_timeout(90_000)  # software WebGL on a loaded 2-core machine is slow
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    page.bring_to_front()  # background pages throttle requestAnimationFrame
    page.wait_for_selector("text=l1 [u]")
    assert wait_for(lambda: set(lab.sessions) - before)
    (cid,) = set(lab.sessions) - before
    session = lab.sessions[cid]
    page.wait_for_timeout(2500)  # first frames rendered
    return page, session


def _nudge_slider(page, index: int, presses: int) -> None:
    page.bring_to_front()
    slider = page.get_by_role("slider").nth(index)
    slider.focus()
    for _ in range(presses):
        slider.press("ArrowRight")


def test_slider_moves_robot_and_complex_plane(browser, lab):
    page, s = _open(browser, lab)
    q0 = s.q.copy()
    phi0 = s.fk.pose[s.order, 0].copy()
    img0 = _shot(page)
    _nudge_slider(page, 0, 40)
    assert wait_for(lambda: s.q[0] > q0[0] + 0.02)
    page.wait_for_timeout(1200)
    img1 = _shot(page)
    assert s.q[1] == pytest.approx(q0[1])
    # every FK solution moved in the complex plane (tracked, same labels)
    phi1 = s.fk.pose[s.order, 0]
    assert np.abs(phi1 - phi0).min() > 1e-4
    # the rendered scene changed in the 3D view (left of the control panel)
    diff = np.abs(img1[:, :900] - img0[:, :900]).sum(axis=-1) > 30
    assert diff.sum() > 200, diff.sum()
    # the complex-plane board changes too when the slider moves
    s.view_dropdown.value = "Complex plane of phi"
    s._apply_view()
    page.wait_for_timeout(1500)
    c0 = _shot(page)
    _nudge_slider(page, 0, 60)
    assert wait_for(lambda: s.q[0] > q0[0] + 0.05)
    page.wait_for_timeout(1200)
    c1 = _shot(page)
    assert (np.abs(c1[:, :900] - c0[:, :900]).sum(axis=-1) > 30).sum() > 100
    page.close()


def test_switch_assembly_mode_from_the_list(browser, lab):
    page, s = _open(browser, lab)
    real = s.real_labels
    assert len(real) == 4
    first = s.selected
    target = next(lab_ for lab_ in real if lab_ != first)
    img0 = _shot(page)
    page.get_by_role("textbox", name="Assembly mode").click() if page.get_by_role(
        "textbox", name="Assembly mode"
    ).count() else page.locator("input[value^='σ']").first.click()
    page.get_by_role("option", name=s.solution_label(target)).click()
    assert wait_for(lambda: s.selected == target)
    page.wait_for_timeout(1200)
    img1 = _shot(page)
    assert (np.abs(img1[:, :900] - img0[:, :900]).sum(axis=-1) > 30).sum() > 100
    # the drawn platform is the selected solution's pose
    assert np.allclose(np.real(s.x), np.real(s.fk.pose[s.order[target]]))
    page.close()


def test_two_tabs_are_independent(browser, lab):
    page_a, a = _open(browser, lab)
    page_b, b = _open(browser, lab)
    assert a is not b
    qa = a.q.copy()
    _nudge_slider(page_b, 1, 30)
    assert wait_for(lambda: b.q[1] > qa[1] + 0.02)
    page_a.wait_for_timeout(500)
    assert np.array_equal(a.q, qa)  # tab A did not move
    page_a.close()
    page_b.close()


def test_phone_viewport_loads_and_controls_work(browser, lab):
    page, s = _open(browser, lab, viewport=(390, 844))
    q0 = s.q.copy()
    img = _shot(page)
    assert img.shape[1] == 390
    # the control panel is collapsible on phones; sliders are reachable
    if not page.get_by_role("slider").first.is_visible():
        page.locator("text=ParoLab").first.click()
    _nudge_slider(page, 0, 10)
    assert wait_for(lambda: s.q[0] != q0[0])
    page.close()


def test_ik_mode_typed_pose_moves_joints(browser, lab):
    page, s = _open(browser, lab)
    page.get_by_role("tab", name="IK").click()
    box = page.get_by_label("y", exact=True)
    box.fill("1.1")
    box.press("Enter")
    assert wait_for(lambda: s.mode == "IK" and abs(np.real(s.x)[1] - 1.1) < 1e-6)
    # l1, l2 follow: the IK of the typed pose, and the FK of them contains that pose
    ik = s.robot.ik(s.g, np.real(s.x)).joints[0].real
    assert np.allclose(s.q, ik, atol=1e-9)
    slider_values = [h.value for h in s.joint_sliders]
    assert np.allclose(slider_values, s.q, atol=1e-6)
    page.close()


def test_ik_working_modes_are_selectable(browser, lab):
    page, s = _open(browser, lab)
    lab.switch_robot(s.client, "5r")
    s = lab.sessions[s.client.client_id]
    page.wait_for_selector("text=theta1 [rad]")
    page.get_by_role("tab", name="IK").click()
    box = page.get_by_label("x", exact=True)
    box.fill(str(round(float(np.real(s.x)[0]) + 0.01, 4)))
    box.press("Enter")
    assert wait_for(lambda: s.mode == "IK")
    assert wait_for(lambda: len(s.wm_dropdown.options) == 4)  # the 4 working modes of the 5R
    ik = s.robot.ik(s.g, np.real(s.x))
    target = next(i for i in range(4) if ik.real[i] and i != s.working_mode)
    page.locator("input[value^='" + s.wm_dropdown.value + "']").first.click()
    page.get_by_role("option", name=s.wm_dropdown.options[target]).click()
    assert wait_for(lambda: s.working_mode == target)
    assert np.allclose(s.q, np.real(ik.joints[target]), atol=1e-6) or not ik.within_limits[target]
    page.close()
