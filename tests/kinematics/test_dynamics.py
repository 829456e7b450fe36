"""The constrained 5R dynamics and its control (thesis 4.4.7, fig. 4.14)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kinematics import FieldError
from kinematics import fivebar as K
from kinematics.dynamics import (
    FiveBarInertia,
    FiveBarModel,
    Gains,
    Reference,
    Simulation,
    Trajectory,
    count_reflections,
)
from kinematics.dynamics.control import wrap

G5 = (1.0, 1.0, 1.0, 1.0, 1.0)
START = (0.0, math.pi)  # fig. 4.14a, P below the base (mode 0)
DT = 1e-3


def _on_line(a: float) -> tuple[float, float]:
    """The joint point (a, pi + a): the line from START across the locus, which it meets
    at cos a = 1/4 (|B1 B2| = l2 + l3 = 2)."""
    return (a, wrap(math.pi + a))


F = _on_line(2.0)  # outside the region enclosed by the singularity locus (fig. 4.14b)
G_IN = _on_line(0.9)  # inside, far from the locus
G_NEAR = _on_line(1.2)  # inside, close to the locus (fig. 4.14d)


def _b1b2(theta: np.ndarray) -> np.ndarray:
    b1, b2 = K.elbows(G5, np.asarray(theta))
    return np.hypot(*(b2 - b1).T)


def _run(
    refs: list[Reference],
    kp: float,
    kd: float,
    seconds: float,
    law: str = "pid",
    inertia: FiveBarInertia | None = None,
) -> Trajectory:
    model = FiveBarModel(G5, inertia or FiveBarInertia(b=0.1, b_passive=0.02))
    s = model.assemble(START, 0)
    sim = Simulation(model, Gains.uniform(2, kp, 0.0, kd, 20.0), law, s.q, s.qd, dt=DT)  # type: ignore[arg-type]
    return sim.run(round(seconds / DT), refs, every=5)


def test_the_design_points_lie_where_the_test_assumes() -> None:
    d = _b1b2(np.array([START, F, G_IN, G_NEAR]))
    assert d[0] == pytest.approx(1.0)
    assert d[1] > 2.0 > d[3] > d[2]


def test_energy_is_conserved_through_singularities_with_the_controller_off() -> None:
    """No torque, no friction, gravity on: the robot swings through parallel singularities
    (det J changes sign) and T + V stays constant; the closure stays satisfied."""
    model = FiveBarModel(G5, FiveBarInertia(g=9.81, mP=0.5))
    s = model.assemble(START, 0, (2.0, -1.0))
    sim = Simulation(model, Gains.uniform(2, 0, 0, 0, 1), "off", s.q, s.qd, dt=DT)
    tr = sim.run(5000, every=10)
    assert count_reflections(tr) >= 2
    assert tr.energy_drift < 1e-6
    assert max(abs(r) for r in model.constraints(sim.q)) < 1e-10
    # a larger step drifts more: the check measures the integrator, not a constant
    sim2 = Simulation(model, Gains.uniform(2, 0, 0, 0, 1), "off", s.q, s.qd, dt=8e-3)
    assert sim2.run(625, every=1).energy_drift > 10 * tr.energy_drift


def test_friction_only_dissipates() -> None:
    model = FiveBarModel(G5, FiveBarInertia(g=9.81, b=0.2, b_passive=0.05))
    s = model.assemble(START, 1, (1.0, 1.5))
    tr = Simulation(model, Gains.uniform(2, 0, 0, 0, 1), "off", s.q, s.qd).run(3000, every=1)
    assert np.all(np.diff(tr.energy) <= 1e-9)
    assert tr.energy[-1] < tr.energy[0] - 1.0


def test_momentum_is_carried_through_the_singularity() -> None:
    """Unforced motion towards the locus: det J passes through zero with a non-zero rate
    (the passive links keep their momentum) and the robot leaves in the other mode, while
    the actuated joints reflect (their distance to the locus turns back)."""
    model = FiveBarModel(G5, FiveBarInertia())
    s = model.assemble(START, 0, (0.0, 3.0))  # reaches the locus |B1 B2| = 2 at t = 1.31 s
    sim = Simulation(model, Gains.uniform(2, 0, 0, 0, 1), "off", s.q, s.qd)
    tr = sim.run(2000, every=1)
    first = tr.mode_changes[0]
    k = int(round(first.t / DT))
    assert (first.before, first.after) == (0, 1)
    rate = (tr.det_j[k + 1] - tr.det_j[k - 1]) / (2 * DT)
    assert rate < -0.5  # a crossing, not a tangency
    d = _b1b2(tr.theta)
    assert d[k] == pytest.approx(2.0, abs=1e-3)
    assert d[k + 50] < d[k] and d[k - 50] < d[k]  # the joint trajectory reflects
    assert np.all(d <= 2.0 + 1e-9)  # never enters the forbidden region


def test_reduced_model_inverts_the_dynamics() -> None:
    """Computed torque's model: M_r theta'' + n_r gives back the applied torque."""
    model = FiveBarModel(G5, FiveBarInertia(g=9.81, mP=0.3, b=0.1, b_passive=0.05))
    s = model.assemble((0.3, 2.5), 0, (0.7, -0.4))
    tau = [1.3, -0.7]
    a = model.accelerations(list(s.q), list(s.qd), tau)
    (m11, m12, m22), nr = model.reduced(list(s.q), list(s.qd), damping=0.0)
    assert m11 * a[0] + m12 * a[1] + nr[0] == pytest.approx(tau[0], abs=1e-9)
    assert m12 * a[0] + m22 * a[1] + nr[1] == pytest.approx(tau[1], abs=1e-9)


def test_fig_4_14c_an_outside_reference_gives_repeated_reflections_settling_on_the_locus() -> None:
    tr = _run([Reference(0.0, F)], kp=20, kd=5, seconds=10)
    changes = tr.mode_changes
    assert len(changes) >= 6
    # the reflections shrink: the largest |det J| between successive changes decreases
    idx = [int(round(c.t / (5 * DT))) for c in changes]
    amps = [np.max(np.abs(tr.det_j[i:j])) for i, j in zip(idx[:-1], idx[1:], strict=True)]
    assert all(b < a for a, b in zip(amps[:5], amps[1:6], strict=True))
    # and the robot ends on the singularity, still pushed towards F
    assert abs(tr.det_j[-1]) < 1e-3
    assert _b1b2(tr.theta[-1:])[0] == pytest.approx(2.0, abs=1e-4)
    assert np.all(np.abs(tr.tau[-1]) > 0.5)


def test_fig_4_14b_one_reflection_then_back_to_start_in_the_other_mode() -> None:
    """Reference F until the first reflection, then G inside, then the start joints: the
    robot is back at (0, pi) in the other assembly mode (P above the base: region R)."""
    first = _run([Reference(0.0, F)], kp=20, kd=5, seconds=2).mode_changes[0].t
    refs = [Reference(0.0, F), Reference(first + 0.02, G_IN), Reference(3.0, START)]
    tr = _run(refs, kp=20, kd=5, seconds=8)
    assert count_reflections(tr) == 1
    assert tr.mode[0] == 0 and tr.mode[-1] == 1
    assert np.abs([wrap(v) for v in tr.theta[-1] - np.array(START)]).max() < 1e-3
    assert tr.pose[0, 1] < 0 < tr.pose[-1, 1]
    assert tr.pose[-1] == pytest.approx([0.5, math.sqrt(3) / 2], abs=1e-3)


def test_fig_4_14d_a_high_p_to_d_ratio_overshoots_into_a_reflection() -> None:
    """An inside reference near the locus: kp/kd = 10 overshoots, reflects once and settles
    at the reference in the other mode; kp/kd = 2 does not reach the locus."""
    high = _run([Reference(0.0, G_NEAR)], kp=50, kd=5, seconds=6)
    low = _run([Reference(0.0, G_NEAR)], kp=20, kd=10, seconds=6)
    for tr in (high, low):
        assert np.abs([wrap(v) for v in tr.theta[-1] - np.array(G_NEAR)]).max() < 2e-3
    assert count_reflections(high) == 1 and high.mode[-1] == 1
    assert count_reflections(low) == 0 and low.mode[-1] == 0
    assert np.min(np.abs(low.det_j)) > 0.05


def test_computed_torque_reaches_the_near_reference_without_reflection() -> None:
    tr = _run([Reference(0.0, G_NEAR)], kp=100, kd=20, seconds=4, law="computed_torque")
    assert count_reflections(tr) == 0
    assert np.abs([wrap(v) for v in tr.theta[-1] - np.array(G_NEAR)]).max() < 1e-6


def test_saturation_bounds_the_effort() -> None:
    tr = _run([Reference(0.0, F)], kp=200, kd=5, seconds=1)
    assert np.abs(tr.tau).max() == pytest.approx(20.0)
    assert tr.saturated > 0.1


def test_integral_action_removes_the_gravity_offset() -> None:
    """Under gravity a PD leaves a steady error; the integral removes it."""
    inertia = FiveBarInertia(g=9.81, b=0.5, b_passive=0.05)
    model = FiveBarModel(G5, inertia)
    s = model.assemble(START, 0)
    errs = []
    for ki in (0.0, 40.0):
        sim = Simulation(model, Gains.uniform(2, 60, ki, 15, 50), "pid", s.q, s.qd)
        tr = sim.run(12000, [Reference(0.0, G_IN)], every=100)
        errs.append(np.abs([wrap(v) for v in tr.theta[-1] - np.array(G_IN)]).max())
    assert errs[0] > 0.02 and errs[1] < 1e-3


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: FiveBarInertia(m2=0.0), "inertia.m2"),
        (lambda: FiveBarInertia(g=-1.0), "inertia.g"),
        (lambda: FiveBarInertia(J3=-0.1), "inertia.J3"),
        (lambda: Gains((1.0, 1.0), (0.0,), (0.0, 0.0), (1.0, 1.0)), "gains.ki"),
        (lambda: Gains.uniform(2, 1.0, 0.0, 0.0, 0.0), "gains.tau_max"),
        (lambda: FiveBarModel(G5, FiveBarInertia()).assemble(F, 0), "start.joints"),
        (
            lambda: Simulation(
                FiveBarModel(G5, FiveBarInertia()),
                Gains.uniform(2, 1, 0, 0, 1),
                "pid",
                [0.0] * 4,
                [0.0] * 4,
                dt=0.5,
            ),
            "dt",
        ),
    ],
    ids=[
        "zero-mass",
        "negative-gravity",
        "negative-inertia",
        "ragged-gains",
        "zero-tau-max",
        "not-assemblable",
        "dt",
    ],
)
def test_bad_input_names_the_field(make: object, field: str) -> None:
    with pytest.raises(FieldError) as e:
        make()  # type: ignore[operator]
    assert e.value.field == field
