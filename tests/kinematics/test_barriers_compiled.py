"""The compiled barrier search against its numpy/scipy reference (same N(g), same barrier
points), and the Stewart platform with 2D manifolds (thesis 7.3.2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kinematics.barriers import TaskGrid, cluster, find_barriers, sample_manifolds
from kinematics.barriers._kernels import radix_argsort
from kinematics.barriers.clustering import cluster_reference
from kinematics.barriers.sampling import ManifoldSamples, sample_manifolds_reference
from kinematics.barriers.stewart import StewartBarriers
from kinematics.barriers.threerrr import ThreeRRRBarriers
from robots._barriers import EXAMPLES, barrier_problem

#: reduced grids of the four 1D-manifold experiments of table 7.1 (thesis task boxes)
CASES = {
    "stewart-1d": ((12, 12), 120),
    "stewart-1d-collisions": ((10, 10), 100),
    "3rrr": ((9, 9), 50),
    "3rrr-collisions": ((8, 8), 50),
}


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_search_equals_the_reference(name: str) -> None:
    ex = EXAMPLES[name]
    counts, n_s = CASES[name]
    grid = TaskGrid(ex.grid.lower, ex.grid.upper, counts)
    params = dataclasses.replace(ex.params, n_s=n_s)
    fast = find_barriers(ex.problem(), grid, params)
    ref = find_barriers(ex.problem(), grid, dataclasses.replace(params, reference=True))
    assert np.array_equal(fast.counts, ref.counts)
    assert fast.counts.max() >= 1 and (fast.counts == 0).any()  # a boundary inside the box
    assert len(ref.barriers.point) > 0
    assert np.array_equal(fast.barriers.point, ref.barriers.point)
    assert np.array_equal(fast.barriers.direction, ref.barriers.direction)
    assert np.array_equal(fast.barriers.interior, ref.barriers.interior)


STEWART_2D = barrier_problem("stewart", None, None, False, r=2)


@pytest.mark.parametrize("t", [(-0.04, 0.55), (0.1, 0.7)])
def test_stewart_2d_samples_solve_the_system_and_match_the_resultant(t: tuple[float, float]) -> None:
    """The compiled sweep (sign changes of F(beta)) against the roots of the degree-8
    resultant (companion matrix): every sample satisfies (7.9), the compiled one misses at
    most a few percent (tangent root pairs), and the manifold counts agree."""
    tt = np.array(t)
    fast = sample_manifolds(STEWART_2D, tt, 40)
    ref = sample_manifolds_reference(STEWART_2D, tt, 40)
    assert len(fast.theta) > 100
    assert np.abs(STEWART_2D.residuals(fast.theta, fast.psi, tt)).max() < 1e-9
    assert np.abs(STEWART_2D.residuals(ref.theta, ref.psi, tt)).max() < 1e-7
    assert 0.9 * len(ref.theta) <= len(fast.theta) <= len(ref.theta)
    assert cluster(fast, 1.5).count == cluster(ref, 1.5).count >= 1
    # every compiled sample is one of the reference's
    d = np.abs(fast.theta[:, None, :] - ref.theta[None, :, :]).max(axis=-1).min(axis=1)
    assert d.max() < 1e-6


def test_stewart_2d_has_more_workspace_than_1d() -> None:
    """With beta free (7.3.2) every node reachable with beta = 0 (7.3.1) stays reachable,
    and some more become reachable (fig. 7.11 against fig. 7.9)."""
    grid = TaskGrid((-0.46, 0.28), (0.38, 0.83), (7, 7))
    one = find_barriers(
        barrier_problem("stewart", None, None, False, r=1), grid, EXAMPLES["stewart-1d"].params
    )
    two = find_barriers(STEWART_2D, grid, dataclasses.replace(EXAMPLES["stewart-2d"].params, n_s=30))
    assert np.all(two.counts[one.counts > 0] > 0)
    assert (two.counts > 0).sum() > (one.counts > 0).sum()
    assert two.done.all() and len(two.boundary.point) > 0


def test_radix_argsort_is_the_stable_argsort() -> None:
    rng = np.random.default_rng(7)
    for top in (1, 5, 2047, 2048, 3_000_000, 2**40):
        keys = rng.integers(0, top, 3000).astype(np.int64)
        assert np.array_equal(radix_argsort(keys), np.argsort(keys, kind="stable"))
    assert len(radix_argsort(np.zeros(0, dtype=np.int64))) == 0


@pytest.mark.parametrize("dims", [1, 2, 3, 6])
def test_compiled_clustering_equals_the_kd_tree_on_random_clouds(dims: int) -> None:
    """Random walks (chains of adjacent samples) and scattered points, in 1 to 6 dimensions:
    cells with one component and with several, neighbours joined and not."""
    rng = np.random.default_rng(dims)
    box = {1: 3000.0, 2: 150.0, 3: 50.0, 6: 25.0}[dims]
    walks = [
        np.cumsum(rng.uniform(-0.5, 0.5, (300, dims)), axis=0) + rng.uniform(-box, box, dims)
        for _ in range(6)
    ]
    scattered = rng.uniform(-box, box, (400, dims))
    theta = rng.permutation(np.concatenate([*walks, scattered]))
    samples = ManifoldSamples(np.zeros(2), theta, np.zeros((len(theta), 0)), np.full(dims, 2 / 3))
    fast, ref = cluster(samples, 1.5), cluster_reference(samples, 1.5)
    assert 6 < ref.count < len(theta)
    assert fast.count == ref.count
    assert np.array_equal(fast.labels, ref.labels)
    assert np.allclose(fast.scaled, ref.scaled)


def test_compiled_collision_bounds_equal_the_numpy_pre_test() -> None:
    """Stewart 7.3.1 with collisions: the compiled bounds plus fcl keep exactly the samples
    the numpy bounds plus fcl keep, at nodes where some samples collide and some do not."""
    ex = EXAMPLES["stewart-1d-collisions"]
    problem = ex.problem()
    assert isinstance(problem, StewartBarriers)
    free = dataclasses.replace(problem, collisions=False)
    g = ex.grid
    kept = dropped = 0
    for fy, fz in ((0.3, 0.4), (0.5, 0.5), (0.7, 0.6), (0.2, 0.8)):
        t = np.array(g.lower) + np.array((fy, fz)) * (np.array(g.upper) - np.array(g.lower))
        s = sample_manifolds(free, t, 120)
        fast = problem.admissible(s.theta, s.psi, t)
        assert np.array_equal(fast, problem.admissible_reference(s.theta, s.psi, t))
        kept += int(fast.sum())
        dropped += int((~fast).sum())
    assert kept > 0 and dropped > 0


def test_3rrr_fused_collision_sweep_keeps_the_reference_samples() -> None:
    """3RRR 7.3.3 with collisions: the sweep with the link-link test fused in keeps exactly
    the samples of the plain sweep that the numpy separating-axis test accepts, in order,
    at nodes where some samples collide and some do not."""
    ex = EXAMPLES["3rrr-collisions"]
    problem = ex.problem()
    assert isinstance(problem, ThreeRRRBarriers)
    free = dataclasses.replace(problem, collisions=False)
    values = np.linspace(-1.0, 1.0, 200)
    kept = dropped = 0
    for fx, fy in ((0.3, 0.4), (0.5, 0.5), (0.7, 0.6), (0.45, 0.2)):
        t = np.array(ex.grid.lower) + np.array((fx, fy)) * (np.array(ex.grid.upper) - np.array(ex.grid.lower))
        theta, psi = free.sweep(t, values)
        ok = problem.admissible_reference(theta, psi, t)
        fused_theta, fused_psi = problem.sweep(t, values)
        assert np.array_equal(fused_theta, theta[ok])
        assert np.array_equal(fused_psi, psi[ok])
        assert np.array_equal(problem.admissible(theta, psi, t), ok)
        kept += int(ok.sum())
        dropped += int((~ok).sum())
    assert kept > 0 and dropped > 0


def test_closed_form_link_test_equals_the_corner_test_near_contact() -> None:
    """The oriented-box link test of the 3RRR kernel against :func:`rectangles_overlap` on
    random link pairs, half of them placed within 1e-6 m of touching (the margin band)."""
    from kinematics.barriers._sweep_kernels import _links_overlap
    from kinematics.barriers.threerrr import LINK_OVERHANG, LINK_WIDTH, rectangles_overlap

    rng = np.random.default_rng(7)
    n = 4000
    p1 = rng.uniform(-0.2, 0.2, (n, 2))
    q1 = p1 + 0.22 * np.stack([np.cos(a := rng.uniform(0, 2 * np.pi, n)), np.sin(a)], axis=1)
    p2 = rng.uniform(-0.2, 0.2, (n, 2))
    q2 = p2 + 0.22 * np.stack([np.cos(b := rng.uniform(0, 2 * np.pi, n)), np.sin(b)], axis=1)
    # second half: link 2 parallel to link 1, shifted sideways to a gap of +-1e-6 m
    h = n // 2
    u = (q1[h:] - p1[h:]) / 0.22
    normal = np.stack([-u[:, 1], u[:, 0]], axis=1)
    shift = (LINK_WIDTH + rng.choice([-1e-6, 1e-6], n - h))[:, None] * normal
    p2[h:], q2[h:] = p1[h:] + shift, q1[h:] + shift
    ref = rectangles_overlap(p1, q1, p2, q2, LINK_WIDTH, LINK_OVERHANG)
    work = np.empty((2, 4, 2))
    fast = np.array(
        [
            _links_overlap(np.r_[p1[i], q1[i]], np.r_[p2[i], q2[i]], LINK_WIDTH, LINK_OVERHANG, work)
            for i in range(n)
        ]
    )
    assert np.array_equal(fast, ref)
    assert 0 < ref[:h].sum() < h and 0 < ref[h:].sum() < n - h


def test_3rrr_collisions_at_the_thesis_spacing_equal_the_reference() -> None:
    """Fig. 7.15 (3RRR with collisions, 200 x 200 nodes): on a 4 x 4 block at the thesis's
    grid spacing crossed by many barriers (N_s = 100), the compiled search (joint rates
    shared by a node's pairs, the second matching try resumed, samples that cannot reach a
    manifold not met yet skipped) gives the reference's N(g) and barrier points, vanishing
    and created ones."""
    ex = EXAMPLES["3rrr-collisions"]
    g = ex.grid
    step = (np.array(g.upper) - np.array(g.lower)) / (np.array(g.counts) - 1)
    lo = np.array(g.lower) + step * np.array((102, 150))
    block = TaskGrid(tuple(lo), tuple(lo + 3 * step), (4, 4))
    params = dataclasses.replace(ex.params, n_s=100)
    fast = find_barriers(ex.problem(), block, params)
    ref = find_barriers(ex.problem(), block, dataclasses.replace(params, reference=True))
    assert np.array_equal(fast.counts, ref.counts)
    assert fast.counts.max() >= 8
    inner = ref.interior
    assert len(inner.point) >= 10
    # both kinds: manifolds vanishing along +dt and created (forbidden direction -dt)
    assert (inner.direction[:, 0] > 0).any() and (inner.direction[:, 0] < 0).any()
    assert np.array_equal(fast.barriers.point, ref.barriers.point)
    assert np.array_equal(fast.barriers.direction, ref.barriers.direction)
    assert np.array_equal(fast.barriers.interior, ref.barriers.interior)
