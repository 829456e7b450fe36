"""The ghosts (the real assembly modes not selected) are one line node holding every ghost's
segments in its label colour, and one clickable ball per ghost; a raw tab moves the slider."""

from __future__ import annotations

import numpy as np
from _viser_client import RawTab
from conftest import switch_robot, wait_for

from app.lab.draw import label_color, primitive_color
from app.lab.guard import set_value
from robots import Segment


def expected_ghosts(s) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Vertices and colours of the other real modes' segments, from the robot's scene."""
    labels = [lab for lab in s.real_labels if lab != s.selected]
    pts, cols = [], []
    for lab in labels:
        for p in s.robot.scene(s.g, s.q, np.real(s.fk.pose[s.order[lab]])):
            if isinstance(p, Segment):
                pts.append((p.start, p.end))
                cols.append([primitive_color(p.role, False, label_color(lab))] * 2)
    return np.array(pts, dtype=np.float32), np.array(cols, dtype=np.uint8), labels


def check_ghosts(s) -> list[int]:
    with s.lock:
        pts, cols, labels = expected_ghosts(s)
        h = s._ghost_lines
        assert len(labels) >= 1 and h is not None and h.visible
        np.testing.assert_allclose(h.points, pts, atol=1e-6)
        np.testing.assert_array_equal(h.colors, cols)
        shown = [(lab, hd) for hd, lab in zip(s._ghost_handles, s._ghost_labels, strict=True) if hd.visible]
        assert [lab for lab, _ in shown] == labels
        for lab, hd in shown:
            assert tuple(hd.color) == label_color(lab)
        return labels


def test_ghost_lines_follow_the_slider_the_selection_and_the_checkbox(lab):
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()))
        (s,) = lab.sessions.values()
        before = check_ghosts(s)
        slider = s.joint_sliders[0]
        lo, hi = s.robot.joint_limits(s.g)
        v = float(np.round(lo[0] + 0.55 * (hi[0] - lo[0]), 3))
        old_points = np.array(s._ghost_lines.points)
        tab.set_gui_value(slider._impl.uuid, v)
        assert wait_for(lambda: s._slider_moves == 0 and abs(s.solved.q[0] - v) < 1e-12, timeout=60)
        check_ghosts(s)
        assert old_points.shape != s._ghost_lines.points.shape or not np.allclose(
            old_points, s._ghost_lines.points
        )
        # choosing a ghost's mode makes the previously selected mode a ghost
        old, new = s.selected, before[0]
        s.select(new)
        after = check_ghosts(s)
        assert old in after and new not in after
        tab.set_gui_value(s.ghost_checkbox._impl.uuid, False)
        assert wait_for(lambda: not s._ghost_lines.visible, timeout=30)
        assert not any(h.visible for h in s._ghost_handles)
    finally:
        tab.close()


def test_roles_drawn_equally_thick_share_one_line_node(lab):
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()))
        (s,) = lab.sessions.values()
        with s.lock:
            prims = [p for p in s.robot.scene(s.g, s.q, np.real(s.x)) if isinstance(p, Segment)]
            role_radius: dict[str, float] = {}
            for p in prims:
                role_radius.setdefault(p.role, p.radius)
            nodes = s._drawing._segments
            assert len(nodes) == len(set(role_radius.values())) < len(role_radius)
            drawn = {
                (tuple(np.round(seg.ravel(), 5)), round(float(h.thickness), 9))
                for h in nodes.values()
                for seg in np.asarray(h.points)
            }
            want = {
                (
                    tuple(np.round(np.array([p.start, p.end], dtype=np.float32).ravel(), 5)),
                    round(2 * role_radius[p.role], 9),
                )
                for p in prims
            }
            assert drawn == want
    finally:
        tab.close()


def test_3rpr_joint_space_ball_moves_in_place(lab):
    """The current joints' ball of the 3D joint space is made when its board is first shown
    (a hidden board's ball costs a message per move), at the current joints, then moved."""
    tab = RawTab(lab.port)
    try:
        s = switch_robot(lab, tab, "3rpr")
        (panel,) = [p for p in s.panels if hasattr(p, "_draw_current")]
        slider = s.joint_sliders[0]
        lo, hi = s.robot.joint_limits(s.g)
        v = float(np.round(lo[0] + 0.4 * (hi[0] - lo[0]), 3))
        tab.set_gui_value(slider._impl.uuid, v)
        assert wait_for(lambda: s._slider_moves == 0 and abs(s.solved.q[0] - v) < 1e-12, timeout=60)
        assert panel._current is None  # its board is hidden: nothing drawn yet
        with s.lock:
            set_value(s.view_dropdown, panel.space.title)
            s._apply_view()
            ball = panel._current
            assert ball is not None and panel.space.visible
            np.testing.assert_allclose(ball.position, panel._to_space(s.q), atol=1e-9)
        v2 = float(np.round(lo[0] + 0.6 * (hi[0] - lo[0]), 3))
        tab.set_gui_value(slider._impl.uuid, v2)
        assert wait_for(lambda: s._slider_moves == 0 and abs(s.solved.q[0] - v2) < 1e-12, timeout=60)
        with s.lock:
            assert panel._current is ball
            np.testing.assert_allclose(ball.position, panel._to_space(s.q), atol=1e-9)
    finally:
        tab.close()
