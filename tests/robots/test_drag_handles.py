"""The lab's IK drag handle of the four-bar (turns the output link) and the 2UPS-U (turns
the mobile body): the frame of a pose maps back to that pose, the four-bar keeps the dragged
assembly mode and stops at a dead point."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import fourbar
from kinematics.rotations import wxyz_from_yaw


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(a)))


@pytest.mark.parametrize("preset", list(robots.get("4bar").presets))
def test_fourbar_handle_keeps_the_assembly_mode(preset):
    r = robots.get("4bar")
    g = r.presets[preset]
    fk = r.fk(g, r.home(g))
    j = r.output_index(g)
    for mode in np.flatnonzero(fk.real):
        x = np.real(fk.pose[mode])
        pos, wxyz = r.ee_frame(g, x)
        assert pos[0] == pytest.approx(0.0 if j == 0 else g.l0)
        assert np.abs(_wrap(r.drag_pose(g, pos, wxyz, x) - x)).max() < 1e-9
        # turned a little: the output angle follows, the loop closes, the mode is kept
        turned = r.drag_pose(g, pos, wxyz_from_yaw(float(x[j]) + 0.01), x)
        assert _wrap(turned[j] - x[j]) == pytest.approx(0.01, abs=1e-9)
        assert np.abs(fourbar.loop_residual(g.g, turned)).max() < 1e-9
        assert np.abs(_wrap(turned - x)).max() < 0.1


def test_fourbar_handle_stops_at_a_dead_point():
    r = robots.get("4bar")
    g = r.presets["triple-rocker"]
    j = r.output_index(g)
    (t0, t1), *_ = fourbar.input_intervals(g.g, j)
    x = r.pose_from_frame(g, np.zeros(3), wxyz_from_yaw(t1 + 0.3))
    assert x[j] == pytest.approx(t1) and np.abs(fourbar.loop_residual(g.g, x)).max() < 1e-9


def test_upsu_handle_round_trip():
    r = robots.get("2ups-u")
    g = r.default_geometry
    for x in ([0.3, 0.4], [-2.0, 1.2], [3.0, -1.0]):
        pos, wxyz = r.ee_frame(g, np.array(x))
        assert np.abs(_wrap(r.pose_from_frame(g, pos, wxyz) - x)).max() < 1e-12
        assert r.ee_dofs == ((False, False, False), True)
