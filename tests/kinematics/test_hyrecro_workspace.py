"""Fast HyReCRo workspace maps against the reference kinematics (and python-fcl)."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from kinematics import hyrecro as K
from kinematics.hyrecro import collision as C
from kinematics.hyrecro import workspace as H

G = (4.0, 4.0, 19.0, 6.0, 15.6, 16.0)  # b, p, rho0, drho, t, h of the benchmark 6.5.1


def joints(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([19 + 6 * rng.random((n, 8)), rng.uniform(-np.pi, np.pi, (n, 2))], 1)


def test_cubic_root_is_the_largest_real_root() -> None:
    rng = np.random.default_rng(1)
    a, b, c = rng.normal(size=(3, 2000)) * [[3.0], [5.0], [4.0]]
    x = H.cubic_largest_real_root(a, b, c)
    for i in range(0, 2000, 97):
        r = np.roots([1.0, a[i], b[i], c[i]])
        assert x[i] == pytest.approx(max(r[np.abs(r.imag) < 1e-7].real), abs=1e-7)


def test_module_h_plus_matches_reference() -> None:
    q = joints(5000)
    ref = K.module_forward(4.0, 4.0, q[:, :2])
    phi, y, real = H.module_h_plus(4.0, 4.0, q[:, 0], q[:, 1])
    assert np.all(real) and np.all(ref.real)
    np.testing.assert_allclose(phi, ref.phi, atol=1e-10)
    np.testing.assert_allclose(y, ref.y, atol=1e-10)


def test_actuated_map_matches_chain_fk_and_fcl_collisions() -> None:
    q = joints(2500, seed=2)
    q0 = q.copy()
    pos, ok = H.actuated_map(G, q, collisions=False)
    f = K.forward(G, q)
    np.testing.assert_allclose(pos, np.real(f.T_B_A[:, :3, 3]), atol=1e-9)
    assert np.all(ok)
    _, ok_c = H.actuated_map(G, q, collisions=True)
    ref = C.postures_collide(G, np.real(f.intermediate), q[:, 8:])
    assert 0.05 < ref.mean() < 0.5  # both outcomes are well represented
    np.testing.assert_array_equal(~ok_c, ref)
    np.testing.assert_array_equal(q, q0)


def test_actuated_map_one_real_root_modules_and_large_hip_angles() -> None:
    """Lengths far outside the limits (the cubic (5.7) often has one real root: the Cardano
    fix-up of the SIMD loop) and hip angles beyond the range of the fast sin/cos."""
    rng = np.random.default_rng(7)
    q = np.concatenate([11 + 22 * rng.random((4000, 8)), rng.uniform(-3e6, 3e6, (4000, 2))], 1)
    q[:8, 8:] = [[np.inf, 0.0], [np.nan, 1.0], [1e300, -2.0], [-8e5, 8e5]] * 2
    pos, ok = H.actuated_map(G, q, collisions=False)
    f = K.forward(G, q[8:])
    np.testing.assert_array_equal(ok[8:], f.real)
    assert 0.05 < ok.mean() < 0.5
    np.testing.assert_allclose(pos[8:][ok[8:]], np.real(f.T_B_A[ok[8:], :3, 3]), atol=1e-10)
    assert np.all(np.isnan(pos[:2]).any(-1)) and np.all(np.isfinite(pos[6:8]))


def test_maps_do_not_depend_on_the_number_of_threads() -> None:
    q = joints(20_000, seed=8)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = H.actuated_map(G, q), H.narrow_map(G, q, eps=(2.0, 0.5, 0.05))
    finally:
        numba.set_num_threads(threads)
    many = H.actuated_map(G, q), H.narrow_map(G, q, eps=(2.0, 0.5, 0.05))
    for a, b in zip(one, many, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])


def test_fast_cos_acos_third_and_sincos_match_libm() -> None:
    """The two libm replacements of the SIMD loops stay within 2 ulp of libm."""
    x = np.concatenate(
        [np.linspace(-1, 1, 4001), -1 + np.logspace(-17, -1, 200), 1 - np.logspace(-17, -1, 200)]
    )
    ref = np.array([math.cos(math.acos(v) / 3) for v in x])
    got = np.array([H._cos_acos_third(v) for v in x])
    assert np.max(np.abs(got - ref)) <= 2.3e-16
    rng = np.random.default_rng(9)
    near = np.arange(-50, 51)[:, None] * (np.pi / 2) + np.linspace(-1e-7, 1e-7, 21)
    x = np.concatenate([rng.uniform(-np.pi, np.pi, 3000), rng.uniform(-8e5, 8e5, 3000), near.ravel()])
    got = np.array([H._sincos(v) for v in x])
    assert np.max(np.abs(got[:, 0] - np.sin(x))) <= 2.3e-16
    assert np.max(np.abs(got[:, 1] - np.cos(x))) <= 2.3e-16


def test_obb_overlap_basic_cases() -> None:
    eye = np.eye(3)[None].repeat(3, 0)
    c0 = np.zeros((3, 3))
    c1 = np.array([[1.9, 0, 0], [2.1, 0, 0], [1.5, 1.5, 0]])
    h = np.ones((3, 3))
    np.testing.assert_array_equal(H.obb_overlap(c0, eye, h, c1, eye, h), [True, False, True])
    # a cube turned 45 deg about z reaches sqrt(2) along x
    c, s = np.cos(np.pi / 4), np.sin(np.pi / 4)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])[None].repeat(2, 0)
    cc = np.array([[2.3, 0, 0], [2.5, 0, 0]])
    np.testing.assert_array_equal(H.obb_overlap(c0[:2], eye[:2], h[:2], cc, Rz, h[:2]), [True, False])


def test_intermediate_map_reproduces_the_actuated_postures() -> None:
    """Map actuated samples to intermediate coordinates (phi, s_j of (6.6)) and back."""
    q = joints(3000, seed=3)
    f = K.forward(G, q)
    v = np.real(f.intermediate)
    p1A, p2A, p1B, p2B, yA, yB = v[:, 0], v[:, 2], v[:, 4], v[:, 6], v[:, 8], v[:, 9]
    s = []
    for p1, p2, y in ((p1A, p2A, yA), (p1B, p2B, yB)):
        lo1, hi1 = K.y_bounds(G, p1)
        lo2, hi2 = K.y_bounds(G, p2)
        lo, hi = lo1 + lo2 - G[5], hi1 + hi2 - G[5]
        s.append((y - lo) / (hi - lo))
    qi = np.stack([p1A, p2A, p1B, p2B, s[0], s[1], q[:, 8], q[:, 9]], -1)
    lo, hi = H.intermediate_bounds(G)
    assert np.all((qi >= lo - 1e-9) & (qi <= hi + 1e-9))
    pos_i, ok_i = H.intermediate_map(G, qi)
    pos_a, ok_a = H.actuated_map(G, q)
    np.testing.assert_allclose(pos_i, pos_a, atol=1e-8)
    np.testing.assert_array_equal(ok_i, ok_a)


def test_planar_map_solves_the_equality_constraints() -> None:
    """6.5.2.2: every valid point has R_B/A = Rz(pi/2) and z = 0 exactly, r1A in limits."""
    rng = np.random.default_rng(4)
    q = 19 + 6 * rng.random((20000, 7))
    pts, ok = H.planar_map(G, q)
    assert pts.shape == (20000, 2, 2) and 0.005 < ok.mean() < 0.5
    i, m = np.nonzero(ok)
    i, m = i[:300], m[:300]
    l1A, l2A, r2A, l1B, r1B, l2B, r2B = q[i].T
    p2A = K.module_forward(4.0, 4.0, np.stack([l2A, r2A], -1)).phi
    p1B = K.module_forward(4.0, 4.0, np.stack([l1B, r1B], -1)).phi
    p2B = K.module_forward(4.0, 4.0, np.stack([l2B, r2B], -1)).phi
    p1A = p2A + p1B - p2B - np.pi / 2
    lo, hi = K.y_bounds(G, p1A)
    c, s = np.cos(p1A), np.sin(p1A)
    y1A = 4 * s + np.sqrt(l1A**2 - (4 * c - 4) ** 2)
    r1A = K.module_inverse(4.0, 4.0, p1A, y1A)[:, 1]
    assert np.all((r1A >= 19 - 1e-9) & (r1A <= 25 + 1e-9))
    theta = np.where(m == 0, 0.0, np.pi)
    full = np.stack([l1A, r1A, l2A, r2A, l1B, r1B, l2B, r2B, theta, theta], -1)
    T = np.real(K.forward(G, full).T_B_A)
    Rz = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(Rz, (len(i), 3, 3)), atol=1e-9)
    np.testing.assert_allclose(T[:, 2, 3], 0.0, atol=1e-9)
    np.testing.assert_allclose(T[:, :2, 3], pts[i, m], atol=1e-9)


def test_narrow_inequalities_hold() -> None:
    q = joints(200_000, seed=5)
    pos, ok = H.narrow_map(G, q, eps=(2.0, 0.5, 0.05))
    assert ok.any()
    assert np.all(np.abs(pos[ok, 2]) < 2.0)
    assert np.all(np.abs(np.cos(q[ok, 8] - q[ok, 9]) - 1) < 0.5)
