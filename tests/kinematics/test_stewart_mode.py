"""The checked continuation of one Stewart assembly mode (the lab's slider path): it equals
the complete FK's member of the same mode, and near a fold it gives up instead of
switching mode."""

import numpy as np
import pytest

from kinematics import stewart as K
from kinematics import tracking
from kinematics.stewart import _mode
from kinematics.stewart._families import random_design
from robots.stewart import Stewart

ROBOT = Stewart()
G = ROBOT.default_geometry
A, B = G.A, G.B
ANGULAR = np.array(ROBOT.pose_angular)


def pose_distance(P: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Max coordinate distance of real poses ``P (..., 6)`` to ``x (6,)``, angles mod 2 pi."""
    d = np.abs(P - x)
    d[..., 3:] = np.abs(np.angle(np.exp(1j * d[..., 3:])))
    return d.max(axis=-1)


def labelled_modes(f: K.StewartForward, x0: np.ndarray) -> np.ndarray:
    """Along a batch ``f`` of complete FK solves, labels continued step to step as the lab
    does (:func:`kinematics.tracking.match` on every solution): the complete-FK member of the
    mode that is ``x0`` at the first step, per step ``(steps, 6)`` (NaN where not real)."""
    feats = tracking.features(f.pose, ANGULAR)
    label = int(np.argmin(np.where(f.real[0], pose_distance(f.pose[0].real, x0), np.inf)))
    assert pose_distance(f.pose[0, label].real, x0) < 1e-9
    out = np.full((len(f.pose), 6), np.nan)
    order = np.arange(f.pose.shape[1])
    for k in range(len(f.pose)):
        if k:
            order = tracking.match(feats[k - 1, order], feats[k])
        if f.real[k, order[label]]:
            out[k] = f.pose[k, order[label]].real
    return out


def test_the_tracked_mode_equals_the_complete_fk_member_along_a_slider_sweep():
    """Slider-sized moves (0.004 on a leg, 0.01 combined) around the double ring's home and
    on a random general design: every move is tracked, and the tracked pose is the complete
    FK's member of the same mode (labels continued over the 40 solutions) to 1e-10."""
    rng = np.random.default_rng(0)
    s = np.linspace(0, 2 * np.pi, 25)
    wave = np.stack([np.sin(s), np.cos(s) - 1, np.sin(2 * s), np.sin(s), 1 - np.cos(s), np.sin(3 * s)], -1)
    designs = [(A, B, ROBOT.home(G))]
    a, b, rho, _ = random_design(rng, "general")
    designs.append((a, b, rho))
    for a, b, q0 in designs:
        Q = q0 + 0.01 * wave
        f = K.forward(a, b, Q)
        for x0 in f.pose[0][f.real[0]].real[:2]:  # two different modes of each design
            want = labelled_modes(f, x0)
            assert np.all(np.isfinite(want))
            x = x0
            for k in range(1, len(Q)):
                t = K.track_mode(a, b, x, Q[k])
                assert t.success, t.reason
                assert pose_distance(t.pose, want[k]) <= 1e-10
                assert t.residual <= 1e-12 and t.steps >= 1
                x = t.pose


@pytest.fixture(scope="module")
def fold() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A fold of the double ring at its home joints: joints ``q_s`` on the joint-slice
    singularity curve (rho1, rho2), the unit normal ``n`` of the curve there (towards the side
    with the two real modes that meet) and those two modes at ``q_s + 0.03 n``."""
    (curve, *_) = ROBOT.singularities(G, slice="joints", axes=["rho1", "rho2"])
    i = len(curve.joints) // 2
    qs, xs = curve.joints[i], curve.pose[i]
    tangent = curve.joints[i + 1, :2] - curve.joints[i - 1, :2]
    tangent /= np.linalg.norm(tangent)
    n = np.zeros(6)
    n[:2] = [-tangent[1], tangent[0]]
    for side in (1.0, -1.0):
        f = K.forward(A, B, qs + 0.03 * side * n)
        P = f.pose[f.real].real
        if len(P) >= 2 and np.sort(pose_distance(P, xs))[1] < 0.6:
            return qs, side * n, P[np.argsort(pose_distance(P, xs))[:2]]
    raise AssertionError("no fold with two real modes beside it")


def test_a_sweep_across_a_fold_gives_up_instead_of_switching_mode(fold):
    """Across a fold (two real modes meet, det J_pose = 0) and back, in slider steps of 0.005:
    every accepted track is the complete FK's member of the same mode with det J_pose of the
    same sign as where it started; beyond the fold (the mode is complex) every track gives
    up (the lab then runs the complete FK), and so does the step onto the fold's edge."""
    qs, n, pair = fold
    ts = np.concatenate([np.arange(0.03, -0.02, -0.005), np.arange(-0.02, 0.0301, 0.005)])
    for x0 in pair:
        sign = np.sign(K.det_jpose(A, B, x0))
        Q = qs + ts[:, None] * n
        f = K.forward(A, B, Q)
        x, gave_up = x0, 0
        for k in range(1, len(ts)):
            t = K.track_mode(A, B, x, Q[k])
            real = f.pose[k][f.real[k]].real
            if not t.success:
                gave_up += 1
                # the lab's fall-back: the complete FK's member nearest to the drawn pose
                if len(real) and ts[k] > 0.004:
                    x = real[np.argmin(pose_distance(real, x))]
                continue
            assert ts[k] > 0, "a track succeeded where the mode is complex"
            assert np.sign(K.det_jpose(A, B, t.pose)) == np.sign(K.det_jpose(A, B, x))
            assert np.min(pose_distance(real, t.pose)) <= 1e-10
            x = t.pose
        # the steps with t <= 0 (complex mode) and the one from the far side back to the fold
        assert gave_up >= int(np.sum(ts[1:] <= 0.0))
        assert np.sign(K.det_jpose(A, B, x0)) == sign


def test_a_jump_that_unchecked_newton_takes_to_another_mode_is_not_taken(monkeypatch):
    """Near the fold at rho1 = 1.086, rho2 = 0.651 (the other legs at home) two modes with
    the same sign of det J_pose lie 0.2 apart; a jump of (-0.0076, 0.0049) on rho1, rho2 takes
    Newton without the checks from one of them to the other. With the checks every mode is
    either continued to the end of its 300-step trajectory (:func:`track_trajectory`) or the
    track gives up."""
    q0 = ROBOT.home(G)
    q0[:2] = [1.0860559, 0.6515055]
    d = np.zeros(6)
    d[:2] = [-0.00761, 0.00489]
    f0 = K.forward(A, B, q0)
    modes = f0.pose[f0.real].real
    assert len(modes) == 12
    refs = [K.track_trajectory(A, B, q0 + np.linspace(0, 1, 300)[:, None] * d, x0) for x0 in modes]
    assert all(r.success[-1] for r in refs)
    for x0, ref in zip(modes, refs, strict=True):
        t = K.track_mode(A, B, x0, q0 + d)
        if t.success:
            assert pose_distance(t.pose, ref.pose[-1]) <= 1e-10
        else:
            assert t.reason.startswith("gave up")
    # the same jumps without the contraction, step and det checks: some land on another mode
    monkeypatch.setattr(_mode, "CONTRACTION", np.inf)
    monkeypatch.setattr(_mode, "MAX_STEP", np.inf)
    monkeypatch.setattr(_mode, "_signed_det", lambda J, x: 1.0)
    wrong = 0
    for x0, ref in zip(modes, refs, strict=True):
        t = K.track_mode(A, B, x0, q0 + d)
        wrong += int(t.success and pose_distance(t.pose, ref.pose[-1]) > 0.1)
    assert wrong >= 2


def test_track_mode_refuses_bad_shapes_and_reports_unreachable_legs():
    x = ROBOT.home_pose(G)
    with pytest.raises(ValueError, match="one pose"):
        K.track_mode(A, B, x[:5], np.ones(6))
    t = K.track_mode(A, B, x, np.full(6, 0.02))  # far too short: no assembly
    assert not t.success and t.reason and np.all(np.isfinite(t.pose)) and t.residual > 1e-3
    assert t.iterations <= _mode.MAX_ITER * (_mode.MAX_STEPS + 7)


def test_single_pose_jacobian_equals_the_batched_reference():
    """The event path's single-pose leg lengths and pose Jacobian are those of the batched
    :func:`kinematics.stewart._legs._rho_and_jacobian` (random designs and poses)."""
    from kinematics.stewart._legs import _rho_and_jacobian

    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.uniform(-1, 1, (6, 3)), rng.uniform(-1, 1, (6, 3))
        x = np.concatenate([rng.uniform(-0.5, 0.5, 2), rng.uniform(0.5, 1.5, 1), rng.uniform(-3, 3, 3)])
        rho, J = _mode._rho_and_jacobian(a, b, x)
        rho_ref, J_ref = _rho_and_jacobian(a, b, x)
        np.testing.assert_allclose(rho, rho_ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-13)
