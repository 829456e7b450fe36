"""The compiled cylinder test of 7.3.1 (GJK with separation / shrunk-intersection
certificates, :mod:`kinematics.barriers._collision_kernels`) against python-fcl: on random
cylinder pairs placed at contact and nudged by 1e-7 .. 5e-2, at Stewart samples of the 1D
and 2D examples, and on a small 2D-with-collisions grid against the previous all-fcl path."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import fcl
import numpy as np

from kinematics.barriers import TaskGrid, find_barriers, sample_manifolds
from kinematics.barriers._collision_kernels import (
    CONTACT_BAND,
    INTERSECTING,
    SEPARATED,
    UNDECIDED,
    cylinder_pair,
)
from kinematics.barriers.sampling import ManifoldSamples
from kinematics.barriers.stewart import StewartBarriers, collides_compiled
from kinematics.barriers.stewart2d import StewartBarriers2D
from kinematics.stewart_collision import _frame_z_to, checked_pairs, collides
from robots._barriers import EXAMPLES

OFFSETS = (0.0, 1e-7, -1e-7, 1e-6, -1e-6, 1e-5, -1e-5, 1e-3, -1e-3, 5e-2, -5e-2)


def _fcl(
    c1: np.ndarray, z1: np.ndarray, r1: float, h1: float, c2: np.ndarray, z2: np.ndarray, r2: float, h2: float
) -> bool:
    o1 = fcl.CollisionObject(fcl.Cylinder(r1, 2 * h1), fcl.Transform(_frame_z_to(z1), c1))
    o2 = fcl.CollisionObject(fcl.Cylinder(r2, 2 * h2), fcl.Transform(_frame_z_to(z2), c2))
    return fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


def test_cylinder_pair_agrees_with_fcl_near_contact() -> None:
    """Leg-leg, leg-disc and disc-disc pairs at fcl's contact distance (bisection along a
    random direction) plus an offset: never a decision fcl contradicts; undecided only for
    offsets within the band (and a few grazing 1e-3 cases), every 5e-2 case decided."""
    rng = np.random.default_rng(7)
    undecided: dict[float, int] = {}
    decided = {SEPARATED: 0, INTERSECTING: 0}
    for trial in range(165):
        shapes = []
        for leg in (True, trial % 3 != 2):
            if leg:
                shapes.append((rng.uniform(0.01, 0.05), rng.uniform(0.2, 0.6)))
            else:
                shapes.append((rng.uniform(0.3, 0.7), 0.0125))
        (r1, h1), (r2, h2) = shapes
        z1, z2, d = (v / np.linalg.norm(v) for v in rng.normal(size=(3, 3)))
        c1 = rng.uniform(-1, 1, 3)
        lo, hi = 0.0, 3.0
        for _ in range(36):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _fcl(c1, z1, r1, h1, c1 + mid * d, z2, r2, h2) else (lo, mid)
        off = OFFSETS[trial % len(OFFSETS)]
        c2 = c1 + (lo + off) * d
        res = cylinder_pair(_cyl(c1, z1, r1, h1), _cyl(c2, z2, r2, h2), CONTACT_BAND)
        if res == UNDECIDED:
            undecided[off] = undecided.get(off, 0) + 1
            continue
        decided[res] += 1
        assert (res == INTERSECTING) == _fcl(c1, z1, r1, h1, c2, z2, r2, h2), (trial, off)
    assert undecided.get(5e-2, 0) == undecided.get(-5e-2, 0) == 0
    assert sum(undecided.get(o, 0) for o in (1e-3, -1e-3)) <= 3
    assert decided[SEPARATED] >= 30 and decided[INTERSECTING] >= 30


def _cyl(c: np.ndarray, z: np.ndarray, r: float, h: float) -> np.ndarray:
    return np.concatenate([c, z, [r, h]])


def test_cylinder_pair_hand_built_cases() -> None:
    """Two legs crossing at right angles 1 mm into / apart from each other, a leg end 1 mm
    below / into a disc's flat face, two leg end caps within the band."""
    z, y, x, o = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0], np.zeros(3)
    leg = _cyl(o, z, 0.025, 0.3)
    assert cylinder_pair(leg, _cyl(0.049 * x, y, 0.025, 0.3), CONTACT_BAND) == INTERSECTING
    assert cylinder_pair(leg, _cyl(0.051 * x, y, 0.025, 0.3), CONTACT_BAND) == SEPARATED
    disc = (0.3 + 0.0125 + 0.001) * z
    assert cylinder_pair(leg, _cyl(disc, z, 0.4, 0.0125), CONTACT_BAND) == SEPARATED
    assert cylinder_pair(leg, _cyl(disc - 0.002 * z, z, 0.4, 0.0125), CONTACT_BAND) == INTERSECTING
    # a disc tilted by 0.1 rad whose underside dips about 1 mm below the rim of the leg's
    # top face (the face itself stays below the disc's centre), and 1 mm higher, clear of it
    tilt = np.array([np.sin(0.1), 0.0, np.cos(0.1)])
    for lift, expected in ((0.0, INTERSECTING), (0.002, SEPARATED)):
        dipped = _cyl(disc + 0.0057 * x + lift * z, tilt, 0.4, 0.0125)
        assert cylinder_pair(leg, dipped, CONTACT_BAND) == expected
        assert _fcl(o, z, 0.025, 0.3, dipped[:3], tilt, 0.4, 0.0125) == (expected == INTERSECTING)
    ends = _cyl(o, x, 0.025, 0.3)
    assert cylinder_pair(ends, _cyl((0.6 + 2e-6) * x, x, 0.025, 0.3), CONTACT_BAND) == UNDECIDED
    assert cylinder_pair(ends, _cyl((0.6 + 2e-4) * x, x, 0.025, 0.3), CONTACT_BAND) == SEPARATED
    assert cylinder_pair(ends, _cyl((0.6 - 2e-4) * x, x, 0.025, 0.3), CONTACT_BAND) == INTERSECTING


def _samples(
    name: str, n_s: int, at: tuple[tuple[float, float], ...]
) -> Iterator[tuple[StewartBarriers | StewartBarriers2D, np.ndarray, ManifoldSamples]]:
    ex = EXAMPLES[name]
    problem = ex.problem()
    assert isinstance(problem, StewartBarriers | StewartBarriers2D)
    free = dataclasses.replace(problem, collisions=False)
    g = ex.grid
    for f in at:
        t = np.array(g.lower) + np.array(f) * (np.array(g.upper) - np.array(g.lower))
        yield problem, t, sample_manifolds(free, t, n_s)


def test_compiled_collisions_equal_fcl_at_stewart_samples() -> None:
    """1D (7.3.1) and 2D (7.3.2) samples: the compiled test keeps exactly the samples the
    numpy bounds plus fcl keep, also with a band of 1 cm (many pairs left to fcl)."""
    kept = dropped = 0
    for name, n_s in (("stewart-1d-collisions", 120), ("stewart-2d-collisions", 24)):
        for problem, t, s in _samples(name, n_s, ((0.3, 0.4), (0.7, 0.6), (0.2, 0.8))):
            ref = problem.admissible_reference(s.theta, s.psi, t)
            assert np.array_equal(problem.admissible(s.theta, s.psi, t), ref)
            flat = problem.pose(t, s.psi[:, 0] if problem.r == 1 else s.psi)
            pairs = checked_pairs(problem.a, problem.b, problem.model)
            wide = collides_compiled(problem.a, problem.b, flat, problem.model, pairs, band=1e-2)
            assert np.array_equal(~wide, ref)
            assert np.array_equal(collides(problem.a, problem.b, flat, problem.model), ~ref)
            kept += int(ref.sum())
            dropped += int((~ref).sum())
    assert kept > 100 and dropped > 100


@dataclasses.dataclass(frozen=True)
class _AllFcl(StewartBarriers2D):
    """The 2D problem with the previous collision path (numpy bounds, fcl on every
    candidate pair)."""

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        return self.admissible_reference(theta, psi, t)


def test_stewart_2d_collision_grid_equals_the_all_fcl_version() -> None:
    ex = EXAMPLES["stewart-2d-collisions"]
    problem = ex.problem()
    assert isinstance(problem, StewartBarriers2D)
    old = _AllFcl(**{f.name: getattr(problem, f.name) for f in dataclasses.fields(problem)})
    g = ex.grid
    step = (np.array(g.upper) - np.array(g.lower)) / (np.array(g.counts) - 1)
    lo = np.array(g.lower) + np.array((0.1, 0.3)) * (np.array(g.upper) - np.array(g.lower))
    grid = TaskGrid(tuple(lo), tuple(lo + 20 * step), (4, 4))
    params = dataclasses.replace(ex.params, n_s=20)
    fast = find_barriers(problem, grid, params)
    ref = find_barriers(old, grid, params)
    free = find_barriers(dataclasses.replace(problem, collisions=False), grid, params)
    assert np.array_equal(fast.counts, ref.counts)
    # collisions remove manifolds here, and the grid has boundary and interior barriers
    assert (fast.counts < free.counts).any() and fast.counts.max() >= 1
    assert fast.barriers.interior.any() and (~fast.barriers.interior).any()
    assert np.array_equal(fast.barriers.point, ref.barriers.point)
    assert np.array_equal(fast.barriers.direction, ref.barriers.direction)
