"""The 5r, 3rpr and 3rrr labs in a real headless Chromium: a joint slider moves the robot,
switching the assembly mode redraws it, and the robot-specific boards are filled."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import wait_for

pytestmark = pytest.mark.browser

#: kind -> (slider label shown once the robot is loaded, boards its panels add)
ROBOTS = {
    "5r": ("theta1 [rad]", {"joints", "real", "task", "complex"}),
    "3rpr": ("rho1 [u]", {"complex", "slice", "workspace"}),
    "3rrr": ("alpha1 [rad]", {"complex", "slice", "workspace"}),
}


def _shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(timeout=120000))).convert("RGB")).astype(int)


def _open(browser, lab, kind):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    before = set(lab.sessions)
    page.goto(f"http://127.0.0.1:{lab.port}/")
    assert wait_for(lambda: set(lab.sessions) - before)
    (cid,) = set(lab.sessions) - before
    first = lab.sessions[cid]
    assert wait_for(lambda: getattr(first, "panels", None) is not None)
    lab.switch_robot(first.client, kind)
    assert wait_for(lambda: lab.sessions[cid].robot.kind == kind and hasattr(lab.sessions[cid], "panels"))
    page.wait_for_selector(f"text={ROBOTS[kind][0]}", timeout=30000)
    page.wait_for_timeout(2500)
    return page, lab.sessions[cid]


def _changed(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a[:, :900] - b[:, :900]).sum(axis=-1) > 30).sum())


@pytest.mark.parametrize("kind", list(ROBOTS))
def test_slider_and_assembly_mode(browser, lab, kind):
    page, s = _open(browser, lab, kind)
    assert ROBOTS[kind][1] <= set(s.boards)
    cplx = next(p for p in s.panels if type(p).__name__ == "ComplexPlanePanel")
    if kind == "5r":  # y is not an angle: its plain complex plane holds every FK solution
        y = s.fk.pose[:, 1]
        b = s.boards["complex"]
        assert not cplx.angular and cplx.view.options == ("Re / Im",)
        assert b.xrange[0] < y.real.min() <= y.real.max() < b.xrange[1]
        assert b.yrange[0] < y.imag.min() <= y.imag.max() < b.yrange[1] and b.yrange[0] == -b.yrange[1]
    else:
        assert cplx.angular
    # a joint slider moves the robot: only that joint changes, the pose and the picture do
    q0 = s.q.copy()
    x0 = np.real(s.x).copy()
    img0 = _shot(page)
    slider = page.get_by_role("slider").first
    slider.focus()
    for _ in range(25):
        slider.press("ArrowRight")
    assert wait_for(lambda: s.q[0] > q0[0] + 1e-3)
    page.wait_for_timeout(1500)
    assert np.array_equal(s.q[1:], q0[1:])
    assert not np.allclose(np.real(s.x), x0)
    img1 = _shot(page)
    assert _changed(img0, img1) > 200
    # switching the assembly mode from the list draws another real solution
    real = s.real_labels
    assert len(real) >= 2
    x_first = np.real(s.x).copy()
    target = next(lab_ for lab_ in real if lab_ != s.selected)
    page.locator("input[value^='σ']").first.click()
    page.get_by_role("option", name=s.solution_label(target)).click()
    assert wait_for(lambda: s.selected == target)
    page.wait_for_timeout(1500)
    assert not np.allclose(np.real(s.x), x_first)
    assert np.allclose(np.real(s.x), np.real(s.fk.pose[s.order[target]]))
    assert _changed(img1, _shot(page)) > 40
    page.close()


def test_3rpr_slice_follows_the_fixed_joint_and_geometry(browser, lab):
    page, s = _open(browser, lab, "3rpr")
    panel = next(p for p in s.panels if type(p).__name__ == "ThreeRPRPanel")
    sl = panel.slice
    assert sl.worker.wait_idle(20)
    assert sl._drawn is not None and sl._drawn[0] == 1 and sl._drawn[1] == pytest.approx(s.q[1])
    # dragging the current point in the slice plane runs the FK there (fig. 4.10d)
    sl._goto(np.array([0.65, 0.45]))
    assert np.allclose(s.q, [0.65, sl.value, 0.45])
    # shifting F recomputes the locus for the new design (figs. 4.11c-g)
    panel.d3.value = 0.05
    assert wait_for(lambda: s.g.d3 == pytest.approx(0.05))
    assert wait_for(lambda: sl._drawn is not None and sl._drawn[2] is s.g)
    assert not s.robot.is_analytic(s.g)
    page.close()


def test_3rrr_cusps_found_from_the_button(browser, lab):
    page, s = _open(browser, lab, "3rrr")
    panel = next(p for p in s.panels if type(p).__name__ == "ThreeRRRPanel")
    panel.slice.value_slider.value = -1.5
    assert wait_for(lambda: panel.slice.value == -1.5 and s.q[0] == -1.5)
    page.get_by_role("tab", name="Cusps").click(timeout=90000)
    page.get_by_role("button", name="Find cusps in this slice").click(timeout=90000)
    # The search runs in a worker: the cusps array is set first, then the dropdown is filled.
    assert wait_for(lambda: len(panel.cusps) >= 1 and len(panel.pick.options) == len(panel.cusps),
                    timeout=120)
    assert np.all(panel.cusps[:, 0] == -1.5)
    assert panel.pick.options[0].startswith("1: -1.500")
    page.close()
