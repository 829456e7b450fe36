"""Workspace engine (thesis ch. 6) on synthetic maps with known workspaces."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics import FieldError, _workspace_kernels
from kinematics import workspace as W

L1, L2 = 1.0, 0.8
Q_LO, Q_HI = np.array([-np.pi / 2, -2.5]), np.array([np.pi / 2, 2.5])


def arm_map(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar 2R arm with joint limits: a crescent-shaped workspace with a curved boundary."""
    x = L1 * np.cos(q[:, 0]) + L2 * np.cos(q[:, 0] + q[:, 1])
    y = L1 * np.sin(q[:, 0]) + L2 * np.sin(q[:, 0] + q[:, 1])
    return np.stack([x, y], -1)[:, None, :], np.ones((q.shape[0], 1), bool)


def arm_problem() -> W.Problem:
    return W.Problem(W.SamplingSpace(Q_LO, Q_HI, np.array([False, False])), arm_map, ("x", "y"))


def ground_truth(grid: W.CellGrid, n: int = 1500) -> np.ndarray:
    """Cells reached by a dense regular joint grid (the 'true' workspace at this resolution)."""
    a, b = np.meshgrid(np.linspace(Q_LO[0], Q_HI[0], n), np.linspace(Q_LO[1], Q_HI[1], n))
    pts, _ = arm_map(np.stack([a.ravel(), b.ravel()], -1))
    c = grid.locate(pts[:, 0])
    occ = np.zeros(grid.size, bool)
    occ[c[c >= 0]] = True
    return occ.reshape(grid.cells)


GRID = W.grid_from([-2.0, -2.0], [2.0, 2.0], [40, 40])


# ----------------------------------------------------------------------------- sampling


def test_beta_sampling_favours_limits_and_periodic_stays_uniform() -> None:
    space = W.SamplingSpace(np.array([0.0, -np.pi]), np.array([2.0, np.pi]), np.array([False, True]))
    rng = np.random.default_rng(0)
    r_u = (space.sample(rng, 50_000) - space.lo) / space.span
    r_b = (space.sample(rng, 50_000, beta=0.1) - space.lo) / space.span
    near = lambda r: np.mean((r < 0.05) | (r > 0.95), axis=0)  # noqa: E731
    assert near(r_u)[0] == pytest.approx(0.10, abs=0.01)
    assert near(r_b)[0] > 0.7  # U-shaped beta(0.1) piles up at the limits (fig. 6.6)
    assert near(r_b)[1] == pytest.approx(0.10, abs=0.01)  # unbounded revolute: uniform
    assert np.all((r_b >= 0) & (r_b <= 1))


def test_wrap_and_inside_never_mutate() -> None:
    lo, hi = np.array([0.0, 0.0]), np.array([1.0, 2 * np.pi])
    space = W.SamplingSpace(lo, hi, np.array([False, True]))
    q = np.array([[0.5, 7.0], [1.5, -1.0]])
    q0 = q.copy()
    w = space.wrap(q)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_allclose(w[:, 1], [7.0 - 2 * np.pi, 2 * np.pi - 1.0])
    np.testing.assert_array_equal(space.inside(w), [True, False])
    np.testing.assert_array_equal(lo, [0.0, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"lo": [0, 0], "hi": [1], "periodic": None}, "space"),
        ({"lo": [0, 1], "hi": [1, 1], "periodic": None}, "space"),
        ({"lo": [0, np.nan], "hi": [1, 2], "periodic": None}, "space"),
    ],
)
def test_bad_space(kwargs: dict, field: str) -> None:
    with pytest.raises(FieldError) as e:
        W.SamplingSpace(**kwargs)
    assert e.value.field == field


@pytest.mark.parametrize(
    ("lo", "hi", "cells", "field"),
    [
        ([0, 0], [1, 1], [10], "box.cells"),
        ([0, 0], [1, 1], [10, 0], "box.cells"),
        ([0, 0], [1, 1], [10, 2.5], "box.cells"),
        ([0, 0], [0, 1], [10, 10], "box.max"),
        ([0, 0, 0, 0], [1, 1, 1, 1], [2, 2, 2, 2], "box.max"),
        ([0, 0], [1, np.inf], [2, 2], "box"),
        ([0, 0], [1, 1], [1, 1], "box.cells"),
        ([0, 0, 0], [1, 1, 1], [400, 400, 400], "box.cells"),
    ],
)
def test_bad_box(lo: list, hi: list, cells: list, field: str) -> None:
    with pytest.raises(FieldError) as e:
        W.grid_from(lo, hi, cells)
    assert e.value.field == field


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda p, g: W.monte_carlo(p, g, beta=0.0, points=10), "beta"),
        (lambda p, g: W.monte_carlo(p, g, beta=1.5, points=10), "beta"),
        (lambda p, g: W.monte_carlo(p, g, beta=float("nan"), points=10), "beta"),
        (lambda p, g: W.monte_carlo(p, g), "points"),
        (lambda p, g: W.monte_carlo(p, g, points=0), "points"),
        (lambda p, g: W.monte_carlo(p, g, time_budget_s=-1.0), "time_budget_s"),
        (lambda p, g: W.gaussian_growth(p, g, W.GGParams(omega=1.0)), "gg.omega"),
        (lambda p, g: W.gaussian_growth(p, g, W.GGParams(Nc=0)), "gg.Nc"),
        (lambda p, g: W.gaussian_growth(p, g, W.GGParams(seed_beta=2.0)), "gg.seed_beta"),
        (lambda p, g: W.gaussian_growth(p, g, W.GGParams(sigma_init_factor=0)), "gg.sigma_init_factor"),
        (lambda p, g: W.monte_carlo(p, W.grid_from([0, 0, 0], [1, 1, 1], [2, 2, 2]), points=5), "box.min"),
    ],
)
def test_bad_engine_input(call, field: str) -> None:
    with pytest.raises(FieldError) as e:
        call(arm_problem(), GRID)
    assert e.value.field == field


# ----------------------------------------------------------------------------- cells


def test_locate_and_centers() -> None:
    g = W.grid_from([0.0, 0.0, -1.0], [4.0, 2.0, 1.0], [4, 2, 1])
    pts = np.array([[0.0, 0.0, 0.0], [3.99, 1.99, 0.5], [4.0, 2.0, 1.0], [4.01, 1, 0], [1, 1, -1.5]])
    c = g.locate(pts)
    np.testing.assert_array_equal(c, [0, 7, 7, -1, -1])
    np.testing.assert_allclose(g.centers(np.array([0, 7])), [[0.5, 0.5, 0.0], [3.5, 1.5, 0.0]])
    # many points take the parallel kernel, few the serial one: the same cells either way
    rng = np.random.default_rng(0)
    many = np.concatenate([rng.uniform([-0.5, -0.5, -1.5], [4.5, 2.5, 1.5], (5000, 3)), pts])
    big = g.locate(many)
    assert many.shape[0] >= _workspace_kernels.LOCATE_PARALLEL_MIN > pts.shape[0]
    np.testing.assert_array_equal(big[-5:], c)
    pieces = [g.locate(many[i : i + 1000]) for i in range(0, many.shape[0], 1000)]
    np.testing.assert_array_equal(big, np.concatenate(pieces))
    assert 0 < np.sum(big < 0) < big.size


def test_boundary_of_a_disc_and_a_cube() -> None:
    yy, xx = np.mgrid[-10:11, -10:11]
    disc = xx**2 + yy**2 <= 49
    b = W.boundary_mask(disc)
    ref = np.zeros_like(disc)
    padded = np.pad(disc, 1)
    for i, j in np.argwhere(disc):  # brute force: an empty cell among the 8 around (i, j)
        ref[i, j] = not padded[i : i + 3, j : j + 3].all()
    np.testing.assert_array_equal(b, ref)
    assert b[10, 17] and b[10, 3] and not b[10, 10] and not b[10, 15] and b[10, 16]
    cube = np.ones((3, 3, 3), bool)
    assert W.boundary_mask(cube).sum() == 26  # neighbours outside the grid count as empty
    slab = np.ones((3, 3, 1), bool)  # a singleton axis is not discretised: 8-neighbours
    np.testing.assert_array_equal(W.boundary_mask(slab)[..., 0], W.boundary_mask(np.ones((3, 3), bool)))
    assert W.boundary_mask(slab).sum() == 8


def test_database_caps_cells_and_points_lie_in_their_cells() -> None:
    res = W.monte_carlo(arm_problem(), GRID, points=20_000, capacity=3, seed=1)
    assert res.generated == 20_000 and res.samples == 20_000
    assert res.counts.max() == 3
    assert res.points.shape[0] == res.counts.sum() == res.joints.shape[0]
    np.testing.assert_array_equal(GRID.locate(res.points), res.cell)
    np.testing.assert_allclose(arm_map(res.joints)[0][:, 0], res.points)  # stored q made X


# ----------------------------------------------------------------------------- classical MC


def test_monte_carlo_budget_progress_and_cancel() -> None:
    seen: list[float] = []
    res = W.monte_carlo(arm_problem(), GRID, points=50_000, chunk=5000, progress=seen.append)
    assert res.status == "done" and res.generated == 50_000
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) >= 5
    calls = iter(range(100))
    res = W.monte_carlo(arm_problem(), GRID, time_budget_s=60.0, chunk=1000, cancel=lambda: next(calls) >= 3)
    assert res.status == "cancelled" and res.samples == 3000
    res = W.monte_carlo(arm_problem(), GRID, time_budget_s=0.2, chunk=1000)
    assert res.status == "done" and 0.2 <= res.seconds < 2.0 and res.samples > 0


def test_monte_carlo_with_impossible_constraint_terminates() -> None:
    never = W.Problem(arm_problem().space, lambda q: (arm_map(q)[0], np.zeros((len(q), 1), bool)), ("x", "y"))
    res = W.monte_carlo(never, GRID, points=10, chunk=100_000)
    assert res.status == "budget" and res.generated == 0 and res.samples == 1_000_000


# ----------------------------------------------------------------------------- Gaussian growth


# the serial reference runs Algorithm 3 one sample at a time (~1.6 s CPU; a loaded 2-core
# machine can stretch its wall time tenfold)
@pytest.mark.timeout(400)
def test_gg_batched_reaches_the_same_cells_as_the_serial_algorithm() -> None:
    truth = ground_truth(GRID)
    params = W.GGParams(seeds=100, seed_beta=0.1, Nc=4, nf_max=10, omega=1.01)
    serial = W.gaussian_growth_reference(arm_problem(), GRID, params, seed=3)
    batched = W.gaussian_growth(arm_problem(), GRID, params, seed=4)
    assert serial.status == batched.status == "done"
    n_true = int(truth.sum())
    for res in (serial, batched):
        assert res.counts.max() <= 4
        missed = truth & ~res.occupied
        extra = res.occupied & ~truth
        assert missed.sum() <= 0.02 * n_true, res.method  # only slivers the truth grazes
        # cells outside the dense-grid truth can only be sub-grid slivers on its boundary
        assert np.all(W.boundary_mask(truth | res.occupied)[extra])
    differ = serial.occupied ^ batched.occupied  # only cells the true workspace grazes
    assert differ.sum() <= 0.1 * W.boundary_mask(truth).sum()
    assert np.all(W.boundary_mask(truth | serial.occupied | batched.occupied)[differ])
    # interior cells are not densified to Nc (lines 6-7), boundary cells are
    bound = batched.boundary.reshape(-1)
    assert np.mean(batched.counts[bound] == 4) > 0.9


def chain_map(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar 6R chain of unit links: uniform joint samples rarely stretch it (6.3)."""
    a = np.cumsum(q, axis=1)
    return np.stack([np.cos(a).sum(1), np.sin(a).sum(1)], -1)[:, None, :], np.ones((len(q), 1), bool)


def test_gg_beats_classical_sampling_at_equal_samples() -> None:
    space = W.SamplingSpace(np.array([-0.5] + [-1.0] * 5), np.array([0.5] + [1.0] * 5), np.zeros(6, bool))
    prob = W.Problem(space, chain_map, ("x", "y"))
    grid = W.grid_from([-1.0, -6.5], [6.5, 6.5], [40, 60])
    gg = W.gaussian_growth(prob, grid, W.GGParams(seeds=200, Nc=4), seed=0)
    uni = W.monte_carlo(prob, grid, max_samples=gg.samples, seed=0)
    beta = W.monte_carlo(prob, grid, beta=0.1, max_samples=gg.samples, seed=0)
    assert gg.cells_reached > 1.05 * uni.cells_reached
    assert gg.cells_reached > beta.cells_reached
    assert gg.points.shape[0] < uni.points.shape[0]  # GG does not densify the interior
    # five times more beta samples find almost nothing GG missed
    big = W.monte_carlo(prob, grid, beta=0.1, max_samples=5 * gg.samples, seed=1)
    assert (big.occupied & ~gg.occupied).sum() < 0.03 * gg.cells_reached


def test_gg_progress_cancel_budget_and_periodic_joints() -> None:
    seen: list[float] = []
    res = W.gaussian_growth(arm_problem(), GRID, W.GGParams(seeds=50, Nc=4), progress=seen.append)
    assert res.status == "done" and seen == sorted(seen) and seen[-1] > 0.9
    assert res.stats["seed_points"] == 50 and res.stats["rounds"] > 1
    k = iter(range(1000))
    res = W.gaussian_growth(arm_problem(), GRID, W.GGParams(seeds=50, Nc=4), cancel=lambda: next(k) > 4)
    assert res.status == "cancelled" and res.cells_reached > 0
    fine = W.grid_from([-2.0, -2.0], [2.0, 2.0], [400, 400])
    # 10 ms cannot fill 160,000 cells ten deep, however fast the compiled rounds run
    res = W.gaussian_growth(arm_problem(), fine, W.GGParams(seeds=50, Nc=10), time_budget_s=0.01)
    assert res.status == "budget" and res.seconds < 3.0
    # a full circle of the first joint (unbounded revolute): the annulus, wrapped samples
    ring = W.Problem(
        W.SamplingSpace(np.array([0.0, -2.5]), np.array([2 * np.pi, 2.5]), np.array([True, False])),
        arm_map,
        ("x", "y"),
    )
    res = W.gaussian_growth(ring, GRID, W.GGParams(seeds=50, Nc=4))
    r = np.hypot(*res.points.T)
    assert 0.59 < r.min() < 0.65 and r.max() > 1.75  # |q2| <= 2.5: r >= 0.598
    assert np.all(res.joints[:, 0] >= 0)
    assert np.all(res.joints[:, 0] < 2 * np.pi)
    assert res.occupied[20, 2] and res.occupied[2, 20]  # all around the circle


def test_gg_with_multiple_solutions_and_narrow_constraint() -> None:
    """Two 'assembly modes' per sample (mirror images), and a narrow inequality |y| < eps
    (6.5.2.1) that classical sampling rarely satisfies but GG follows."""

    def two_modes(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = arm_map(q)[0][:, 0]
        pts = np.stack([p, p * [1.0, -1.0]], axis=1)
        return pts, np.abs(pts[..., 1] - 0.5) < 0.01

    prob = W.Problem(arm_problem().space, two_modes, ("x", "y"))
    slab = W.grid_from([-2.0, 0.49], [2.0, 0.51], [80, 1])
    gg = W.gaussian_growth(prob, slab, W.GGParams(seeds=20, Nc=5), seed=0)
    mc = W.monte_carlo(prob, slab, max_samples=gg.samples, seed=0)
    assert gg.status == "done"
    x = gg.points[:, 0]
    assert x.min() < -0.2 and x.max() > 1.6  # both sides of the line y = 0.5
    assert gg.cells_reached >= mc.cells_reached
    assert np.all(np.abs(gg.points[:, 1] - 0.5) < 0.01)


def test_slice_of_a_ball() -> None:
    def ball(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q[:, None, :], (np.sum(q**2, axis=1) <= 1.0)[:, None]

    prob = W.Problem(
        W.SamplingSpace(np.full(3, -1.0), np.full(3, 1.0), np.zeros(3, bool)), ball, ("x", "y", "z")
    )
    grid = W.grid_from([-1.2] * 3, [1.2] * 3, [24, 24, 24])
    res = W.gaussian_growth(prob, grid, W.GGParams(seeds=200, Nc=3))
    ring = res.slice(2, 0.05)
    r = np.hypot(ring[:, 0], ring[:, 1])
    assert np.all(np.abs(ring[:, 2] - 0.05) < 0.05 + 1e-12)
    assert r.min() > 0.75 and r.max() < 1.1  # a circle of radius ~1, no interior cells
    assert res.boundary_points().shape == (res.boundary_cells, 3)
    with pytest.raises(FieldError) as e:
        res.slice(2, 5.0)
    assert e.value.field == "slice.value"


def test_collision_callable_removes_points() -> None:
    """A collision model given as a callable (line 17): a wall at x < 0.2 is never entered."""
    calls: list[int] = []

    def wall(q: np.ndarray, p: np.ndarray) -> np.ndarray:
        calls.append(len(q))
        return p[:, 0] < 0.2

    prob = W.Problem(arm_problem().space, arm_map, ("x", "y"), collides=wall)
    for res in (
        W.monte_carlo(prob, GRID, points=5000, seed=0),
        W.gaussian_growth(prob, GRID, W.GGParams(seeds=50, Nc=3), seed=0),
    ):
        assert res.points.shape[0] > 100 and np.all(res.points[:, 0] >= 0.2)
    free = W.monte_carlo(arm_problem(), GRID, points=5000, seed=0)
    assert free.points[:, 0].min() < 0.0 and calls
    res = W.monte_carlo(prob, GRID, points=5000, seed=0)
    assert res.generated == 5000 and res.samples > 5000  # colliding samples do not count
