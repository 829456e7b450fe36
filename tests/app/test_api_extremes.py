"""Regression tests for finite but extreme inputs: each once gave a 500 (or a 200 with the
wrong answer); now each is a 422 naming the field, or a correct 200."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import pytest
from api_bodies import _simulate
from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.api.errors import suspect_field
from app.settings import Settings

API = "/api/v1/robots"
I4 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
HYRECRO = {"l1A": 22, "r1A": 22, "l2A": 22, "r2A": 22, "l1B": 22, "r1B": 22, "l2B": 22, "r2B": 22}
HYRECRO |= {"thetaA": 0, "thetaB": 0}
STEWART_POSE = {"x": 1e308, "y": 0, "z": 1, "alpha": 0, "beta": 0, "gamma": 0}
BARRIER_GRID = {"grid": {"min": [0.15, -0.05], "max": [0.35, 0.15], "counts": [6, 5]}}


@pytest.fixture(scope="module")
def api() -> TestClient:
    return TestClient(create_app(Settings()), raise_server_exceptions=False)


@pytest.mark.parametrize(
    ("route", "body", "loc"),
    [
        ("2rpr-pr/fk", {"joints": {"l1": 1e9, "l2": 1.2}}, ["joints", "l1"]),
        ("2rpr-pr/fk", {"joints": {"l1": 1e308, "l2": 1.2}}, ["joints", "l1"]),
        ("2rpr-pr/fk", {"joints": {"l1": -1, "l2": 1.2}}, ["joints", "l1"]),
        ("2rpr-pr/fk", {"joints": {"l1": [1.0, -1.0], "l2": [1.2, 1.2]}}, ["joints", "l1"]),
        ("stewart/ik", {"pose": STEWART_POSE}, ["pose", "x"]),
        (
            "stewart/fk-track",
            {"joints": {f"rho{i}": 1.0 for i in range(1, 7)}, "previous": STEWART_POSE},
            ["previous", "x"],
        ),
        ("5r/ik", {"pose": {"x": 1e308, "y": 0}}, ["pose", "x"]),
        ("3rrr/planar-workspace", {"geometry": {"h": 1e308}}, ["geometry", "h"]),
        ("hyrecro/psik-workspace", {"geometry": {"h": 1e308}}, ["geometry", "h"]),
        (
            "3rpr/fk",
            {"geometry": {"c3": 1e308}, "joints": {"rho1": 1, "rho2": 1, "rho3": 1}},
            ["geometry", "c3"],
        ),
        ("3rpr/singularities", {"geometry": {"c3": 1e308}}, ["geometry", "c3"]),
        (
            "stewart/fk",
            {"geometry": {"a": [[1e308, 0, 0]] * 6}, "joints": {f"rho{i}": 1.0 for i in range(1, 7)}},
            ["geometry", "a"],
        ),
        ("hyrecro/singularities", {"geometry": {"rho0": 1e308}}, ["geometry", "rho0"]),
        ("hyrecro/singularities", {"geometry": {"p": 1e-320}}, ["geometry", "p"]),
        ("5r/fk", {"geometry": {"l1": 1e308}, "joints": {"theta1": 0, "theta2": 1}}, ["geometry", "l1"]),
        ("5r/task-plane", {"geometry": {"d": 1e308}}, ["geometry", "d"]),
        ("3rrr/cusps", {"geometry": {"h": 1e308}}, ["geometry", "h"]),
        ("3rrr/cusps", {"fixed": "alpha1", "value": -(10**30)}, ["value"]),
        ("3rpr/transition", {"geometry": {"d3": 1e308}}, ["geometry", "d3"]),
        (
            "delta/fk",
            {"geometry": {"la": 1e308}, "joints": {"theta1": 0, "theta2": 0, "theta3": 0}},
            ["geometry", "la"],
        ),
        ("delta/ik", {"geometry": {"lb": 1e308}, "pose": {"x": 0, "y": 0, "z": -1}}, ["geometry", "lb"]),
        ("hyrecro/ik", {"geometry": {"h": 1e308}, "pose": {"T": I4}}, ["geometry", "h"]),
        ("hyrecro/ik", {"geometry": {"drho": 1e-320}, "pose": {"T": I4}}, ["geometry", "drho"]),
        (
            "hyrecro/ik",
            {"pose": {"T": [[1, 0, 0, 1e300], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}},
            ["pose", "T"],
        ),
        ("hyrecro/psik", {"fixed_foot": "A", "mu": 90, "omega": 1.5, "y1": 20, "y2": 10**30}, ["y2"]),
        ("hyrecro/psik", {"fixed_foot": "A", "mu": 90, "omega": 1e300, "y1": 20, "y2": 20}, ["omega"]),
        ("hyrecro/psik", {"fixed_foot": "A", "mu": 90, "omega": 1.5, "y1": 20, "y2": 10**400}, ["y2"]),
        # ignored, so accepted with any value, before (probe of the barrier route)
        ("3rrr/barriers", {**BARRIER_GRID, "seed": 10**30}, ["seed"]),
        ("stewart/barriers", {**BARRIER_GRID, "n_a": 10**9}, ["n_a"]),
        ("hyrecro/barriers", {**BARRIER_GRID, "n_s": 10**9}, ["n_s"]),
        ("hyrecro/barriers", {**BARRIER_GRID, "r": 10**30}, ["r"]),
        ("hyrecro/barriers", {**BARRIER_GRID, "sigma_c": 1e308}, ["sigma_c"]),
        # found by the schema sweep of test_api_fuzz (a non-finite IK answer)
        (
            "3rrr/ik",
            {"geometry": {"a": [1e-320, 0.18, 0.18]}, "pose": {"x": 0.25, "y": 0.1, "phi": 0}},
            ["geometry", "a"],
        ),
    ],
)
def test_extreme_value_is_a_422_naming_the_field(api: TestClient, route: str, body: dict, loc: list) -> None:
    r = api.post(f"{API}/{route}", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][1:] == loc, r.json()


@pytest.mark.parametrize(("kind", "planner"), [("3rpr", "astar"), ("5r", "naive"), ("3rrr", "naive")])
def test_a_plan_refuses_a_bad_grid_whatever_its_outcome(api: TestClient, kind: str, planner: str) -> None:
    """grid = 10**9 was accepted (200) by a plan that stopped at its endpoints (the 3RPR's
    default design from its home joints) and by the naive planner (no lattice)."""
    r = robots.get(kind)
    home = r.home(r.default_geometry)
    body = {
        "start": {"joints": r.joints_dict(home)},
        "goal": {"joints": r.joints_dict(home + 0.05)},
        "planner": planner,
    }
    ok = api.post(f"{API}/{kind}/plan", json=body)
    assert ok.status_code == 200, ok.text
    for grid in (10**9, 7, "NaN", 10**30):
        bad = api.post(f"{API}/{kind}/plan", json={**body, "grid": grid})
        assert bad.status_code == 422, bad.text
        assert bad.json()["detail"][0]["loc"] == ["body", "grid"], bad.json()


def test_hyrecro_leg_outside_the_stroke_is_computed(api: TestClient) -> None:
    """l1A = 10 lies outside [19, 25]: the FK still answers (was a TypeError in the cubic)
    and flags the joints as outside the limits."""
    r = api.post(f"{API}/hyrecro/fk", json={"joints": {**HYRECRO, "l1A": 10}})
    assert r.status_code == 200, r.text
    assert r.json()["joints_within_limits"] is False
    ok = api.post(f"{API}/hyrecro/fk", json={"joints": HYRECRO}).json()
    assert ok["joints_within_limits"] is True
    # |l1A - r1A| = 12 > 2p = 8: module 1A cannot be assembled, every solution is complex
    sols = r.json()["solutions"]
    assert sols and not any(s["real"] for s in sols)


def test_joints_outside_the_limits_are_flagged_per_batch_row(api: TestClient) -> None:
    robot = robots.get("2rpr-pr")
    lo, hi = robot.joint_limits(robot.default_geometry)
    body = {"joints": {"l1": [float(lo[0]) * 0.5, float(lo[0] + hi[0]) / 2], "l2": [1.2, 1.2]}}
    r = api.post(f"{API}/2rpr-pr/fk", json=body)
    assert r.status_code == 200, r.text
    assert r.json()["joints_within_limits"] == [False, True]


def test_negative_leg_is_not_folded_onto_its_absolute_value(api: TestClient) -> None:
    neg = api.post(f"{API}/2rpr-pr/fk", json={"joints": {"l1": -1, "l2": 1.2}})
    pos = api.post(f"{API}/2rpr-pr/fk", json={"joints": {"l1": 1, "l2": 1.2}})
    assert neg.status_code == 422 and pos.status_code == 200
    assert neg.json()["detail"][0]["msg"] == "must be positive (a length)"


def test_keep_alive_survives_a_bad_request(api: TestClient) -> None:
    """A 422 leaves the connection usable: the next request on the same client succeeds."""
    for _ in range(3):
        assert api.post(f"{API}/2rpr-pr/fk", json={"joints": {"l1": 1e308, "l2": 1}}).status_code == 422
        assert api.post(f"{API}/2rpr-pr/fk", json={"joints": {"l1": 1.0, "l2": 1.2}}).status_code == 200


def test_numeric_failure_in_the_maths_is_a_logged_422(
    api: TestClient, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """The last resort: a failure that escapes the declared ranges is a 422 naming the most
    extreme number of the body, logged with its traceback as a bug."""
    robot = robots.get("2rpr-pr")

    for exc in (
        OverflowError("x"),
        np.linalg.LinAlgError("singular"),
        ZeroDivisionError(),
        FloatingPointError(),
    ):

        def boom(self: object, g: object, q: object, exc: Exception = exc) -> None:
            raise exc

        monkeypatch.setattr(type(robot), "fk", boom)
        with caplog.at_level(logging.ERROR, logger="parolab.api"):
            r = api.post(
                f"{API}/2rpr-pr/fk", json={"geometry": {"a2": 900.0}, "joints": {"l1": 1.0, "l2": 1.2}}
            )
        assert r.status_code == 422, r.text
        d = r.json()["detail"][0]
        assert d["loc"] == ["body", "geometry", "a2"] and d["type"] == "value_error.numeric"
        assert type(exc).__name__ in d["msg"]
        assert any(rec.exc_info and rec.exc_info[1] is exc for rec in caplog.records)


def test_non_finite_result_is_a_422(api: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    robot = robots.get("delta")
    real = type(robot).fk

    def nan_fk(self: robots.Robot[Any], g: Any, q: np.ndarray) -> robots.FKSolutions:
        sols = real(self, g, q)
        return type(sols)(pose=sols.pose * np.nan, real=sols.real, multiplicity=sols.multiplicity)

    monkeypatch.setattr(type(robot), "fk", nan_fk)
    r = api.post(f"{API}/delta/fk", json={"joints": {"theta1": 0.1, "theta2": 0.2, "theta3": 0.3}})
    assert r.status_code == 422, r.text
    assert "NaN" in r.json()["detail"][0]["msg"]


def test_suspect_field_is_the_number_farthest_from_one() -> None:
    assert suspect_field(b'{"geometry": {"a": 2, "b": 1e-300}, "joints": {"l1": [1, 1e5]}}') == (
        "geometry",
        "b",
    )
    assert suspect_field(b'{"joints": {"l1": [1, 1e9]}}') == ("joints", "l1")
    assert suspect_field(b"not json") == ()
    assert suspect_field(b'{"fixed": "A"}') == ()


@pytest.mark.parametrize("kind", sorted(robots.REGISTRY))
def test_declared_ranges_hold_the_joint_limits_of_every_preset(kind: str) -> None:
    """The declared ranges only refuse what no design of the robot would use."""
    robot = robots.get(kind)
    rlo, rhi = robot.joint_ranges()
    for g in robot.presets.values():
        lo, hi = robot.joint_limits(g)
        assert np.all(rlo <= lo) and np.all(hi <= rhi), (kind, lo, hi, rlo, rhi)
        robot.geometry(robots._base.geometry_to_dict(g))  # every preset passes its own checks


@pytest.mark.parametrize(
    ("kind", "name", "value"),
    [
        ("3rrr", "m_dist", 1e-320),
        ("3rrr", "m_dist", 1e308),
        ("3rrr", "m_dist", 123456789012345678901234567890),
        ("3rrr", "m_prox", 1e308),
        ("3rrr", "m_platform", 1e-320),
        ("3rrr", "g", 1e308),
        ("3rrr", "b", 123456789012345678901234567890),
        ("3rrr", "b_passive", 1e308),
        ("delta", "m_forearm", 1e308),
        ("delta", "m_platform", 123456789012345678901234567890),
        ("5r", "J1", 1e-320),
    ],
)
def test_an_extreme_inertial_value_is_a_422_naming_it(
    api: TestClient, kind: str, name: str, value: float
) -> None:
    """Found by the schema sweep: each escaped the checks as a LinAlgError, a division by
    zero or a math domain error inside the integration (answered by the last resort)."""
    body = _simulate(kind)
    assert body is not None
    body = {**body, "inertia": {**body["inertia"], name: value}}
    r = api.post(f"{API}/{kind}/simulate", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"][0]
    assert (detail["loc"], detail["type"]) == (["body", "inertia", name], "value_error"), detail


def test_inertial_values_inside_the_range_still_simulate(api: TestClient) -> None:
    body = _simulate("3rrr")
    assert body is not None
    heavy = {**body, "inertia": {**body["inertia"], "m_platform": 5.0, "m_dist": 0.02}}
    r = api.post(f"{API}/3rrr/simulate", json=heavy)
    assert r.status_code == 200, r.text
    assert len(r.json()["t"]) >= 2


def test_a_diverging_simulation_is_a_422_naming_the_gains(api: TestClient) -> None:
    """A heavy platform on light links (in range, but stiff): the explicit integration
    diverges into a singular constraint matrix; that is a 422 on ``gains``, not the last
    resort."""
    body = _simulate("3rrr")
    assert body is not None
    stiff = {**body, "inertia": {**body["inertia"], "m_platform": 50.0, "m_dist": 0.002}}
    r = api.post(f"{API}/3rrr/simulate", json=stiff)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == ["body", "gains"], r.text
