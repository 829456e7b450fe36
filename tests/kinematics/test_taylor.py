"""Second-order Taylor stability (3.6.1) reproduces the thesis's examples 3.6.2-3.6.4 to the
printed digits, and its sign maps (fig. 3.32) agree with a brute force that recomputes the
exact perturbed locus."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import taylor as T

LIPS_G0 = np.array([1.4, 2, -1.5, 1.06, 1.1, 5.65, 2.800304375])  # 3.6.2
LIPS_Y0 = np.array([1.953791747, 1.571336043])
QUAD_G0 = np.array([1.5, 0.5, 0, 0.5, 0.5, np.pi, 1])  # 3.6.3
QUAD_Y0 = np.array([np.pi, 0.0])
NAMES = ("c2", "c3", "d3", "l1", "l3", "beta", "rho3")


def _model(kind: str) -> T.Model:
    r = robots.get(kind)
    assert isinstance(r, robots.TaylorAnalysis)
    return r.taylor_model()


def _digits(value: float, printed: float, decimals: int) -> None:
    """``value`` is the thesis's ``printed`` number to its last printed digit (the thesis
    rounds some numbers and truncates others: 14.33257 is printed 14.3325)."""
    assert abs(value - printed) < 10**-decimals, (value, printed)


def test_lips_expansion_matches_3_69_and_3_70():
    a = T.analyse(_model("3rpr"), LIPS_Y0, LIPS_G0, tuple(range(7)))
    assert a.status == "isolated"
    assert np.abs(a.y0 - LIPS_Y0).max() < 1e-8  # the printed y0 is the critical point
    for got, want in zip(a.H11_half.ravel(), [-11.8582, 0.6271, 0.6271, -2.2934], strict=True):
        _digits(float(got), want, 4)
    K = [
        [1.9288, -4.4937],
        [-2.6264, 4.4935],
        [14.9892, -6.2409],
        [8.8979, 0.0256],
        [-22.3009, 8.0256],
        [-3.0089, 0.0440],
        [14.3325, -7.4679],
    ]
    for j, row in enumerate(K):
        for i in range(2):
            _digits(float(a.K[i, j]), row[i], 4)


def test_lips_u_matches_3_71():
    """The terms of u to 3e-4 relative: (3.71) was printed from slightly different numbers
    than (3.72)-(3.73) (it gives -3.7941 for drho3, where the 1206.22 of (3.72) needs
    -3.7951, which is what is computed here)."""
    a = T.analyse(_model("3rpr"), LIPS_Y0, LIPS_G0, tuple(range(7)))
    ix = {n: i for i, n in enumerate(NAMES)}

    def coef(p: str, q: str | None = None) -> float:
        if q is None:
            return float(a.u_linear[ix[p]])
        i, j = ix[p], ix[q]
        return float(a.u_quadratic[i, i] if i == j else 2 * a.u_quadratic[i, j])

    printed_quadratic = [
        ("c2", "c3", -2.5537),
        ("c2", "d3", 3.5688),
        ("c2", "l1", 7.9784),
        ("c2", "l3", -13.481),
        ("c3", "c3", 2.5536),
        ("c3", "l3", 16.382),
        ("d3", "d3", -2.6245),
        ("d3", "beta", 13.546),
        ("l1", "l3", 3.8633),
        ("l3", "beta", -16.061),
        ("beta", "rho3", 14.882),
        ("rho3", "rho3", -1.3549),
    ]
    for p, q, printed in printed_quadratic:
        assert coef(p, q) == pytest.approx(printed, rel=3e-4), (p, q)
    for name, printed in (
        ("c2", -2.4456),
        ("c3", 2.4422),
        ("d3", -3.1068),
        ("l3", 4.0521),
        ("rho3", -3.7941),
    ):
        assert coef(name) == pytest.approx(printed, rel=3e-4), name


def test_lips_omega_of_rho3_matches_3_72():
    a = T.analyse(_model("3rpr"), LIPS_Y0, LIPS_G0, (6,))
    _digits(float(a.omega_linear[0]), 1206.22, 2)
    _digits(float(a.omega_quadratic[0, 0]), -11406.38, 2)
    # 3.6.2.1: drho3 < 0 gives a real ellipse, drho3 > 0 an imaginary one
    assert a.omega(np.array([-1e-5])) < 0 < a.omega(np.array([1e-5]))


def test_lips_omega_of_c2_rho3_matches_3_73():
    a = T.analyse(_model("3rpr"), LIPS_Y0, LIPS_G0, (0, 6))
    Q, L = a.omega_quadratic, a.omega_linear
    _digits(float(Q[0, 0]), -2811.780, 2)  # printed -2811.780; computed -2811.783
    _digits(float(2 * Q[0, 1]), -10847.38, 1)
    _digits(float(Q[1, 1]), -11406.38, 2)
    _digits(float(L[0]), 777.4378, 3)  # printed 777.4378; computed 777.4385
    _digits(float(L[1]), 1206.22, 2)


def test_isolated_quadruple_matches_3_74_to_3_77():
    a = T.analyse(_model("3rpr"), QUAD_Y0, QUAD_G0, tuple(range(7)))
    assert a.status == "isolated"
    assert np.allclose(a.H11_half, [[1, -0.25], [-0.25, 1.5]], atol=1e-8)
    # K depends only on d3 and beta (3.75)
    want = np.zeros((2, 7))
    want[:, 2] = [1.5, -2.5]
    want[:, 5] = [-0.5, -0.75]
    assert np.allclose(a.K, want, atol=1e-8)
    assert np.allclose(a.u_linear, 0, atol=1e-8)
    b = T.analyse(_model("3rpr"), QUAD_Y0, QUAD_G0, (2, 5))
    assert np.allclose(b.u_quadratic, [[-4, 2.5], [2.5, 0]], atol=1e-7)  # u = 5 dd3 dbeta - 4 dd3^2
    # omega = -1.125 (12 dd3^2 - 5 dd3 dbeta + dbeta^2), negative definite (3.77)
    assert np.allclose(b.omega_quadratic, -1.125 * np.array([[12, -2.5], [-2.5, 1]]), atol=1e-7)
    assert np.allclose(b.omega_linear, 0, atol=1e-9)
    assert np.linalg.eigvalsh(b.omega_quadratic).max() < 0


def test_lips_opens_into_a_bicuspid_and_the_quadruple_into_a_deltoid():
    """Brute force on the exact locus: the lips gives a closed curve with two cusps in the
    input plane (fig. 3.31), the quadruple point a deltoid (three cusps, fig. 3.34)."""
    m = _model("3rpr")
    a = T.analyse(m, LIPS_Y0, LIPS_G0, (6,))
    dp = np.array([-1e-5])
    loop = T.exact_loop(m, a, LIPS_G0, dp)
    assert len(loop) > 20
    assert T.cusp_count(m, T.perturbed(LIPS_G0, (6,), dp), loop) == 2
    assert len(T.exact_loop(m, a, LIPS_G0, -dp)) == 0
    b = T.analyse(m, QUAD_Y0, QUAD_G0, (2, 5))
    dq = np.array([0.01, -0.01])  # the perturbation of fig. 3.34
    loop = T.exact_loop(m, b, QUAD_G0, dq)
    g = T.perturbed(QUAD_G0, (2, 5), dq)
    assert T.cusp_count(m, g, loop) == 3
    # the deltoid's cusps of fig. 3.34b: k1 ~ (0.9995, 1.5014), k2 ~ (0.9999, 1.4999), k3 ~ (1.0009, 1.4999)
    x = m.inverse(loop, np.broadcast_to(g, (len(loop), 7)))
    assert np.abs(x.mean(axis=0) - [1.0, 1.5]).max() < 2e-3
    assert 0.9990 < x[:, 0].min() < 0.9998 and 1.0005 < x[:, 0].max() < 1.0013
    assert 1.4995 < x[:, 1].min() < 1.5002 and 1.5010 < x[:, 1].max() < 1.5018


@pytest.mark.parametrize("span", [1e-4, 1e-3])
def test_sign_map_of_fig_3_32_agrees_with_brute_force(span):
    """Over a grid of (dc2, drho3), the predicted sign of omega agrees with whether the exact
    perturbed locus has a closed curve near y0, except within a thin band around omega = 0
    (relative 2 % of the map's range)."""
    m = _model("3rpr")
    a = T.analyse(m, LIPS_Y0, LIPS_G0, (0, 6))
    ax = np.linspace(-span, span, 9)
    checked = disagree = 0
    for dc2 in ax:
        for drho3 in ax:
            dp = np.array([dc2, drho3])
            w = float(a.omega(dp))
            if abs(w) < 0.02 * 1206.22 * span:
                continue
            exact = T.exact_has_loop(m, a, LIPS_G0, dp)
            assert exact is not None
            checked += 1
            disagree += int(exact != (w < 0))
    assert checked > 60 and disagree == 0


def test_large_perturbations_leave_the_quadratic_range():
    """3.6.2.2: far along the segment b of fig. 3.32 the prediction switches back to a real
    ellipse (omega < 0 for drho3 > 0.1057) while the exact locus has no loop near y0."""
    m = _model("3rpr")
    a = T.analyse(m, LIPS_Y0, LIPS_G0, (6,))
    assert a.omega(np.array([0.2])) < 0
    assert T.exact_has_loop(m, a, LIPS_G0, np.array([0.2])) is not True
    root = float(a.omega_linear[0] / -a.omega_quadratic[0, 0])
    assert root == pytest.approx(0.1057, abs=1e-4)


def test_2rprpr_lambda_pi_becomes_a_deltoid_for_any_perturbation():
    """lambda_pi of the analytic 2RPR-PR: omega is zero for the analytic parameters (the point
    stays, it only moves) and negative definite in the slider and platform angles (alpha,
    beta): it always opens into a deltoid, like f4 (3.6.3)."""
    r = robots.get("2rpr-pr")
    m = r.taylor_model()
    g0 = np.array(list(r.taylor_defaults(r.default_geometry).values()))
    y0 = np.array([np.pi, 0.0])
    analytic = T.analyse(m, y0, g0, (0, 1))
    assert np.abs(analytic.omega_quadratic).max() < 1e-12 and np.abs(analytic.omega_linear).max() < 1e-12
    a = T.analyse(m, y0, g0, (4, 5))
    assert a.status == "isolated"
    assert np.linalg.eigvalsh(a.omega_quadratic).max() < 0
    for dp in ([0.01, 0.0], [0.0, -0.01], [0.004, 0.007]):
        dp = np.array(dp)
        assert T.exact_has_loop(m, a, g0, dp) is True
        loop = T.exact_loop(m, a, g0, dp)
        assert T.cusp_count(m, T.perturbed(g0, (4, 5), dp), loop) == 3
    # lambda_0 of this design lies where two branches cross: not an isolated point
    assert T.analyse(m, np.array([0.0, 0.0]), g0, (4, 5)).status == "crossing"


def test_2upsu_point_diamond_is_the_exception_of_3_6_4():
    """The aligned 2UPS-U: the preimage of the isolated joint-space singularity is the line
    beta = -pi/2 of the output plane, on which S vanishes with a nonzero gradient: y0 is not
    a critical point of S and the method does not apply."""
    r = robots.get("2ups-u")
    m = r.taylor_model()
    g0 = np.array(list(r.taylor_defaults(r.presets["aligned-3.6.4"]).values()))
    for alpha in (-1.0, 0.4, 2.0):
        a = T.analyse(m, np.array([alpha, -np.pi / 2]), g0, (1, 2))
        assert a.status == "not-critical"
        assert abs(a.S0) < 1e-12 and abs(a.grad_y[0]) < 1e-12 and abs(a.grad_y[1]) > 1e-2
    # every point of the line maps to one input point: the "point diamond"
    x = m.inverse(np.stack([np.linspace(-3, 3, 7), np.full(7, -np.pi / 2)], -1), np.broadcast_to(g0, (7, 12)))
    assert np.ptp(x, axis=0).max() < 1e-12
