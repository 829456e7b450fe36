"""The constrained 3RRR dynamics (thesis 7.3.3 design) and its numba kernels."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from kinematics import FieldError
from kinematics.dynamics import Gains, Reference, Simulation, ThreeRRRInertia, ThreeRRRModel
from kinematics.dynamics.control import wrap

R = robots.get("3rrr")
G = R.default_geometry.g
HOME = R.home(R.default_geometry)
MODE = int(np.flatnonzero(R.fk(R.default_geometry, HOME).real)[0])


def _model(**kw: float) -> ThreeRRRModel:
    return ThreeRRRModel(G, ThreeRRRInertia(**kw))


def test_the_kernels_match_the_numpy_reference() -> None:
    m = _model(g=9.81, b=0.02, b_passive=0.01)
    rng = np.random.default_rng(0)
    for _ in range(5):
        theta = HOME + rng.uniform(-0.05, 0.05, 3)
        s = m.assemble(tuple(theta), MODE, tuple(rng.uniform(-1, 1, 3)))
        tau = rng.uniform(-0.5, 0.5, 3).tolist()
        a_nb = np.array(m.accelerations(list(s.q), list(s.qd), tau))
        a_np = np.array(m.accelerations_numpy(list(s.q), list(s.qd), tau))
        assert np.allclose(a_nb, a_np, rtol=1e-10, atol=1e-10)
        q_off = np.array(s.q) + rng.normal(0, 1e-4, 9)
        v_off = np.array(s.qd) + rng.normal(0, 1e-2, 9)
        p_nb, p_np = (
            m.project(q_off.tolist(), v_off.tolist()),
            m.project_numpy(q_off.tolist(), v_off.tolist()),
        )
        assert np.allclose(p_nb[0], p_np[0], atol=1e-12) and np.allclose(p_nb[1], p_np[1], atol=1e-10)
        assert np.abs(m.constraints(p_nb[0])).max() < 1e-12
        assert np.allclose(m._jacobian(np.array(p_nb[0])) @ np.array(p_nb[1]), 0.0, atol=1e-10)


def test_det_j_agrees_with_the_kinematics() -> None:
    from kinematics import threerrr as K

    m = _model()
    s = m.assemble(tuple(HOME), MODE)
    q = np.array(s.q)
    assert m.det_j(list(q)) == pytest.approx(float(K.det_parallel(G, q[:3], q[6:9])), rel=1e-12)


def test_energy_is_conserved_through_singularities_with_the_motors_off() -> None:
    m = _model(g=9.81)
    s = m.assemble(tuple(HOME), MODE, (1.0, -0.5, 0.3))
    drifts = []
    for dt in (1e-3, 5e-4):
        sim = Simulation(m, Gains.uniform(3, 0, 0, 0, 1), "off", s.q, s.qd, dt=dt)
        tr = sim.run(round(1.0 / dt), every=1)
        assert len(tr.mode_changes) >= 2  # det J changed sign: crossed parallel singularities
        assert np.abs(m.constraints(sim.q)).max() < 1e-10
        drifts.append(tr.energy_drift)
    assert drifts[0] < 1e-4
    assert drifts[1] < drifts[0] / 8  # fourth order: halving dt divides the error by ~16


def test_computed_torque_inverts_the_dynamics() -> None:
    m = _model(g=9.81, b=0.02, b_passive=0.01)
    s = m.assemble(tuple(HOME), MODE, (0.4, -0.2, 0.1))
    tau = [0.3, -0.2, 0.1]
    a = m.accelerations(list(s.q), list(s.qd), tau)
    back = m.computed_torque(list(s.q), list(s.qd), a[:3], damping=0.0)
    assert np.allclose(back, tau, atol=1e-9)


@pytest.mark.parametrize(("law", "kp", "kd"), [("pid", 5.0, 0.5), ("computed_torque", 100.0, 20.0)])
def test_the_controllers_reach_a_step_reference(law: str, kp: float, kd: float) -> None:
    m = _model(b=0.01, b_passive=0.002)
    s = m.assemble(tuple(HOME), MODE)
    ref = tuple(HOME + np.array([0.3, -0.3, 0.2]))
    sim = Simulation(m, Gains.uniform(3, kp, 0, kd, 2), law, s.q, s.qd)  # type: ignore[arg-type]
    tr = sim.run(4000, [Reference(0.0, ref)], every=50)
    err = [wrap(v) for v in tr.theta[-1] - np.array(ref)]
    assert np.abs(err).max() < 1e-3
    assert len(tr.mode_changes) == 0


def test_bad_starts_name_the_field() -> None:
    m = _model()
    with pytest.raises(FieldError) as e:
        m.assemble(tuple(HOME), 6)
    assert e.value.field == "start.assembly_mode"
    complex_mode = int(np.flatnonzero(~R.fk(R.default_geometry, HOME).real)[0])
    with pytest.raises(FieldError) as e:
        m.assemble(tuple(HOME), complex_mode)
    assert e.value.field == "start.assembly_mode"
    with pytest.raises(FieldError) as e:
        ThreeRRRInertia(m_platform=0.0)
    assert e.value.field == "inertia.m_platform"
