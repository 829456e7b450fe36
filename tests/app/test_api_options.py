"""The options of every robot verb are one pydantic model per (kind, verb): documented in
OpenAPI, and a bad option is a 422 naming the field."""

from __future__ import annotations

import inspect
from typing import Any

import pytest
from api_bodies import client

import robots
from app.api import options

API = "/api/v1/robots"
I4 = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def test_every_verb_of_every_robot_has_an_options_model() -> None:
    verbs = {(kind, verb) for kind, r in robots.REGISTRY.items() for verb in r.extra_verbs()}
    assert set(options.VERBS) == verbs
    assert set(options.SINGULARITIES) == set(robots.REGISTRY)
    with_ik_options = {
        kind
        for kind, r in robots.REGISTRY.items()
        if any(p.kind is inspect.Parameter.KEYWORD_ONLY for p in inspect.signature(r.ik).parameters.values())
    }
    assert set(options.IK) == with_ik_options


def _schema(path: str) -> dict[str, Any]:
    spec = client().get("/openapi.json").json()
    body = spec["paths"][path]["post"]["requestBody"]["content"]["application/json"]["schema"]
    ref = body.get("$ref") or next(s["$ref"] for s in body["anyOf"] if "$ref" in s)
    return spec["components"]["schemas"][ref.rsplit("/", 1)[1]]


def test_openapi_documents_each_verb_body() -> None:
    cusps = _schema(f"{API}/3rpr/cusps")
    assert cusps["additionalProperties"] is False
    assert cusps["properties"]["fixed"]["enum"] == ["rho1", "rho2", "rho3"]
    assert (cusps["properties"]["samples"]["minimum"], cusps["properties"]["samples"]["maximum"]) == (48, 361)
    psik = _schema(f"{API}/hyrecro/psik")
    assert set(psik["required"]) == {"fixed_foot", "mu", "omega", "y1", "y2"}
    ik = _schema(f"{API}/hyrecro/ik")
    assert {"decision", "branch", "reference"} <= set(ik["properties"]) and ik["required"] == ["pose"]
    stewart = _schema(f"{API}/stewart/singularities")
    assert stewart["properties"]["slice"]["enum"] == ["pose", "joints"]
    # the catch-all routes are not in the schema: every verb has its own
    spec = client().get("/openapi.json").json()
    assert f"{API}/{{kind}}/{{verb}}" not in spec["paths"]
    assert f"{API}/{{kind}}/singularities" not in spec["paths"]


@pytest.mark.parametrize(
    ("path", "body", "loc"),
    [
        ("5r/task-plane", {"samples": 10}, ["body", "samples"]),
        ("5r/task-plane", {"samples": "41"}, ["body", "samples"]),
        ("5r/task-plane", {"samples": True}, ["body", "samples"]),
        ("5r/task-plane", {"samples": 41.0}, ["body", "samples"]),
        ("5r/task-plane", {"zz": 1}, ["body", "zz"]),
        ("4bar/configuration-space", {"samples": 10**30}, ["body", "samples"]),
        ("3rpr/cusps", {"fixed": "rho4"}, ["body", "fixed"]),
        ("3rrr/planar-workspace", {"phi": 1e308}, ["body", "phi"]),
        ("hyrecro/psik", {"fixed_foot": "A", "mu": 90, "omega": 1.5, "y1": 20}, ["body", "y2"]),
        ("hyrecro/feasible-region", {"pose": {}, "collisions": "yes"}, ["body", "collisions"]),
        ("3rpr/taylor-stability", {"point": {}, "perturb": ["c2"], "span": [0.0]}, ["body", "span", 0]),
        ("delta/singularities", {"slice": "plane"}, ["body", "slice"]),
        ("2rpr-pr/singularities", {"samples": 5}, ["body", "samples"]),
        ("4bar/singularities", {"samples": 5}, ["body", "samples"]),
        (
            "hyrecro/ik",
            {"pose": {"T": I4}, "branch": {"sigma1": 2, "sigma2": 1}},
            ["body", "branch", "sigma1"],
        ),
        ("hyrecro/ik", {"pose": {"T": I4}, "decision": {"yB": "high"}}, ["body", "decision", "yB"]),
        ("hyrecro/ik", {"pose": {"T": I4}, "zz": 1}, ["body", "zz"]),
    ],
)
def test_a_bad_option_is_422_naming_it(path: str, body: dict[str, Any], loc: list[Any]) -> None:
    r = client().post(f"{API}/{path}", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc, r.json()


def test_the_model_defaults_are_the_robot_defaults() -> None:
    """An empty body and the model's defaults written out give the same answer."""
    for path, model in (("5r/task-plane", options.FiveBarTaskPlane), ("3rrr/cusps", options.ThreeRRRSlice)):
        empty = client().post(f"{API}/{path}", json={})
        written = client().post(f"{API}/{path}", json=options.option_values(model.model_validate({})))
        assert empty.status_code == 200, empty.text
        assert empty.json() == written.json()


def test_an_unknown_verb_or_kind_is_404() -> None:
    assert client().post(f"{API}/5r/zz-verb", json={}).status_code == 404
    assert client().post(f"{API}/zz-robot/singularities", json={}).status_code == 404
