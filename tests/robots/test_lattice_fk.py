"""The planning lattice's compiled FK (Aberth-Ehrlich roots of the three-circle sextic,
:func:`kinematics._circle_kernels.poly_roots`) against the numpy reference (companion
eigenvalues, :meth:`Robot.fk`): the same solutions per cell in another order, so the same
feasibility, the same det J signs and the same plans (thesis 4.4.6; 3.2, 3.4.2)."""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import robots
from kinematics import FieldError
from kinematics import threerpr as K3
from kinematics._circle_kernels import _vieta_sum_ok, aberth_roots, companion_roots, poly_roots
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
    _, converged = aberth_roots(np.ascontiguousarray(c))
    assert converged.all()  # no fallback: these are the Aberth roots
    for i, ci in enumerate(c):
        ref = np.roots(ci)
        d = np.abs(ref[:, None] - got[i][None, :])
        rows, cols = linear_sum_assignment(d)
        scale = np.maximum(1.0, np.abs(ref[rows]))
        # a double root is ill-conditioned: sqrt(eps) accuracy, like the eigenvalues'
        assert np.all(d[rows, cols] <= 1e-6 * scale), i
    assert np.isfinite(got).all()


def _random_polys(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.ascontiguousarray(rng.normal(size=(n, 7)) + 1j * rng.normal(size=(n, 7)))


def test_unconverged_aberth_cells_are_flagged_and_get_the_numpy_roots() -> None:
    """Capped at one iteration the Aberth iteration cannot converge: every polynomial is
    flagged, and poly_roots gives what np.roots gives for it (same order, same values), not
    the unconverged iterates."""
    c = _random_polys(40, 5)
    z1, converged = aberth_roots(c, 1, 1)
    assert not converged.any()
    residual = np.array([np.abs(np.polyval(ci, zi)).max() for ci, zi in zip(c, z1, strict=True)])
    assert residual.min() > 1e-6  # the iterates are no roots: using them would be wrong
    got = poly_roots(c, 1, 1)
    for ci, gi in zip(c, got, strict=True):
        np.testing.assert_allclose(gi, np.roots(ci), rtol=1e-12, atol=1e-14)
    # the default cap converges on the same polynomials: the fallback is for failures only
    z, converged = aberth_roots(c)
    assert converged.all() and np.array_equal(poly_roots(c), z)


def test_a_partial_failure_falls_back_only_where_flagged() -> None:
    """A batch where only some polynomials fail (a cap of 6 iterations from the circle, none
    from the neighbour): the converged ones keep their Aberth roots, the others get the
    companion eigenvalues; every row's roots are the polynomial's roots."""
    c = _random_polys(60, 7)
    z, converged = aberth_roots(c, 6, 0)
    assert 0 < converged.sum() < len(c)
    got = poly_roots(c, 6, 0)
    assert np.array_equal(got[converged], z[converged])
    assert np.array_equal(got[~converged], companion_roots(c[~converged]))
    for ci, gi in zip(c, got, strict=True):
        ref = np.roots(ci)
        d = np.abs(ref[:, None] - gi[None, :])
        rows, cols = linear_sum_assignment(d)
        assert np.all(d[rows, cols] <= 1e-8 * np.maximum(1.0, np.abs(ref[rows])))


def test_a_root_found_twice_fails_the_vieta_check() -> None:
    """Every iterate may pass the residual stop while one root is found twice and another is
    missed: the sum of the roots (Vieta) tells."""
    roots = np.array([1.0, -2.0, 0.5j, 3.0 + 1.0j, -1.0 - 1.0j, 0.25])
    c = np.poly(roots).astype(complex)
    assert _vieta_sum_ok(c, roots.astype(complex))
    twice = roots.astype(complex)
    twice[1] = twice[0]
    assert not _vieta_sum_ok(c, twice)


def test_non_finite_coefficients_give_nan_roots_not_an_error() -> None:
    c = _random_polys(5, 9)
    c[2, 3] = np.nan
    got = poly_roots(c)
    assert np.isnan(got[2]).all()
    ok = np.arange(5) != 2
    assert np.isfinite(got[ok]).all()


def test_lattice_fk_with_every_cell_falling_back_has_the_reference_solutions(monkeypatch) -> None:
    """The lattice FK (fk ordered=False) with the Aberth iteration capped so that every cell
    falls back: it still has the ordered FK's solutions (the fallback's roots are used, and
    are right)."""
    r = robots.get("3rpr")
    assert isinstance(r, PlanningRobot)
    g = r.geometry(GENERAL_3RPR)
    rng = np.random.default_rng(11)
    q = np.column_stack([np.full(200, 0.4), rng.uniform(0.8, 1.8, 200), rng.uniform(0.8, 1.8, 200)])
    calls = []

    def capped(c):
        calls.append(int((~aberth_roots(c, 1, 1)[1]).sum()))
        return poly_roots(c, 1, 1)

    monkeypatch.setattr(K3, "poly_roots", capped)
    fast = r.lattice_fk(g, q)
    assert calls == [200]  # every cell was flagged
    ref = r.fk(g, q)
    for cell in range(len(q)):
        d = np.abs(ref.pose[cell][:, None, :] - fast.pose[cell][None, :, :]).max(axis=-1)
        rows, cols = linear_sum_assignment(d)
        assert np.all(d[rows, cols] < 1e-9), cell
        assert np.array_equal(ref.real[cell, rows], fast.real[cell, cols])


@pytest.mark.parametrize("kind", ["3rpr", "3rrr"])
@pytest.mark.parametrize("ordered", [True, False])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_joint_is_a_field_error_on_both_root_paths(kind, ordered, bad) -> None:
    """A NaN joint raised LinAlgError in the ordered FK's eigensolver and gave NaN poses on
    the lattice path: now both name the joint."""
    r = robots.get(kind)
    g = r.geometry(GENERAL_3RPR) if kind == "3rpr" else r.default_geometry
    q = np.tile(r.home(g), (4, 1))
    q[2, 1] = bad
    with pytest.raises(FieldError) as exc:
        r.fk(g, q, ordered=ordered)  # type: ignore[call-arg]
    assert exc.value.field == f"joints.{r.joint_names[1]}"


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
