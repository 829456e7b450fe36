"""The constrained Delta dynamics (lumped forearm masses)."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics import delta as K
from kinematics.dynamics import Gains, Law, Reference, Simulation
from kinematics.dynamics.control import wrap
from kinematics.dynamics.delta import DeltaInertia, DeltaModel, _solve3

R = robots.get("delta")
G = R.default_geometry.g
HOME = R.home(R.default_geometry)


def test_cramer_solves_a_3x3_system() -> None:
    a = np.random.default_rng(0).normal(size=(3, 3)) + 3 * np.eye(3)
    r = [1.0, -2.0, 0.5]
    assert np.allclose(_solve3(a.tolist(), r), np.linalg.solve(a, r))


def test_the_state_satisfies_the_kinematics() -> None:
    m = DeltaModel(G, DeltaInertia())
    s = m.assemble(tuple(HOME), 0, (0.5, -0.2, 0.1))
    q = np.array(s.q)
    assert np.abs(K.constraint_residuals(G, q[:3], q[3:])).max() < 1e-12
    assert m.det_j(list(q)) == pytest.approx(float(K.det_jpose(G, q[:3], q[3:])), rel=1e-12)
    jx, jq = K.jacobians(G, q[:3], q[3:])
    assert np.allclose(jx @ np.array(s.qd[3:]) + jq @ np.array(s.qd[:3]), 0.0, atol=1e-12)


def test_energy_is_conserved_through_singularities_with_the_motors_off() -> None:
    m = DeltaModel(G, DeltaInertia(g=9.81))
    s = m.assemble(tuple(HOME), 0, (3.0, -2.0, 1.0))
    drifts = []
    for dt in (1e-3, 5e-4):
        tr = Simulation(m, Gains.uniform(3, 0, 0, 0, 1), "off", s.q, s.qd, dt=dt).run(round(1.0 / dt))
        assert len(tr.mode_changes) >= 2  # crossed the parallel singularity (both modes visited)
        drifts.append(tr.energy_drift)
    assert drifts[0] < 1e-4 and drifts[1] < drifts[0] / 8


def test_computed_torque_inverts_the_dynamics() -> None:
    m = DeltaModel(G, DeltaInertia(g=9.81, b=0.02))
    s = m.assemble(tuple(HOME), 0, (0.5, -0.2, 0.1))
    tau = [0.3, -0.2, 0.1]
    a = m.accelerations(list(s.q), list(s.qd), tau)
    assert np.allclose(m.computed_torque(list(s.q), list(s.qd), a[:3], damping=0.0), tau, atol=1e-9)


@pytest.mark.parametrize(("law", "kp", "kd"), [("pid", 20.0, 1.0), ("computed_torque", 100.0, 20.0)])
def test_the_controllers_reach_a_step_reference(law: Law, kp: float, kd: float) -> None:
    m = DeltaModel(G, DeltaInertia(b=0.01))
    s = m.assemble(tuple(HOME), 0)
    ref = tuple(HOME + np.array([0.2, -0.1, 0.15]))
    tr = Simulation(m, Gains.uniform(3, kp, 0, kd, 5), law, s.q, s.qd).run(
        4000, [Reference(0.0, ref)], every=50
    )
    assert np.abs([wrap(v) for v in tr.theta[-1] - np.array(ref)]).max() < 1e-3
    assert len(tr.mode_changes) == 0


def test_bad_starts_name_the_field() -> None:
    m = DeltaModel(G, DeltaInertia())
    with pytest.raises(FieldError) as e:
        m.assemble(tuple(HOME), 2)
    assert e.value.field == "start.assembly_mode"
    with pytest.raises(FieldError) as e:
        DeltaInertia(m_arm=-1.0)
    assert e.value.field == "inertia.m_arm"
