"""The 2RPR-PR's plots in a real headless Chromium, used from the page: a click in the joint
space runs the FK there (fig. 3.4), a click on a solution in the complex plane (3.27) or in the
real plane (figs. 4.7-4.8) selects that assembly mode, the cylindrical view (fig. 3.6c)
redraws the solutions, the circle (3.28) around lambda_pi plays back into another assembly
mode, and "Drag the platform" puts a gizmo on the platform."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    board_world,
    choose,
    choose_view,
    click_world,
    drawn_robot,
    expected_robot,
    set_slider,
    wait_for,
)

from kinematics import tracking

pytestmark = pytest.mark.browser


def _panel(s, name):
    return next(p for p in s.panels if type(p).__name__ == name)


def _other_real(s) -> int:
    return next(lab for lab in s.real_labels if lab != s.selected)


def test_joint_space_complex_and_real_plane_clicks(open_lab):
    tab = open_lab("2rpr-pr")
    page, s = tab.page, tab.s
    # the joint space (fig. 3.4): a click runs the FK at that (l1, l2)
    joints = s.boards["joints"]
    choose_view(tab, joints.title)
    lo, hi = s.robot.joint_limits(s.g)
    axes = np.linspace(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), 9).T
    grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, 2)
    far = np.abs(grid - s.q).max(axis=-1) > 0.2 * (hi - lo).max()  # away from the drag gizmo
    uv = grid[far & (s.robot.real_solution_count(s.g, grid) >= 4)][0]
    before = s.q.copy()
    assert click_world(tab, board_world(joints, uv), lambda: not np.array_equal(s.q, before))
    assert np.allclose(s.q, uv, atol=0.02 * (hi - lo).max())
    assert len(s.real_labels) >= 2
    # the complex plane (3.27): clicking a real solution's dot selects that assembly mode
    cplx = _panel(s, "ComplexPlanePanel")
    board = s.boards["complex"]
    choose_view(tab, board.title)
    target = _other_real(s)
    phi = s.fk.pose[s.order, cplx.j]
    dot = tracking.modified_polar(phi)[target]
    assert click_world(tab, board_world(board, dot), lambda: s.selected == target)
    fk = s.robot.fk(s.g, s.q)
    assert np.allclose(drawn_robot(s), expected_robot(s, fk.pose[s.order[target]]), atol=1e-6)
    # the cylindrical view (fig. 3.6c) moves every dot to Re(phi) as angle, Im(phi) as height
    page.get_by_role("tab", name="Complex plane").click()
    choose(page, "Representation", "cylindrical (fig. 3.6c)")
    c = tracking.cylindrical(phi, radius=tracking.RHO0)
    cyl = np.stack([c[:, 0], 0.35 * c[:, 1] + c[:, 2]], axis=-1)
    inside = board.inside(cyl) if hasattr(board, "inside") else np.ones(len(cyl), bool)
    node = board._nodes["pick/solutions"]
    want = board.to_world(cyl)[inside, :2]
    assert wait_for(lambda: np.allclose(np.asarray(node.points)[inside, :2], want, atol=1e-4))
    assert not np.allclose(want, board.to_world(tracking.modified_polar(phi))[inside, :2], atol=1e-3)
    # the real plane (figs. 4.7-4.8): its dots are the real solutions; a click selects one
    real_board = s.boards["real"]
    choose_view(tab, real_board.title)
    target = _other_real(s)
    x = np.real(s.fk.pose[s.order[target]])
    dot = np.array([np.angle(np.exp(1j * x[0])), x[1]])
    assert click_world(tab, board_world(real_board, dot), lambda: s.selected == target)
    assert np.allclose(drawn_robot(s), expected_robot(s, s.fk.pose[s.order[target]]), atol=1e-6)


def test_transition_playback_and_drag_gizmo(open_lab):
    tab = open_lab("2rpr-pr")
    page, s = tab.page, tab.s
    # the circle (3.28) around lambda_pi, played from its tab at 2 s per turn: the joints come
    # back to where they started, the tracked solutions do not: two labels swap their poses
    # without meeting (nonsingular transition)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    s.on_change(lambda _changed: seen.append((s.q.copy(), np.real(s.fk.pose[s.order]).copy())))
    page.get_by_role("tab", name="Transitions").click()
    set_slider(page, "Seconds per turn", 2.0)
    play = page.get_by_role("button", name="Play circle (3.28)")
    play.click()
    page.get_by_role("button", name="Stop").wait_for()
    play.wait_for(timeout=60_000)  # shown again when the turn is over
    path = s.robot.transition_path("circle-3.28", 240)
    assert np.allclose(path[0], path[-1], atol=1e-9)
    start = next(i for i, (q, _) in enumerate(seen) if np.allclose(q, path[0], atol=1e-9))
    q_end, x_end = seen[-1]
    assert np.allclose(q_end, path[-1], atol=1e-9)
    assert len(seen) - start >= 200
    x_start = seen[start][1]
    moved = np.abs(x_end - x_start).max(axis=-1) > 1e-3
    assert moved.sum() >= 2, moved
    # the same assembly modes at the same joints, carried by other labels
    for x in x_end[moved]:
        assert np.abs(x_start[moved] - x).max(axis=-1).min() < 1e-6
    assert s.fk.real[s.order[s.selected]]
    # "Drag the platform" puts a gizmo on the end effector, free along y only
    page.get_by_role("tab", name="IK").click()
    page.get_by_label("Drag the platform", exact=True).check()
    assert wait_for(lambda: s._drag_handle is not None)
    pos, _ = s.robot.ee_frame(s.g, np.real(s.x))
    assert np.allclose(s._drag_handle.position, pos, atol=1e-6)
    assert tuple(s._drag_handle.active_axes) == (False, True, False)
    page.get_by_label("Drag the platform", exact=True).uncheck()
    assert wait_for(lambda: s._drag_handle is None)


def test_mouse_drag_of_the_gizmo_moves_the_platform(open_lab):
    """The student drags the gizmo's arrow with the mouse: the page sends the new handle
    position, the IK runs at it and the robot is drawn there (a mis-wired handle leaves the
    platform where it was)."""
    from conftest import caught_up, to_screen
    from scipy.spatial.transform import Rotation

    tab = open_lab("2rpr-pr", viewport=(1400, 900))
    page, s = tab.page, tab.s
    page.get_by_role("tab", name="IK").click()
    page.get_by_label("Drag the platform", exact=True).check()
    assert wait_for(lambda: s._drag_handle is not None)
    h = s._drag_handle
    origin = np.array(h.position, dtype=float)
    w, x, y, z = (float(v) for v in h.wxyz)
    axis = Rotation.from_quat([x, y, z, w]).apply([0.0, 1.0, 0.0])  # the free axis (y)
    scale = 0.5 * s.extent
    x0 = np.real(s.x).copy()
    caught_up(page, s.client)  # the gizmo's first frame drawn

    def drag(along: float, by: float) -> bool:
        u0, v0 = to_screen(tab, origin + along * scale * axis)
        u1, v1 = to_screen(tab, origin + (along + by) * scale * axis)
        page.mouse.move(u0, v0)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(u0 + (u1 - u0) * k / 10, v0 + (v1 - v0) * k / 10)
        page.mouse.up()
        return wait_for(lambda: np.abs(np.real(s.x) - x0).max() > 1e-3, 2.0)

    # the arrow's shaft runs along the axis from the centre; try points on it, both directions
    assert any(drag(f, d) for f in (0.6, 0.45, 0.75) for d in (0.2, -0.2)), "the drag moved nothing"

    def on_platform() -> bool:  # at release the gizmo is put back on the solved platform
        pos, _ = s.robot.ee_frame(s.g, np.real(s.x))
        return np.allclose(pos, s._drag_handle.position, atol=1e-6)

    assert wait_for(on_platform)
    moved = np.array(s._drag_handle.position, dtype=float) - origin
    assert abs(moved[1]) > 0.02 * scale and abs(moved[0]) < 1e-9  # the platform slides on y
    assert wait_for(lambda: np.allclose(drawn_robot(s), expected_robot(s), atol=1e-6))
