"""REST API of the four-bar, the 2UPS-U and the taylor-stability verb: listed, solution
counts with residuals, the configuration space, the thesis examples 3.6.2-3.6.4, 422 naming
the field."""

from __future__ import annotations

import numpy as np
import pytest

from kinematics import fourbar, upsu

API = "/api/v1/robots"
LIPS = {
    "parameters": {"c2": 1.4, "c3": 2, "d3": -1.5, "l1": 1.06, "l3": 1.1, "beta": 5.65, "rho3": 2.800304375},
    "point": {"theta3": 1.953791747, "phi": 1.571336043},
}


def test_new_kinds_listed(client):
    kinds = {x["kind"]: x for x in client.get(API).json()}
    assert [j["name"] for j in kinds["4bar"]["joints"]] == ["theta_in"]
    assert kinds["4bar"]["pose"] == ["theta1", "theta2", "theta3"]
    assert kinds["4bar"]["geometry_fields"]["input"]["unit"] == ""
    assert [j["name"] for j in kinds["2ups-u"]["joints"]] == ["d1", "d2"]
    assert set(kinds["2ups-u"]["presets"]) == {"aligned-3.6.4", "perturbed"}


@pytest.mark.parametrize("inp", [1, 2, 3])
def test_fourbar_fk_two_solutions_for_any_input(client, inp):
    geo = {"l0": 2.0, "l1": 0.6, "l2": 1.8, "l3": 1.4, "input": inp}
    for t in (-2.5, 0.3, 1.2):
        r = client.post(f"{API}/4bar/fk", json={"geometry": geo, "joints": {"theta_in": t}})
        assert r.status_code == 200, r.text
        sols = r.json()["solutions"]
        assert len(sols) == 2
        for s in sols:
            th = np.array([complex(s["pose"][k], s["imag"][k]) for k in ("theta1", "theta2", "theta3")])
            assert th[inp - 1] == pytest.approx(t)
            assert (
                np.abs(fourbar.loop_residual((2.0, 0.6, 1.8, 1.4), th)).max() < 1e-9 * np.cosh(th.imag).max()
            )


def test_fourbar_configuration_space_and_grashof(client):
    r = client.post(
        f"{API}/4bar/configuration-space", json={"geometry": {"l0": 2.0, "l1": 0.6, "l2": 1.8, "l3": 1.4}}
    )
    body = r.json()
    assert body["grashof"] == {
        "kind": "grashof",
        "type": "crank-rocker",
        "shortest": "crank",
        "margin": pytest.approx(0.6),
    }
    assert len(body["branches"]) == 2 and body["input_rotates"] is True and body["dead_points"] == []
    r = client.post(f"{API}/4bar/configuration-space", json={})
    assert r.json()["grashof"]["type"] == "triple-rocker" and len(r.json()["branches"]) == 1
    assert len(r.json()["dead_points"]) == 2
    bad = client.post(f"{API}/4bar/fk", json={"geometry": {"input": 4}, "joints": {"theta_in": 0.0}})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "geometry", "input"]


def test_2upsu_fk_eight_solutions_and_self_motion_422(client):
    r = client.post(f"{API}/2ups-u/fk", json={"geometry": {"a1y": 0.05}, "joints": {"d1": 1.0, "d2": 1.2}})
    sols = r.json()["solutions"]
    assert len(sols) == 8
    A = np.array([[0.8, 0.05, 0.0], [-0.3, 0.0, 0.0]])
    B = np.array([[0.5, 0.2, 1.0], [-0.4, 0.5, 1.0]])
    for s in sols:
        x = np.array([complex(s["pose"][k], s["imag"][k]) for k in ("alpha", "beta")])
        if np.abs(x.imag).max() < 20:
            assert np.abs(upsu.constraint_residuals((A, B), np.array([1.0, 1.2]), x)).max() < 1e-9
    d0 = upsu.inverse((A * [1, 0, 0], B), np.array([0.3, -np.pi / 2]))
    r = client.post(f"{API}/2ups-u/fk", json={"joints": {"d1": float(d0[0]), "d2": float(d0[1])}})
    assert r.status_code == 422 and "self-motion" in r.text


def test_taylor_lips_reproduces_3_73(client):
    r = client.post(
        f"{API}/3rpr/taylor-stability",
        json={**LIPS, "perturb": ["c2", "rho3"], "check": 5, "span": [1e-3, 1e-3]},
    )
    assert r.status_code == 200, r.text
    b = r.json()
    assert b["status"] == "isolated" and b["applies"]
    terms = {t["monomial"]: t["coefficient"] for t in b["omega"]["terms"]}
    assert terms["Δc2^2"] == pytest.approx(-2811.780, abs=5e-3)
    assert terms["Δc2 Δrho3"] == pytest.approx(-10847.38, abs=2e-2)
    assert terms["Δc2"] == pytest.approx(777.4378, abs=1e-3)
    assert terms["Δrho3^2"] == pytest.approx(-11406.38, abs=1e-2)
    assert terms["Δrho3"] == pytest.approx(1206.22, abs=1e-2)
    assert b["shape"]["name"] == "bicuspid"
    assert b["check"]["total"] >= 20 and b["check"]["agree"] == b["check"]["total"]
    assert b["directions"]["kind"] == "half-plane"


def test_taylor_isolated_quadruple_and_perturbation(client):
    body = {
        "parameters": {"c2": 1.5, "c3": 0.5, "d3": 0.0, "l1": 0.5, "l3": 0.5, "beta": np.pi, "rho3": 1.0},
        "point": {"theta3": np.pi, "phi": 0.0},
        "perturb": ["d3", "beta"],
        "perturbation": [0.01, -0.01],
    }
    b = client.post(f"{API}/3rpr/taylor-stability", json=body).json()
    assert b["directions"]["kind"] == "always-real" and b["shape"]["name"] == "deltoid"
    assert np.allclose(b["omega"]["quadratic"], [[-13.5, 2.8125], [2.8125, -1.125]], atol=1e-6)
    p = b["perturbation"]
    assert p["omega"] < 0 and p["exact_loop"] is True and p["cusps"] == 3
    x = np.array(p["exact"]["input"])
    assert np.abs(x.mean(axis=0) - [1.0, 1.5]).max() < 2e-3  # the deltoid of fig. 3.34b


def test_taylor_2upsu_exception_and_2rprpr_lambda_pi(client):
    b = client.post(
        f"{API}/2ups-u/taylor-stability",
        json={"point": {"alpha": 0.4, "beta": -np.pi / 2}, "perturb": ["a1y", "a1z"]},
    ).json()
    assert b["status"] == "not-critical" and not b["applies"] and "3.6.4" in b["reason"]
    assert "sign_map" not in b
    b = client.post(
        f"{API}/2rpr-pr/taylor-stability",
        json={"point": {"phi": np.pi, "y": 0}, "perturb": ["alpha", "beta"]},
    ).json()
    assert (
        b["status"] == "isolated"
        and b["directions"]["kind"] == "always-real"
        and b["shape"]["name"] == "deltoid"
    )
    assert b["input_point"] == pytest.approx({"l1": 0.9, "l2": 1.2})  # lambda_pi = (|a1 + b1|, |a2 - b2|)


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"perturb": ["rho3"]}, "point"),
        ({**LIPS, "perturb": ["x9"]}, "perturb.0"),
        ({**LIPS, "perturb": ["c2", "c2"]}, "perturb"),
        ({**LIPS, "perturb": ["c2"], "span": [0.0]}, "span.0"),
        ({**LIPS, "perturb": ["c2"], "samples": 1000}, "samples"),
        ({**LIPS, "perturb": ["c2"], "parameters": {"q": 1}}, "parameters.q"),
        ({**LIPS, "perturb": ["c2"], "zz": 1}, "zz"),
    ],
)
def test_taylor_bad_input_is_422_naming_the_field(client, body, field):
    r = client.post(f"{API}/3rpr/taylor-stability", json=body)
    assert r.status_code == 422, r.text
    loc = [str(part) for part in r.json()["detail"][0]["loc"]]
    assert loc == ["body", *field.split(".")] or field in r.text
