"""2UPS-U (3.6.4, 4.4.3.2): eight FK solutions closing both legs, IK-FK round trips on
seeded random designs, the self-motion of the aligned design and its singular lines."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import upsu as K


def _design(rng: np.random.Generator) -> K.Geometry:
    A = rng.uniform(-1.0, 1.0, (2, 3))
    B = rng.uniform(-1.0, 1.0, (2, 3)) + np.array([0.0, 0.0, 1.0])
    return A, B


def test_eight_solutions_close_both_legs_and_contain_the_pose():
    rng = np.random.default_rng(0)
    worst_res, worst_pose, counts = 0.0, 0.0, set()
    for _ in range(30):
        g = _design(rng)
        x = rng.uniform(-np.pi, np.pi, (40, 2))
        d = K.inverse(g, x)
        f = K.forward(g, d)
        assert f.pose.shape == (40, 8, 2) and not f.degenerate.any()
        far = np.abs(f.pose.imag).max(axis=-1) < 20  # residuals of far complex roots grow as cosh
        res = np.abs(K.constraint_residuals(g, d[:, None, :], f.pose))[far]
        worst_res = max(worst_res, float(res.max()))
        err = np.abs(np.exp(1j * f.pose) - np.exp(1j * x[:, None, :])).max(axis=-1).min(axis=-1)
        worst_pose = max(worst_pose, float(err.max()))
        counts |= set(np.unique((f.real & (f.multiplicity == 1)).sum(axis=-1)).tolist())
    assert worst_res < 1e-9
    assert worst_pose < 1e-9
    assert counts <= {2, 4, 6, 8} and {2, 4} <= counts


def test_robot_round_trip_on_random_designs():
    r = robots.get("2ups-u")
    rng = np.random.default_rng(1)
    names = ("a1x", "a1y", "a1z", "a2x", "a2y", "a2z", "b1x", "b1y", "b1z", "b2x", "b2y", "b2z")
    done = 0
    for _ in range(10):
        A, B = _design(rng)
        g = r.geometry(dict(zip(names, np.concatenate([A.ravel(), B.ravel()]).tolist(), strict=True)))
        x = rng.uniform(-np.pi, np.pi, (10, 2))
        q = np.real(r.ik(g, x).joints[:, 0])
        fk = r.fk(g, q)
        for b in range(10):
            real = np.real(fk.pose[b][fk.real[b]])
            assert np.abs(np.exp(1j * real) - np.exp(1j * x[b])).max(axis=-1).min() < 1e-9
            for p in real:
                assert np.allclose(np.real(r.ik(g, p).joints[0]), q[b], atol=1e-9)
                done += 1
    assert done >= 20


def test_aligned_design_has_a_self_motion_and_singular_lines():
    """A1, A2 on the X axis: at beta = -pi/2 the leg lengths do not depend on alpha, the FK
    is positive-dimensional there (4.4.3.2) and S vanishes along the whole line."""
    r = robots.get("2ups-u")
    g = r.presets["aligned-3.6.4"]
    alphas = np.linspace(-3, 3, 7)
    line = np.stack([alphas, np.full(7, -np.pi / 2)], axis=-1)
    d = K.inverse(g.g, line)
    assert np.ptp(d, axis=0).max() < 1e-12
    assert K.forward(g.g, d[0]).degenerate
    assert np.abs(K.singularity_function(g.g, line)).max() < 1e-12
    from kinematics import FieldError

    with pytest.raises(FieldError):
        r.fk(g, d[0])
    perturbed = r.presets["perturbed"]
    d_p = K.inverse(perturbed.g, line)
    assert np.ptp(d_p, axis=0).max() > 1e-3  # off the X axis, alpha is controlled again
    assert not K.forward(perturbed.g, d[0]).degenerate


def test_joint_plane_locus_contains_the_isolated_points():
    """The image of each line beta = +-pi/2 is one point of the joint plane (fig. 3.36a)."""
    r = robots.get("2ups-u")
    g = r.presets["aligned-3.6.4"]
    curves = r.singularities(g)
    pts = np.concatenate([c.joints for c in curves])
    diamonds = r.point_singularities(g, curves)
    assert len(diamonds) == 2
    for beta in (-np.pi / 2, np.pi / 2):
        d0 = K.inverse(g.g, np.array([0.0, beta]))
        assert np.linalg.norm(pts - d0, axis=-1).min() < 1e-6
        assert np.linalg.norm(diamonds - d0, axis=-1).min() < 1e-9
    # off the X axis the points open into closed curves (the diamonds of fig. 3.36b)
    perturbed = r.presets["perturbed"]
    assert len(r.point_singularities(perturbed, r.singularities(perturbed))) == 0
