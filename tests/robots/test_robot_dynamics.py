"""Singular transitions under PID control on the 3RRR and the Delta (thesis 4.4.7, the
situation of fig. 4.14b-c on the 5R): a step reference outside the joint-space region where
the robot can be assembled cannot be reached; the robot is driven into the boundary of that
region (a parallel singularity), reflects there and changes assembly mode (the sign of det J),
again and again, and ends up resting on the singularity. A reference inside the region is
reached without any mode change."""

import numpy as np
import pytest

import robots
from kinematics.dynamics import Gains
from robots import dynamics as D

#: (kind, inertia overrides, step reference outside the assemblable region)
CASES = [
    ("3rrr", {"b": 0.01, "b_passive": 0.002}, [1.77776287, -2.39077509, 1.07944206]),
    ("delta", {"b": 0.01}, [-2.603, -1.654, 0.5]),
]


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(a)))


@pytest.mark.parametrize(("kind", "inertia", "outside"), CASES, ids=[c[0] for c in CASES])
def test_an_outside_reference_reflects_at_the_singularity(kind, inertia, outside):
    r = robots.get(kind)
    g = r.default_geometry
    q0 = r.home(g)
    outside = np.array(outside)
    assert not r.fk(g, outside).real.any()  # the premise: no real FK at the reference
    mode = int(np.flatnonzero(r.fk(g, q0).real)[0])
    sim = D.start(r, g, D.inertia(r, inertia), q0, mode, Gains.uniform(3, 20.0, 0.0, 5.0, 5.0), "pid")
    det0 = sim.run(1).det_j[0]
    sim.set_reference(outside)
    tr = sim.run(3000, every=10)
    # repeated reflections: the mode label flips, det J takes both signs
    assert len(tr.mode_changes) >= 3
    assert set(np.unique(tr.mode)) == {0, 1}
    assert tr.det_j.min() < 0 < tr.det_j.max()
    # the reference is never reached (it is not a configuration of the robot) ...
    assert np.abs(_wrap(tr.theta - outside)).max(axis=-1).min() > 0.02
    # ... and the robot comes to rest on the singularity (fig. 4.14c)
    assert abs(tr.det_j[-1]) < 0.2 * abs(det0)
    assert np.abs(np.diff(tr.theta[-20:], axis=0)).max() < 5e-3


@pytest.mark.parametrize(("kind", "inertia", "outside"), CASES, ids=[c[0] for c in CASES])
def test_an_inside_reference_is_reached_in_the_same_mode(kind, inertia, outside):
    r = robots.get(kind)
    g = r.default_geometry
    q0 = r.home(g)
    mode = int(np.flatnonzero(r.fk(g, q0).real)[0])
    inside = q0 + 0.1 * (np.array(outside) - q0) / np.linalg.norm(np.array(outside) - q0)
    sim = D.start(r, g, D.inertia(r, inertia), q0, mode, Gains.uniform(3, 20.0, 0.0, 5.0, 5.0), "pid")
    sim.set_reference(inside)
    tr = sim.run(3000, every=10)
    assert len(tr.mode_changes) == 0 and len(set(np.unique(tr.mode))) == 1
    assert np.abs(_wrap(tr.theta[-1] - inside)).max() < 2e-3
