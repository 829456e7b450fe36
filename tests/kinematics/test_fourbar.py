"""Four-bar position problem (4.3.1): every solution for any input, the configuration-space
branches and the Grashof classification, on seeded random designs."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import fourbar as K

RNG_SEED = 0


def _designs(n: int) -> list[tuple[float, float, float, float]]:
    rng = np.random.default_rng(RNG_SEED)
    designs = []
    for _ in range(n):
        a, b, f, g = (float(v) for v in rng.uniform(0.3, 2.0, 4))
        designs.append((a, b, f, g))
    return designs


@pytest.mark.parametrize("k", [0, 1, 2], ids=["theta1", "theta2", "theta3"])
def test_both_solutions_close_the_loop_for_any_input(k):
    """Two solutions per input, complex ones included, with loop residual ~ 1e-15."""
    worst = 0.0
    n_complex = n_real = 0
    for g in _designs(40):
        t = np.linspace(-np.pi, np.pi, 37)
        f = K.forward(g, k, t)
        assert f.theta.shape == (37, 2, 3)
        # relative to the size of the loop's terms (cos, sin of a complex angle grow as cosh Im)
        terms = g[0] + sum(c * np.cosh(f.theta[..., j].imag) for j, c in enumerate(g[1:]))
        res = np.abs(K.loop_residual(g, f.theta)).max(axis=-1) / terms
        worst = max(worst, float(res.max()))
        assert np.allclose(f.theta[..., k], t[:, None])
        n_real += int(f.real.sum())
        n_complex += int((~f.real).sum())
    assert worst < 1e-12
    assert n_real > 100 and n_complex > 100  # both kinds were exercised


def test_real_solutions_exactly_inside_the_input_intervals():
    for g in _designs(30):
        for k in range(3):
            t = np.linspace(-np.pi, np.pi, 181)[:-1]
            real = K.forward(g, k, t).real.all(axis=-1)
            inside = np.zeros_like(real)
            for t0, t1 in K.input_intervals(g, k):
                w = np.angle(np.exp(1j * (t - t0))) % (2 * np.pi)
                inside |= w <= (t1 - t0) + 1e-12
            assert np.array_equal(real, inside), (g, k)


def test_dead_points_are_double_solutions_with_aligned_links():
    g = robots.get("4bar").presets["triple-rocker"].g
    for k in range(3):
        dead = K.dead_points(g, k)
        assert len(dead) == 2
        f = K.forward(g, k, dead)
        assert np.all(f.multiplicity == 2) and f.real.all()
        assert np.allclose(f.theta[:, 0], f.theta[:, 1], atol=1e-6)
        a, b = K.others(k)
        th = np.real(f.theta[:, 0])
        assert np.allclose(np.sin(th[:, b] - th[:, a]), 0.0, atol=1e-6)


@pytest.mark.parametrize(
    ("preset", "kind", "branches", "turning"),
    [
        ("triple-rocker", "triple-rocker", 1, (False, False, False)),
        ("crank-rocker", "crank-rocker", 2, (True, False, False)),
        ("double-crank", "double-crank", 2, (True, True, True)),
        ("double-rocker", "double-rocker", 2, (False, True, False)),
    ],
)
def test_branches_match_grashof(preset, kind, branches, turning):
    """Grashof: the shortest link turns fully; the configuration space has one branch
    (non-Grashof) or two (Grashof), each closing the loop to rounding."""
    g = robots.get("4bar").presets[preset].g
    assert K.grashof(g).type == kind
    br = K.configuration_branches(g, 721)
    assert len(br) == branches
    for b in br:
        assert np.abs(K.loop_residual(g, b)).max() < 1e-12
        assert np.allclose(np.exp(1j * b[0]), np.exp(1j * b[-1]), atol=1e-9)  # closed
        assert tuple(K.winds(b, j) for j in range(3)) == turning
        assert np.abs(np.diff(b, axis=0)).max() < 0.1  # continuous: no jump between solutions


def test_grashof_on_random_designs_matches_crank_rotation():
    """Where the crank is shortest, it turns fully exactly when s + l < p + q."""
    rng = np.random.default_rng(RNG_SEED)
    checked = 0
    for _ in range(200):
        g = tuple(float(v) for v in rng.uniform(0.3, 2.0, 4))
        gr = K.grashof(g)
        if gr.shortest != 1:
            continue
        checked += 1
        rotates = K.input_intervals(g, 0) == [(-np.pi, np.pi)]
        assert rotates == (gr.kind == "grashof"), g
    assert checked > 20


def test_robot_ik_fk_round_trip_and_counts_on_random_designs():
    r = robots.get("4bar")
    rng = np.random.default_rng(RNG_SEED)
    done = 0
    for l0, l1, l2, l3 in _designs(25):
        for inp in (1, 2, 3):
            g = r.geometry({"l0": l0, "l1": l1, "l2": l2, "l3": l3, "input": inp})
            t = rng.uniform(-np.pi, np.pi, 20)
            fk = r.fk(g, t[:, None])
            assert fk.count == 2
            for b, i in zip(*np.nonzero(fk.real), strict=True):
                x = np.real(fk.pose[b, i])
                ik = r.ik(g, x)
                assert abs(ik.joints[0, 0] - t[b]) < 1e-12
                again = r.fk(g, np.real(ik.joints[0]))
                assert np.abs(np.exp(1j * again.pose[again.real]) - np.exp(1j * x)).max(axis=-1).min() < 1e-9
                done += 1
    assert done > 500


def test_input_must_be_one_two_or_three():
    from kinematics import FieldError

    r = robots.get("4bar")
    for bad in (0, 4, 1.5, True):
        with pytest.raises(FieldError) as e:
            r.geometry({"input": bad})
        assert e.value.field == "geometry.input"
    assert r.geometry({"input": 2.0}).input == 2
