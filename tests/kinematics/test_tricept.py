"""3UPS-PU (Tricept module, [141]): 28 FK solutions closing all legs on seeded random
designs, no solution outside them (a brute-force Newton search), the IK-FK round trip, the
mirror pairs, the four eightfold special singularities (Jacobian zero, eight coinciding
modes that split when the joints move off the point) and the singularity slices."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics import tricept as K


def _triangle(rng: np.random.Generator, r0: float, r1: float) -> np.ndarray:
    t = np.radians([90.0, 210.0, 330.0]) + rng.uniform(-0.45, 0.45, 3)
    r = rng.uniform(r0, r1, 3)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def _design(rng: np.random.Generator) -> K.Geometry:
    """A Tricept-like design: base joints around the guide at radius 0.8-1.2, platform
    joints around P at radius 0.25-0.7, each up to 26 degrees off the symmetric places."""
    return _triangle(rng, 0.8, 1.2), _triangle(rng, 0.25, 0.7)


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.c_[rng.uniform(-2.0, 2.0, n), rng.uniform(-np.pi, np.pi, (n, 2))]


def _angles_close(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max |difference| of poses (z, alpha, beta) with the angles compared on the circle."""
    d = a - b
    return np.maximum(np.abs(d[..., 0]), np.abs(np.angle(np.exp(1j * d[..., 1:]))).max(-1))


@pytest.fixture(scope="module")
def solved() -> list[tuple[K.Geometry, np.ndarray, np.ndarray, K.TriceptForward]]:
    """8 seeded random designs, 25 random poses each: (g, poses, joints, FK)."""
    rng = np.random.default_rng(0)
    out = []
    for _ in range(8):
        g = _design(rng)
        x = _poses(rng, 25)
        q = K.inverse(g, x)
        out.append((g, x, q, K.forward(g, q)))
    return out


def test_every_solution_closes_every_leg(solved):
    worst = 0.0
    for g, _, q, f in solved:
        assert f.pose.shape == (25, K.GENERIC_COUNT, 3)
        res = K.relative_residuals(g, q[:, None, :], f.pose)
        assert np.allclose(res.max(-1), f.residual)
        worst = max(worst, float(res.max()))
    assert worst < 1e-9


def test_generic_count_is_28_distinct_solutions_in_mirror_pairs(solved):
    for _, _, _, f in solved:
        assert (f.multiplicity == 1).all()  # 28 distinct solutions per joint vector
        # the reflection in the base plane maps the set onto itself: (z, a, b) -> (-z, -a, -b)
        m = -f.pose
        d = _angles_close(m[:, :, None, :], f.pose[:, None, :, :]) + np.abs(
            m.imag[:, :, None, :] - f.pose.imag[:, None, :, :]
        ).max(-1)
        assert d.min(-1).max() < 1e-7
        # real solutions come in such pairs too: an even count
        assert (f.real.sum(-1) % 2 == 0).all()


def test_no_solution_outside_the_28():
    """Newton from 400 random complex starts per joint vector finds only the 28."""
    rng = np.random.default_rng(5)
    for _ in range(2):
        g = _design(rng)
        q = K.inverse(g, _poses(rng, 1))[0]
        f = K.forward(g, q)
        x = rng.normal(size=(400, 3)) * [1.5, 2.0, 2.0] + 1j * rng.normal(size=(400, 3))
        with np.errstate(all="ignore"):
            for _ in range(60):
                r = K.constraint_residuals(g, q, x)
                J = K.jacobian(g, x)
                ok = np.abs(np.linalg.det(J)) > 1e-12
                step = np.linalg.solve(np.where(ok[:, None, None], J, np.eye(3)), r[..., None])[..., 0]
                x = np.where(ok[:, None] & np.isfinite(step), x - step, x)
            good = (K.relative_residuals(g, q, x).max(-1) < 1e-12) & (np.abs(x).max(-1) < 8)
        found = x[good]
        assert len(found) > 30
        feat = lambda p: np.concatenate([p[..., :1], np.exp(1j * p[..., 1:])], -1)  # noqa: E731
        dist = np.abs(feat(found)[:, None, :] - feat(f.pose)[None, :, :]).max(-1).min(-1)
        assert dist.max() < 1e-6  # every converged start is one of the 28


def test_ik_fk_round_trip(solved):
    for g, x, q, f in solved:
        assert _angles_close(f.pose, x[:, None, :]).min(-1).max() < 1e-9
        # the IK is the leg length: |P + R B - A|
        A, B = g
        R = K.rotation(x[:, 1], x[:, 2])
        P = np.stack([0 * x[:, 0], 0 * x[:, 0], x[:, 0]], -1)
        legs = P[:, None, :] + np.einsum("njk,ik->nij", R, np.c_[B, np.zeros(3)]) - np.c_[A, np.zeros(3)]
        assert np.allclose(q, np.linalg.norm(legs, axis=-1))
        # every real solution maps back to the joints
        xr = np.real(f.pose)[f.real]
        assert np.allclose(K.inverse(g, xr), np.repeat(q, f.real.sum(-1), axis=0), atol=1e-9)


def test_inputs_are_not_mutated():
    rng = np.random.default_rng(2)
    g = _design(rng)
    q = K.inverse(g, _poses(rng, 3))
    q0, a0, b0 = q.copy(), g[0].copy(), g[1].copy()
    K.forward(g, q)
    assert np.array_equal(q, q0) and np.array_equal(g[0], a0) and np.array_equal(g[1], b0)


@pytest.mark.parametrize("index", range(4))
def test_special_points_are_eightfold(index):
    rng = np.random.default_rng(11)
    g = _design(rng)
    names, q, x = K.special_points(g)
    assert x[index, 0] == 0.0 and set(np.round(np.cos(x[index, 1:]))) <= {-1.0, 1.0}
    # the whole Jacobian vanishes: rank 0
    assert np.abs(K.jacobian(g, x[index])).max() < 1e-12
    f = K.forward(g, q[index])
    at = _angles_close(f.pose, x[index]) + np.abs(f.pose.imag).max(-1) < 1e-9
    assert at.sum() == 8 and (f.multiplicity[at] == 8).all()
    assert (f.multiplicity[~at] == 1).all()
    # moved off the point, the eight split like sqrt(step) (the map is quadratic there:
    # J = 0) and the other twenty stay away
    spread = []
    for step in (1e-4, 1e-6):
        f2 = K.forward(g, q[index] + step * np.array([1.0, -0.7, 0.4]))
        near = np.sort(_angles_close(f2.pose, x[index]) + np.abs(f2.pose.imag).max(-1))
        assert near[8] > 0.5 and (f2.multiplicity == 1).all()
        spread.append(near[7])
    assert spread[1] < spread[0] / 5 and spread[0] < 0.2
    assert names[index].startswith("λ")


def test_special_points_in_the_robot_and_rest_shape():
    r = robots.get("3ups-pu")
    g = r.default_geometry
    sp = r.special_singularities(g)
    assert sp.names == ("λ00", "λπ0", "λ0π", "λππ")
    assert np.allclose(sp.joints[0], np.linalg.norm(g.g[1] - g.g[0], axis=-1))  # R = I


def test_singularity_slice_lies_on_det_zero():
    r = robots.get("3ups-pu")
    g = r.default_geometry
    curves = r.singularities(g, fixed="l2", value=1.3, samples=81)
    assert curves and all(c.type == "parallel" for c in curves)
    joints = np.concatenate([c.joints for c in curves])
    pose = np.concatenate([c.pose for c in curves])
    assert np.allclose(joints[:, 1], 1.3)
    assert np.allclose(K.inverse(g.g, pose), joints)
    J = K.jacobian(g.g, pose)
    scale = np.prod(np.linalg.norm(J, axis=-1), axis=-1)
    assert np.abs(np.linalg.det(J) / scale).max() < 1e-6
    # two FK solutions coincide there: the point is a double root of the FK
    i = len(joints) // 2
    f = K.forward(g.g, joints[i])
    near = np.sort(_angles_close(f.pose, pose[i]) + np.abs(f.pose.imag).max(-1))
    assert near[1] < 1e-3


def test_bad_designs_raise_field_errors():
    r = robots.get("3ups-pu")
    with pytest.raises(FieldError) as e:
        r.geometry({"a1x": 0.0, "a1y": 0.0, "a2x": 1.0, "a2y": 0.0, "a3x": 2.0, "a3y": 0.0})
    assert e.value.field.startswith("geometry.")
    with pytest.raises(FieldError):  # all base joints on the y axis: the block C_b is singular
        r.geometry({"a1x": 0.0, "a2x": 0.0, "a3x": 0.0, "a1y": 1.0, "a2y": -0.5, "a3y": 0.3})
    with pytest.raises(FieldError) as e:
        r.singularities(r.default_geometry, fixed="l9")
    assert e.value.field == "fixed"


def test_drag_handle_frame_round_trip():
    r = robots.get("3ups-pu")
    g = r.default_geometry
    for x in ([1.1, 0.3, -0.4], [0.7, -2.0, 1.2], [1.5, 3.0, -3.0]):
        pos, wxyz = r.ee_frame(g, np.array(x))
        assert pos[:2] == pytest.approx([0.0, 0.0])
        back = r.pose_from_frame(g, pos, wxyz)
        assert _angles_close(back, np.array(x)) < 1e-12
