"""A burst of slider moves, delivered by viser's thread pool in any order, ends with the robot
drawn at the slider's last value (the newest move wins; stale events are dropped)."""

from __future__ import annotations

import numpy as np
from _viser_client import RawTab
from conftest import wait_for

from robots import Sphere


def drawn_joints(s) -> np.ndarray:
    return np.asarray(s._drawing._joints.points, dtype=float)


def test_burst_of_200_moves_draws_the_last_value(lab):
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()))
        (s,) = lab.sessions.values()
        slider = s.joint_sliders[0]
        lo, hi = s.robot.joint_limits(s.g)
        values = np.round(np.linspace(lo[0] + 0.3 * (hi[0] - lo[0]), lo[0] + 0.7 * (hi[0] - lo[0]), 200), 3)
        for v in values:
            tab.set_gui_value(slider._impl.uuid, float(v))
        last = float(values[-1])
        assert wait_for(lambda: abs(slider.value - last) < 1e-12, timeout=60)
        assert wait_for(lambda: s._slider_moves == 0 and abs(s.solved.q[0] - last) < 1e-12, timeout=60)
        with s.lock:  # what is drawn is the robot at the last value
            snap = s.solved
            prims = s.robot.scene(snap.g, snap.q, np.real(snap.pose(s.selected)))
            want = np.array([p.center for p in prims if isinstance(p, Sphere)], dtype=np.float32)
            np.testing.assert_allclose(drawn_joints(s), want, atol=1e-6)
            assert abs(snap.q[0] - last) < 1e-12 and abs(s.q[0] - last) < 1e-12
    finally:
        tab.close()
