"""The complete Stewart FK of an IK joint vector contains the pose it came from, on the lab's
own (special) designs: the double-ring default, whose zero-orientation poses are singular
(double assembly modes), and the presets."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import stewart as K
from robots.stewart import Stewart, StewartGeometry

_robot = robots.get("stewart")
assert isinstance(_robot, Stewart)
ROBOT: Stewart = _robot
#: Regular poses are found to this (max over x, y, z and the three angles).
REGULAR_TOL = 1e-8
#: At a double assembly mode a joint perturbation eps moves the solutions by ~sqrt(eps), so
#: an IK vector (rounded to ~1e-16) pins its pose only to ~1e-8 (measured up to 9e-8).
SINGULAR_TOL = 100 * np.sqrt(np.finfo(float).eps)
#: |det_jpose| below this: the pose is on a singularity (double mode).
SINGULAR_DET = 1e-12


def valid_poses(g: StewartGeometry, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` poses near the home pose with every leg within its limits: a quarter of them
    with zero orientation, a quarter turned about z only, the rest turned at random."""
    home = ROBOT.home_pose(g)
    out: list[np.ndarray] = []
    while len(out) < n:
        x = home.copy()
        x[:3] += rng.uniform(-0.08, 0.08, 3)
        kind = len(out) % 4
        if kind < 2:
            x[3:] = rng.uniform(-0.25, 0.25, 3)
        elif kind == 2:
            x[3:] = 0.0
        else:
            x[3:5], x[5] = 0.0, rng.uniform(-0.3, 0.3)
        q = K.inverse(g.A, g.B, x)
        if np.all((q >= g.rho_min) & (q <= g.rho_max)):
            out.append(x)
    return np.array(out)


def source_distance(g: StewartGeometry, x: np.ndarray) -> tuple[float, K.StewartForward]:
    """Distance from pose ``x`` to the nearest real FK solution of its IK joint vector."""
    q = np.real(ROBOT.ik(g, x).joints[0])
    f = K.forward(g.A, g.B, q)
    P = f.pose[f.real].real
    if len(P) == 0:
        return np.inf, f
    return float(np.min(np.max(np.abs(K.wrap_angles(P - x)), axis=-1))), f


def test_the_singular_default_pose_is_a_real_solution_of_its_own_joints() -> None:
    g = StewartGeometry()
    x = np.array([0.01, -0.02, 0.6, 0.0, 0.0, 0.0])
    assert abs(K.det_jpose(g.A, g.B, x)) < SINGULAR_DET  # a double mode: paths stall there
    d, f = source_distance(g, x)
    assert d <= SINGULAR_TOL  # a double mode: 1.4e-9 here, 8.6e-8 on the CI machine's rounding
    # Every path accounted for; the double modes (x and its mirror image) have 2 paths each.
    assert f.success.sum() == K.GENERIC_COUNT
    assert f.real.sum() == 4
    assert np.all(f.multiplicity[f.real] == 2)
    assert f.residual[f.real].max() <= 1e-12


@pytest.mark.parametrize("preset", list(ROBOT.presets))
def test_every_ik_pose_is_among_the_real_fk_solutions_on_the_presets(preset: str) -> None:
    g = ROBOT.presets[preset]
    X = valid_poses(g, np.random.default_rng(7), 16)
    misses = []
    for x in X:
        d, f = source_distance(g, x)
        singular = abs(K.det_jpose(g.A, g.B, x)) < SINGULAR_DET
        if d > (SINGULAR_TOL if singular else REGULAR_TOL):
            misses.append((x.round(3).tolist(), d, int(f.real.sum()), int(f.success.sum())))
        # The real modes of the planar designs come in mirror pairs (with multiplicity).
        assert f.real.sum() % 2 == 0
    assert misses == []
