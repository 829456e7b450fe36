"""The HyReCRo lab in a real headless Chromium: move a joint, switch the fixed foot (only on a
beam face), solve an IK target and see the feasible regions R_f."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import choose, received, set_slider, slider_value, type_number, wait_for

from app.lab.panels.hyrecro import PSIK_PRESETS, branch_name
from robots.structures import structure

pytestmark = pytest.mark.browser


def _shot(page) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def _changed(a: np.ndarray, b: np.ndarray) -> int:
    return int((np.abs(a[:, :900] - b[:, :900]).sum(axis=-1) > 30).sum())


def _rendered_shot(page) -> np.ndarray:
    """A screenshot once the 3D view shows something (WebGL is slow on a loaded machine)."""
    img = _shot(page)
    for _ in range(60):
        if (img[:, :900].sum(axis=-1) < 700).sum() > 500:
            break
        page.wait_for_timeout(500)
        img = _shot(page)
    return img


def _changes_from(page, before: np.ndarray, pixels: int = 200) -> bool:
    for _ in range(40):
        if _changed(before, _shot(page)) > pixels:
            return True
        page.wait_for_timeout(500)
    return False


def _open_hyrecro(open_lab):
    tab = open_lab("hyrecro")
    tab.page.get_by_role("tab", name="Climb").wait_for()
    panel = next(p for p in tab.s.panels if type(p).__name__ == "HyReCRoPanel")
    return tab.page, tab.s, panel


def _look(s, position, look_at, up=(0.0, 0.0, 1.0)) -> None:
    """Point the camera (position first: viser keeps the offset when position is set)."""
    cam = s.client.camera
    with s.client.atomic():
        cam.up_direction = up
        cam.position = tuple(float(v) for v in position)
        cam.look_at = tuple(float(v) for v in look_at)


def _tab(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()


def test_hyrecro_lab_joint_switch_foot_and_ik(open_lab):
    page, s, panel = _open_hyrecro(open_lab)
    assert panel.fixed == "A"
    # at home both feet stand on beam b1: foot B may be attached
    _tab(page, "Climb")
    page.get_by_role("button", name="Switch foot").click()
    assert wait_for(lambda: panel.fixed == "B")
    T_B = panel.T_world_B.copy()
    # the Movement menu presets mu: convex (omega = 3 pi/4) is the foot size plus half the beam
    choose(page, "Movement", "convex (ω = 3π/4)")
    mu = min(60.0, 1.25 * s.g.p + 0.5 * float(panel.beam_w.value))
    assert mu != pytest.approx(15.0)  # not the slider's start value
    assert wait_for(lambda: slider_value(page, "μ [cm]") == pytest.approx(mu, abs=0.051))

    # move a joint of leg A from the browser: foot B stays fixed, foot A leaves the beam
    _tab(page, "FK")
    _look(s, (90.0, -160.0, 90.0), (10.0, 0.0, 15.0))
    img0 = _rendered_shot(page)
    q0 = s.q.copy()
    slider = page.get_by_role("slider").nth(0)
    slider.focus()
    for _ in range(5):
        slider.press("ArrowRight")
    assert wait_for(lambda: s.q[0] > q0[0] + 0.02, timeout=60)
    slider.press("End")  # l1A to its upper limit: foot A tilts off the beam
    assert wait_for(lambda: s.q[0] == pytest.approx(s.robot.joint_limits(s.g)[1][0]))
    assert _changes_from(page, img0)
    assert np.allclose(panel.T_world_B, T_B, atol=1e-9)
    assert not np.allclose(panel.T_world_A[:3, 3], np.array(panel.structure.start)[:3, 3], atol=1e-3)

    # foot A is in the air now: switching is refused (no "walking on the air", 5.5.1)
    _tab(page, "Climb")
    page.get_by_role("button", name="Switch foot").click()
    page.get_by_text("Foot A is not on a beam face").first.wait_for()
    assert panel.fixed == "B"

    # IK: put foot A back on the beam 25 cm behind foot B, same orientation
    _tab(page, "R_f")
    page.get_by_role("button", name="Target = current free foot").click()
    free_pos, _ = s.robot.euler_of(panel.T_world_A)
    assert wait_for(
        lambda: abs(panel.tx.value - free_pos[0]) < 1e-3 and abs(panel.tz.value - free_pos[2]) < 1e-3
    )
    target = T_B.copy()
    target[:3, 3] += T_B[:3, :3] @ np.array([-25.0, 0.0, 0.0])
    pos, ang = s.robot.euler_of(target)
    boxes = (panel.tx, panel.ty, panel.tz, panel.ea, panel.eb, panel.ec)
    want = (*pos, *ang)
    for label, v, h in zip(
        ("x [cm]", "y [cm]", "z [cm]", "Z1 [rad]", "X2 [rad]", "Z3 [rad]"), want, boxes, strict=True
    ):
        box = (
            page.get_by_role("spinbutton", name=label)
            if page.get_by_role("spinbutton", name=label).count()
            else page.get_by_label(label)
        )
        box.first.fill(f"{v:.9f}")
        box.first.press("Enter")
        # then the next box (a box already within 1e-6 of the text sends nothing)
        assert received(h, f"{v:.9f}", 1e-6), (label, v, h.value)
    assert wait_for(lambda: all(abs(h.value - v) < 1e-6 for h, v in zip(boxes, want, strict=True))), [
        h.value for h in boxes
    ]
    board = s.boards["rf"]
    _look(s, board.center + np.array([0.0, 0.0, 1.4 * board.size]), board.center, (0.0, 1.0, 0.0))
    rf0 = _rendered_shot(page)
    solve = page.get_by_role("button", name="Solve IK (feasible regions R_f)")
    solve.scroll_into_view_if_needed()
    solve.click()
    assert wait_for(lambda: panel.regions and any(len(p) for p in panel.regions.values()), timeout=120), (
        panel.rf_md.content
    )
    assert set(panel.regions) == {(0, -1), (0, 1)}  # feet parallel: Case 2, two branches
    assert _changes_from(page, rf0)  # the R_f cloud is drawn
    # the robot moved to a point of R_f: foot A is at the target and may attach again
    assert wait_for(lambda: np.allclose(panel.T_world_A, target, atol=1e-5)), (panel.T_world_A, target, s.q)
    assert np.allclose(panel.T_world_B, T_B, atol=1e-9)
    assert s.robot.support(panel.structure, panel.T_world_A, 0.05) is not None

    # a self-motion (5.4.5): y1A 1 cm longer in the page; the IK moves the legs, foot A stays
    q1 = s.q.copy()
    set_slider(page, "y1A [cm]", round(float(panel.d_y1A.value) + 1.0, 2))
    assert wait_for(lambda: panel.sm_md.content.startswith("within limits") and not np.allclose(s.q, q1)), (
        panel.sm_md.content
    )
    assert wait_for(lambda: np.allclose(panel.T_world_A, target, atol=1e-5)), (panel.T_world_A, target)
    # without the collision filter both branches have postures (the filter emptied one):
    # the other, picked in "Self-motion branch", poses the robot with foot A still at the target
    page.get_by_label("Collision-free postures only", exact=True).uncheck()
    solve.click()
    assert wait_for(lambda: all(len(p) for p in panel.regions.values())), panel.rf_md.content
    other = next(br for br in panel.regions if br != panel.branch)
    q2 = s.q.copy()
    choose(page, "Self-motion branch", branch_name(other))
    assert wait_for(lambda: panel.branch == other and not np.allclose(s.q, q2))
    assert wait_for(lambda: np.allclose(panel.T_world_A, target, atol=1e-5)), (panel.T_world_A, target)

    # another structure in the Climb tab: its beams are drawn and the robot starts on it; then
    # the beams' cross-section typed in the page
    _tab(page, "Climb")
    choose(page, "Structure", "fig-7.19")
    assert wait_for(lambda: _beams_drawn(panel, "fig-7.19", 22.0, 22.0))
    start = np.array(structure("fig-7.19").start)
    assert wait_for(lambda: panel.fixed == "A" and np.allclose(panel.T_world_A, start, atol=1e-6))
    type_number(page, "Beam width [cm]", 30.0)
    assert wait_for(lambda: _beams_drawn(panel, "fig-7.19", 30.0, 22.0))
    type_number(page, "Beam height [cm]", 26.0)
    assert wait_for(lambda: _beams_drawn(panel, "fig-7.19", 30.0, 26.0))
    # "Show collision cuboids" ticked: the cuboids (7.4.1) of the posture are drawn
    page.get_by_label("Show collision cuboids", exact=True).check()
    assert wait_for(lambda: _same_boxes(panel._box_nodes, s.robot.collision_boxes(s.g, s.q)))
    # the longitudinal movement's PSIK posture (5.3), applied from its button: the robot takes it
    movement = "longitudinal (ω = π/2)"
    choose(page, "Movement", movement)
    assert wait_for(lambda: panel.psik_dd.value == movement)  # received before the click
    omega, mu, y1, y2 = PSIK_PRESETS[movement], panel.mu.value, panel.y1.value, panel.y2.value
    sol = s.robot.psik(s.g, "A", float(mu), omega, float(y1), float(y2))
    assert sol.feasible and not np.allclose(np.real(sol.joints), s.q)
    page.get_by_role("button", name="Apply PSIK posture").click()
    assert wait_for(lambda: panel.psik_md.content == "feasible" and np.allclose(s.q, np.real(sol.joints)))
    page.close()


def _same_boxes(nodes, boxes) -> bool:
    """Whether the scene's box ``nodes`` are ``boxes`` (same centres and sizes, any order)."""
    want = sorted((*b.center, *b.size) for b in boxes)
    got = sorted((*n.position, *n.dimensions) for n in nodes)
    return len(got) == len(want) > 0 and bool(np.allclose(got, want))


def _beams_drawn(panel, name: str, width: float, height: float) -> bool:
    """Whether the beam boxes in the scene are those of structure ``name`` with that section."""
    return _same_boxes(panel._beam_nodes, structure(name, width, height).beams)
