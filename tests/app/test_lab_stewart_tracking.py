"""The Stewart tab's slider path: a move continues the displayed assembly mode (checked) and
the complete 40-solution set follows in the background; the drawn mode is the complete set's
member of the same mode, and across a fold the shortcut gives up instead of switching mode.

A raw websocket tab (``_viser_client.RawTab``) moves the sliders as the browser does."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import wait_for

from kinematics import stewart as K
from robots import Sphere


def pose_distance(P: np.ndarray, x: np.ndarray) -> np.ndarray:
    d = np.abs(np.real(P) - np.real(x))
    d[..., 3:] = np.abs(np.angle(np.exp(1j * d[..., 3:])))
    return d.max(axis=-1)


@pytest.fixture()
def stewart_tab(lab) -> Iterator[tuple[object, RawTab]]:
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()), timeout=60)
        uuid = tab.wait_dropdown("Robot")
        assert uuid is not None
        tab.set_gui_value(uuid, "stewart")

        def ready() -> bool:
            return any(x.robot.kind == "stewart" and x.panels for x in lab.sessions.values())

        assert wait_for(ready, timeout=60)
        (s,) = lab.sessions.values()
        yield s, tab
    finally:
        tab.close()


def move(s, tab: RawTab, leg: int, value: float) -> None:
    """Move one leg's slider and wait until the move and its background refresh are drawn."""
    tab.set_gui_value(s.joint_sliders[leg]._impl.uuid, float(value))

    def settled() -> bool:
        snap = s.solved
        return abs(snap.q[leg] - value) < 1e-12 and not snap.stale and s._slider_moves == 0

    assert wait_for(settled, timeout=30)


def last_record(s, q: np.ndarray):
    (rec,) = [r for r in s.track_stats.history if np.array_equal(r.q, q)][-1:]
    return rec


def drawn_joints(s) -> np.ndarray:
    return np.asarray(s._drawing._joints.points, dtype=float)


def test_slider_moves_track_the_displayed_mode_and_the_refresh_agrees(stewart_tab):
    """15 moves of rho1 by 0.004: each is drawn from the continued mode (not the complete
    FK), the background refresh publishes the complete set, whose member under the same
    label equals the tracked pose to 1e-10, and the drawn robot is that pose."""
    s, tab = stewart_tab
    q0 = s.solved.q.copy()
    x_prev = np.real(s.x)
    for k in range(1, 16):
        v = round(float(q0[0]) - 0.004 * k, 3)
        move(s, tab, 0, v)
        with s.lock:
            snap, label = s.solved, s.selected
            rec = last_record(s, snap.q)
            assert rec.success, rec.reason
            assert pose_distance(snap.pose(label), rec.pose) <= 1e-10
            # the same mode as before the move: the complete set's nearest real member
            real = snap.fk.pose[snap.fk.real].real
            assert np.argmin(pose_distance(real, x_prev)) == np.argmin(pose_distance(real, rec.pose))
            prims = s.robot.scene(snap.g, snap.q, np.real(snap.pose(label)))
            want = np.array([p.center for p in prims if isinstance(p, Sphere)], dtype=np.float32)
            np.testing.assert_allclose(drawn_joints(s), want, atol=1e-6)
            x_prev = np.real(snap.pose(label))
        assert snap.fk.count == 40 and int(snap.fk.extra["success"].sum()) == 40
    st = s.track_stats
    assert st.tracked >= 15 and st.gave_up == 0 and st.disagreed == 0 and st.refreshed >= 1
    # the tab leaves: its refresh thread stops with the panels' threads
    worker = s._refresher
    assert worker is not None and worker._thread.is_alive()
    tab.close()
    assert wait_for(lambda: not worker._thread.is_alive(), timeout=20)


def test_a_sweep_across_a_fold_falls_back_to_the_complete_fk(stewart_tab):
    """rho2 set to 0.918 (rho3..rho6 at home), then rho1 swept by 0.005 across the fold of the
    joint slice (rho1, rho2) where the displayed mode meets its partner: every tracked move
    keeps det J_pose's sign and is the complete set's member; the moves onto and beyond the
    fold are given up and solved by the complete FK (the displayed mode is then complex)."""
    s, tab = stewart_tab
    move(s, tab, 1, 0.918)
    q = s.solved.q.copy()
    (curve, *_) = s.robot.singularities(s.g, slice="joints", axes=["rho1", "rho2"], at=s.robot.joints_dict(q))
    J = curve.joints
    i = int(np.argmin(np.abs(J[:, 1] - 0.918)))
    r_star, xs = float(J[i, 0]), curve.pose[i]
    # the side of the fold with the two real modes that meet there
    side = 0.0
    for sgn in (1.0, -1.0):
        f = K.forward(s.g.A, s.g.B, np.concatenate([[r_star + 0.02 * sgn], q[1:]]))
        P = f.pose[f.real].real
        if len(P) >= 2 and np.sort(pose_distance(P, xs))[1] < 0.6:
            side = sgn
    assert side != 0.0
    start = round(r_star + 0.025 * side, 3)
    move(s, tab, 0, start)
    with s.lock:  # show the mode nearest the fold (through the page's mode menu)
        fk, order = s.solved.fk, s.solved.order
        d = np.where(fk.real[order], pose_distance(fk.pose[order], xs), np.inf)
        option = s.mode_dropdown.options[int(np.argmin(d))]
    tab.set_gui_value(s.mode_dropdown._impl.uuid, option)
    assert wait_for(lambda: s.mode_dropdown.value == option and s.solution_label(s.selected) == option)
    sign = np.sign(K.det_jpose(s.g.A, s.g.B, np.real(s.x)))
    gave_up_before = s.track_stats.gave_up
    for k in range(1, 10):
        v = round(start - 0.005 * k * side, 3)
        real_before = bool(s.fk.real[s.order[s.selected]])
        move(s, tab, 0, v)
        with s.lock:
            snap = s.solved
            recs = [r for r in s.track_stats.history if np.array_equal(r.q, snap.q)]
            if not real_before:
                continue  # a complex mode is not tracked: the complete FK solves every move
            (rec,) = recs[-1:]
            if rec.success:
                assert (v - r_star) * side > 0, "tracked onto the complex side of the fold"
                assert np.sign(K.det_jpose(s.g.A, s.g.B, rec.pose)) == sign
                assert pose_distance(snap.pose(s.selected), rec.pose) <= 1e-10
            else:
                assert rec.reason.startswith("gave up")
    assert s.track_stats.gave_up > gave_up_before  # the fold was not crossed by the shortcut
    assert s.track_stats.disagreed == 0
    assert not s.fk.real[s.order[s.selected]]  # beyond the fold the displayed mode is complex


def test_a_typed_pose_near_the_shown_one_is_tracked_and_drawn(stewart_tab):
    """IK: typing z 0.01 higher gives joints whose continued mode is the typed pose, so the
    move is tracked (no complete FK on the event path) and the drawn pose is the typed one."""
    s, tab = stewart_tab
    x0 = np.round(np.real(s.x), 4)
    tracked = s.track_stats.tracked
    z = float(x0[2] + 0.01)
    tab.set_gui_value(s.pose_numbers[2]._impl.uuid, z)

    def settled() -> bool:
        return abs(float(np.real(s.x)[2]) - z) < 1e-9 and not s.solved.stale

    assert wait_for(settled, timeout=30)
    with s.lock:
        assert s.track_stats.tracked == tracked + 1
        want = x0.copy()  # the pose boxes show 4 decimals: the typed pose is x0 with z
        want[2] = z
        assert pose_distance(s.x, want) < 1e-9
