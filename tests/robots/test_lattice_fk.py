"""The planning lattice's compiled FK (Aberth-Ehrlich roots of the three-circle sextic,
:func:`kinematics._circle_kernels.poly_roots`) against the numpy reference (companion
eigenvalues, :meth:`Robot.fk`): the same solutions per cell in another order, so the same
feasibility, the same det J signs and the same plans (thesis 4.4.6; 3.2, 3.4.2)."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import robots
from kinematics._circle_kernels import poly_roots
from robots import EndpointSpec, PlanningRobot
from robots import _planning as RP

GENERAL_3RPR = {"c2": 1.0, "c3": 0.4, "d3": 0.8, "l2": 0.7, "l3": 0.6, "beta": 0.9}


def test_aberth_roots_are_the_companion_eigenvalues() -> None:
    rng = np.random.default_rng(3)
    c = rng.normal(size=(300, 7)) + 1j * rng.normal(size=(300, 7))
    # double and near-double roots, roots at very different moduli
    z0 = rng.normal(size=(100, 6)) + 1j * rng.normal(size=(100, 6))
    z0[:50, 1] = z0[:50, 0]
    z0[50:, 1] = z0[50:, 0] + 1e-5
    z0[::3, 2] *= 1e4
    c = np.concatenate([c, np.array([np.poly(z) for z in z0])])
    got = poly_roots(np.ascontiguousarray(c))
    for i, ci in enumerate(c):
        ref = np.roots(ci)
        d = np.abs(ref[:, None] - got[i][None, :])
        rows, cols = linear_sum_assignment(d)
        scale = np.maximum(1.0, np.abs(ref[rows]))
        # a double root is ill-conditioned: sqrt(eps) accuracy, like the eigenvalues'
        assert np.all(d[rows, cols] <= 1e-6 * scale), i
    assert np.isfinite(got).all()


def _grids(r, g, fixed, q_ref, grid):
    """The configuration grid with the compiled lattice FK and with the reference FK."""
    lat = r._lattice(g, fixed, grid)
    RP._CACHE.clear()
    fast = r.configuration_grid(g, lat, fixed, q_ref)
    RP._CACHE.clear()
    ref = r.configuration_grid.__func__(_Reference(r), g, lat, fixed, q_ref)
    RP._CACHE.clear()
    return fast, ref


class _Reference:
    """The robot with its lattice FK replaced by the ordered reference :meth:`fk`."""

    def __init__(self, robot):
        self._r = robot

    def __getattr__(self, name):
        return getattr(self._r, name)

    def lattice_fk(self, g, q):
        return self._r.fk(g, q)

    def _grid_fk(self, g, q):
        return RP.PlanningRobot._grid_fk(self, g, q)

    @property
    def kind(self):
        return ("reference", self._r.kind)  # its own cache key


@pytest.mark.parametrize(
    ("kind", "geometry", "fixed", "q_ref", "grid"),
    [
        ("3rpr", GENERAL_3RPR, 0, [0.4, 1.3, 1.4], 48),
        ("3rrr", {}, 0, [0.0, 2.8, -0.8], 48),
        ("3rrr", {}, None, [0.0, 0.0, 0.0], 12),
    ],
    ids=["3rpr-slice", "3rrr-slice", "3rrr-3d"],
)
def test_compiled_lattice_fk_has_the_reference_solutions(kind, geometry, fixed, q_ref, grid) -> None:
    r = robots.get(kind)
    g = r.geometry(geometry)
    fast, ref = _grids(r, g, fixed, np.array(q_ref), grid)
    assert np.array_equal(fast.joints, ref.joints)
    # the same feasibility mask (fig. 4.13's forbidden region)
    assert np.array_equal(fast.real.any(axis=-1), ref.real.any(axis=-1))
    assert 0.05 < ref.real.any(axis=-1).mean() < 1.0  # a map with both regions
    n_cells, m = ref.real.shape
    moved = 0
    for cell in range(n_cells):
        d = np.linalg.norm(ref.feat[cell][:, None, :] - fast.feat[cell][None, :, :], axis=-1)
        rows, cols = linear_sum_assignment(d)
        assert np.all(d[rows, cols] < 1e-7), cell
        moved += int(np.any(cols != rows))
        # per solution: the same realness, the same det J sign, the same validity
        assert np.array_equal(ref.real[cell, rows], fast.real[cell, cols])
        assert np.array_equal(ref.allowed[cell, rows], fast.allowed[cell, cols])
        assert np.array_equal(np.sign(ref.det[cell, rows]), np.sign(fast.det[cell, cols]))
        assert np.allclose(ref.det[cell, rows], fast.det[cell, cols], atol=1e-9)
    assert moved > 0.1 * n_cells  # the order differs: the planner must not rely on it


@pytest.mark.parametrize(
    ("kind", "geometry", "start", "ms", "goal", "mg", "change", "grid"),
    [
        (
            "3rrr",
            {},
            [-0.374621385, 2.85627631, -6.54621907e-04],
            2,
            [-0.46980241, 0.7553234, 3.11078309],
            2,
            "none",
            None,
        ),
        (
            "3rpr",
            GENERAL_3RPR,
            [0.4, 1.32524712, 1.46391035],
            3,
            [0.4, 1.32524712, 1.46391035],
            2,
            "nonsingular",
            None,
        ),
        (
            "3rrr",
            {},
            [0.0, 2.77950245, -0.78917059],
            0,
            [0.0, 2.77950245, -0.78917059],
            4,
            "nonsingular",
            None,
        ),
    ],
    ids=["3rrr-3d", "3rpr-cusp", "3rrr-cusp"],
)
def test_plans_on_the_compiled_lattice_match_the_reference(
    kind, geometry, start, ms, goal, mg, change, grid, monkeypatch
) -> None:
    r = robots.get(kind)
    assert isinstance(r, PlanningRobot)
    g = r.geometry(geometry)
    s = EndpointSpec(joints=np.array(start), assembly_mode=ms)
    e = EndpointSpec(joints=np.array(goal), assembly_mode=mg)
    RP._CACHE.clear()
    fast = r.plan(g, s, e, allow_mode_change=change, grid=grid)
    RP._CACHE.clear()
    monkeypatch.setattr(type(r), "lattice_fk", lambda self, g, q: self.fk(g, q))
    ref = r.plan(g, s, e, allow_mode_change=change, grid=grid)
    RP._CACHE.clear()
    assert fast.feasible and ref.feasible
    assert fast.reason is None and ref.reason is None
    assert fast.raw_length == pytest.approx(ref.raw_length, rel=1e-9)
    assert fast.nodes_expanded == ref.nodes_expanded
    assert fast.length == pytest.approx(ref.length, rel=1e-6)
    assert np.allclose(fast.joints[-1], ref.joints[-1]) and np.allclose(fast.pose[-1], ref.pose[-1])
    assert fast.mode_changed == ref.mode_changed and len(fast.cusps) == len(ref.cusps)
