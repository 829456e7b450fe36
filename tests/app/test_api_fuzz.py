"""Property-based fuzzing of every REST route: a valid body of every robot kind and verb,
mutated by hypothesis (extreme and non-finite numbers, huge integers, wrong types, missing
and unknown fields), must never get a server error, and every 4xx names a field (``loc``).

The job routes run with :class:`PlanOnlyJobs` (requests are validated and planned, no
cluster is started), so the whole request checking of a workspace is fuzzed too.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from api_bodies import client, route_bodies
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROUTES = route_bodies()

#: numbers that broke the maths once: over/underflow, subnormals, 30-digit integers
EXTREMES: list[Any] = [
    0,
    -0.0,
    -1,
    -1e-3,
    5e-324,
    1e-320,
    1e-12,
    1e-9,
    0.5,
    1.0,
    3,
    1e3,
    1e4,
    1e5,
    1e9,
    1e30,
    1e308,
    -1e308,
    10**30,
    -(10**30),
    2**63,
    10**400,
    math.nan,
    math.inf,
    -math.inf,
]
WRONG_TYPES: list[Any] = ["1", "", None, True, [], {}, [1.0, 2.0], {"x": 1}, [[1.0]]]

values = st.one_of(
    st.sampled_from(EXTREMES),
    st.sampled_from(WRONG_TYPES),
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(min_value=-(10**40), max_value=10**40),
)


def _paths(obj: Any, path: tuple = ()) -> list[tuple]:
    """Every path into a JSON value (the value itself included)."""
    out = [path]
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, (*path, i))
    return out


#: factors that move a valid number towards the edges of its declared range
FACTORS = [-1.0, 1e-9, 1e-6, 1e-3, 0.1, 0.5, 0.99, 1.01, 2.0, 10.0, 1e3, 1e4, 1e5]


def _mutate(body: Any, path: tuple, action: str, value: Any) -> Any:
    """A copy of ``body`` with ``path`` replaced by ``value`` (``set``), multiplied by a
    factor (``scale``: a number keeps its type, so it reaches the maths), removed (``drop``)
    or given an unknown sibling (``add``)."""
    if not path:
        return value if action == "set" else body
    body = json.loads(json.dumps(body))
    parent = body
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    old = parent[last]
    if action == "scale" and isinstance(old, int | float) and not isinstance(old, bool):
        parent[last] = (old or 1.0) * value if abs(old) < 1e300 else old
    elif action == "set":
        parent[last] = value
    elif action == "drop" and isinstance(parent, dict):
        del parent[last]
    elif action == "drop" and isinstance(parent, list):
        parent.pop(last)
    elif action == "add" and isinstance(parent, dict):
        parent["zz_unknown"] = value
    elif action == "add" and isinstance(parent, list):
        parent.append(value)
    return body


@st.composite
def mutated(draw: st.DrawFn, body: dict[str, Any]) -> Any:
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(body)
        path = draw(st.sampled_from(paths[1:] if len(paths) > 1 else paths))
        action = draw(st.sampled_from(["scale", "scale", "scale", "set", "set", "drop", "add"]))
        value = draw(st.sampled_from(FACTORS) if action == "scale" else values)
        body = _mutate(body, path, action, value)
    return body


def _post(path: str, body: Any) -> Any:
    # json.dumps writes NaN / Infinity tokens, which the server's JSON parser accepts
    return client().post(path, content=json.dumps(body), headers={"content-type": "application/json"})


@pytest.mark.parametrize(("path", "body"), [(p, b) for _, p, b in ROUTES], ids=[r for r, _, _ in ROUTES])
@settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_no_server_error_on_any_body(path: str, body: dict[str, Any], data: st.DataObject) -> None:
    mutant = data.draw(mutated(body))
    r = _post(path, mutant)
    assert r.status_code < 500, (path, json.dumps(mutant)[:400], r.text[:400])
    if 400 <= r.status_code < 500 and r.status_code != 404:
        detail = r.json()["detail"]
        assert isinstance(detail, list) and detail[0]["loc"][0] == "body", r.text


@pytest.mark.parametrize(("path", "body"), [(p, b) for _, p, b in ROUTES], ids=[r for r, _, _ in ROUTES])
def test_the_valid_seed_bodies_succeed(path: str, body: dict[str, Any]) -> None:
    """The fuzzer starts from bodies that work (else it would only fuzz an error path)."""
    r = _post(path, body)
    assert r.status_code in (200, 202), r.text


@given(
    job=st.text(min_size=1, max_size=40).filter(lambda s: "/" not in s and s not in (".", "..")),
    fmt=st.sampled_from(["npz", "csv", "ply", "xml", ""]),
)
@settings(max_examples=40, deadline=None, derandomize=True)
def test_no_server_error_on_job_routes(job: str, fmt: str) -> None:
    c = client()
    from urllib.parse import quote

    q = quote(job, safe="")
    for r in (
        c.get(f"/api/v1/jobs/{q}"),
        c.delete(f"/api/v1/jobs/{q}"),
        c.get(f"/api/v1/jobs/{q}/points", params={"format": fmt}),
    ):
        assert r.status_code in (404, 422), (job, r.status_code, r.text[:200])


@given(kind=st.text(min_size=1, max_size=20).filter(lambda s: "/" not in s and s not in (".", "..")))
@settings(max_examples=30, deadline=None, derandomize=True)
def test_no_server_error_on_robot_lookup(kind: str) -> None:
    from urllib.parse import quote

    import robots

    r = client().get(f"/api/v1/robots/{quote(kind, safe='')}")
    assert r.status_code == (200 if kind in robots.REGISTRY else 404), r.text[:200]
