"""POST /robots/{kind}/simulate: the dynamic simulation over REST (thesis 4.4.7)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from api_bodies import SIMULATE_5R, client
from fastapi import FastAPI

URL = "/api/v1/robots/5r/simulate"
F = {"theta1": 2.0, "theta2": math.pi + 2.0 - 2 * math.pi}


def _body(**over: Any) -> dict[str, Any]:
    body = {
        "start": {"joints": {"theta1": 0.0, "theta2": math.pi}, "assembly_mode": 0},
        "references": [{"t": 0.0, "joints": F}],
        "gains": {"kp": 20.0, "kd": 5.0},
        "inertia": {"b": 0.1, "b_passive": 0.02},
        "duration": 6.0,
        "samples": 600,
    }
    body.update(over)
    return body


def test_outside_reference_reflects_repeatedly_fig_4_14c() -> None:
    r = client().post(URL, json=_body())
    assert r.status_code == 200, r.text
    d = r.json()
    n = len(d["t"])
    assert n == 601 and d["steps"] == 6000
    for key in ("theta1", "theta2"):
        assert len(d["joints"][key]) == n and len(d["effort"][key]) == n
    assert len(d["pose"]["x"]) == n and len(d["det_j"]) == n
    mode = np.array(d["assembly_mode"])
    # reflections counted from the sampled labels agree with the per-step events
    label_changes = int(np.count_nonzero(np.diff(mode)))
    assert 6 <= label_changes <= len(d["mode_changes"])
    assert np.all(np.sign(np.array(d["det_j"])[mode == 0]) >= 0)
    assert abs(d["det_j"][-1]) < 1e-2
    assert max(abs(v) for v in d["effort"]["theta1"]) == pytest.approx(20.0)


def test_controller_off_reports_a_small_energy_drift() -> None:
    body = _body(law="off", inertia={"g": 9.81}, references=[], duration=3.0)
    body["start"]["velocities"] = {"theta1": 0.0, "theta2": 3.0}
    d = client().post(URL, json=body).json()
    assert d["mode_changes"] and d["energy_drift"] < 1e-6


def test_the_fuzz_seed_runs() -> None:
    r = client().post(URL, json=SIMULATE_5R)
    assert r.status_code == 200, r.text
    assert r.json()["t"][-1] == pytest.approx(0.4)


def test_the_3rrr_tracks_a_reference_and_rejects_a_complex_mode() -> None:
    import robots

    r3 = robots.get("3rrr")
    home = r3.home(r3.default_geometry)
    real = r3.fk(r3.default_geometry, home).real
    step = (0.3, -0.3, 0.2)
    ref = {n: float(v) + dv for n, v, dv in zip(r3.joint_names, home, step, strict=True)}
    start: dict[str, Any] = {"joints": r3.joints_dict(home), "assembly_mode": int(np.flatnonzero(real)[0])}
    body = {
        "start": start,
        "references": [{"t": 0.0, "joints": ref}],
        "gains": {"kp": 5.0, "kd": 1.0, "tau_max": 2.0},
        "inertia": {"b": 0.01, "b_passive": 0.002},
        "duration": 8.0,
        "samples": 100,
    }
    d = client().post("/api/v1/robots/3rrr/simulate", json=body).json()
    assert set(d["joints"]) == {"alpha1", "alpha2", "alpha3"} and set(d["pose"]) == {"x", "y", "phi"}
    assert max(abs(d["joints"][n][-1] - ref[n]) for n in ref) < 1e-3
    assert d["mode_changes"] == []
    start["assembly_mode"] = int(np.flatnonzero(~real)[0])
    r = client().post("/api/v1/robots/3rrr/simulate", json=body)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "start", "assembly_mode"]


@pytest.mark.parametrize(
    ("over", "loc"),
    [
        ({"law": "magic"}, ["body", "law"]),
        ({"duration": 1000.0}, ["body", "duration"]),
        ({"dt": 0.5}, ["body", "dt"]),
        ({"start": {"joints": F}}, ["body", "start", "joints"]),
        (
            {"start": {"joints": {"theta1": 0.0, "theta2": 3.1}, "assembly_mode": 2}},
            ["body", "start", "assembly_mode"],
        ),
        ({"inertia": {"m9": 1.0}}, ["body", "inertia", "m9"]),
        ({"inertia": {"m2": -1.0}}, ["body", "inertia", "m2"]),
        ({"gains": {"kp": {"theta1": 1.0}}}, ["body", "gains", "kp", "theta2"]),
        ({"gains": {"tau_max": 0.0}}, ["body", "gains", "tau_max"]),
        ({"references": [{"t": 1.0, "joints": F}]}, ["body", "references", "0", "t"]),
        (
            {"references": [{"t": 0.0, "joints": F}, {"t": 2.0, "joints": F}, {"t": 1.0, "joints": F}]},
            ["body", "references", "2", "t"],
        ),
        (
            {"references": [{"t": 0.0, "joints": {"theta1": 0.0}}]},
            ["body", "references", "0", "joints", "theta2"],
        ),
        ({"duration": 1e-320}, ["body", "duration"]),
    ],
    ids=[
        "law",
        "too-many-steps",
        "dt",
        "not-assemblable",
        "mode",
        "unknown-inertia",
        "negative-mass",
        "gain-missing-joint",
        "tau-max",
        "first-reference-late",
        "unsorted",
        "reference-missing-joint",
        "shorter-than-one-step",
    ],
)
def test_bad_input_is_a_422_naming_the_field(over: dict[str, Any], loc: list[str]) -> None:
    r = client().post(URL, json=_body(**over))
    assert r.status_code == 422, r.text
    got = r.json()["detail"][0]["loc"]
    assert [str(x) for x in got[: len(loc)]] == loc, got


def test_a_robot_without_a_model_is_a_404() -> None:
    r = client().post("/api/v1/robots/3rpr/simulate", json=_body())
    assert r.status_code == 404 and "5r" in r.json()["detail"]


def test_the_delta_swings_through_its_singularity_with_the_motors_off() -> None:
    import robots

    rd = robots.get("delta")
    home = rd.joints_dict(rd.home(rd.default_geometry))
    body = {
        "start": {
            "joints": home,
            "assembly_mode": 0,
            "velocities": {"theta1": 3.0, "theta2": -2.0, "theta3": 1.0},
        },
        "law": "off",
        "inertia": {"g": 9.81},
        "duration": 1.0,
        "dt": 0.0005,
    }
    d = client().post("/api/v1/robots/delta/simulate", json=body).json()
    assert set(d["pose"]) == {"x", "y", "z"}
    assert len(d["mode_changes"]) >= 2 and d["energy_drift"] < 1e-5
    assert sorted(set(d["assembly_mode"])) == [0, 1]


def test_a_long_run_is_a_job_whose_plan_runs_cancels_and_round_trips(tmp_path) -> None:
    from app.jobs.simulation import SimulationPlan

    c = client()
    assert isinstance(c.app, FastAPI)
    before = len(c.app.state.jobs.plans)
    r = c.post(URL, json=_body(duration=30.0, samples=300))
    assert r.status_code == 202, r.text
    assert r.json()["steps"] == 30000 and len(r.json()["job"]) == 12
    plan = c.app.state.jobs.plans[before]
    assert isinstance(plan, SimulationPlan) and plan.references[0].theta == pytest.approx(
        (F["theta1"], F["theta2"])
    )
    # what the worker does: run with progress reports, stopping when cancelled
    seen: list[float] = []
    out = plan.run(seen.append, lambda: len(seen) >= 3)
    assert out.stopped == "cancelled" and seen == sorted(seen) and len(seen) == 3
    assert plan.fraction(out) == pytest.approx(out.trajectory.steps / 30000) and plan.fraction(out) < 0.5
    summary = plan.result_json(out)
    assert summary["stopped"] == "cancelled" and len(summary["t"]) == len(out.trajectory.t)
    assert np.allclose(np.diff(summary["t"]), 0.1)  # uniform samples across the chunks
    # the result store spills and reloads it; the CSV export has one row per sample
    path = tmp_path / "run.npz"
    plan.codec.save(out, path)
    back = plan.codec.load(path)
    assert np.array_equal(back.trajectory.det_j, out.trajectory.det_j)
    assert back.trajectory.mode_changes == out.trajectory.mode_changes and back.stopped == "cancelled"
    data, media = plan.export(out, "csv", "all")
    lines = data.decode().splitlines()
    assert media == "text/csv" and lines[0].startswith("t,theta1,theta2,x,y,assembly_mode,det_j")
    assert len(lines) == len(out.trajectory.t) + 1


def test_the_chunked_run_equals_one_run() -> None:
    """Splitting a run in chunks (progress, cancellation) changes no sample."""
    import robots
    from kinematics.dynamics import Gains, Reference
    from robots import dynamics as D

    r5 = robots.get("5r")

    def sim():
        return D.start(
            r5,
            r5.default_geometry,
            D.inertia(r5, {"b": 0.1}),
            (0.0, math.pi),
            0,
            Gains.uniform(2, 20, 0, 5, 20),
            "pid",
        )

    refs = [Reference(0.0, (F["theta1"], F["theta2"]))]
    whole = sim().run(5000, refs, every=10)
    chunked = D.run(sim(), 5.0, refs, 500).trajectory
    assert np.allclose(chunked.t, whole.t) and np.array_equal(chunked.q, whole.q)
    assert chunked.mode_changes == whole.mode_changes
