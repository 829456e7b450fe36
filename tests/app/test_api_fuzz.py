"""Property-based fuzzing of every REST route: a valid body of every robot kind and verb,
mutated by hypothesis (extreme and non-finite numbers, huge integers, wrong types, missing
and unknown fields), must never get a server error, and every 4xx names a field (``loc``).

The job routes run with :class:`PlanOnlyJobs` (requests are validated and planned, no
cluster is started), so the whole request checking of a workspace is fuzzed too.
"""

from __future__ import annotations

import json
import math
from functools import cache
from typing import Any

import pytest
from api_bodies import PlanOnlyJobs, client, route_bodies
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots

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


# --------------------------------------------------------------- schema-driven field sweep
#
# Every POST/PUT route of the OpenAPI schema (``{kind}`` expanded over every registered
# robot, so a new route or robot is swept without touching this file), every numeric field
# of its body (the numbers of the seed body, one element per array, plus the numeric
# properties the schema declares and the seed leaves out) gets each of FIELD_VALUES.

#: what every numeric field is sent: subnormals, the largest doubles, zero, a negative, a
#: 30-digit integer, non-finite numbers as JSON tokens and as strings, and strings
FIELD_VALUES: list[Any] = [
    1e-320,
    -1e-320,
    1e308,
    -1e308,
    0,
    -1,
    123456789012345678901234567890,
    math.nan,
    math.inf,
    "NaN",
    "Infinity",
    "-Infinity",
    "1",
    "x",
]
#: path parameters other than ``kind`` (no such hardware, design or job: a 404 or a 422)
PATH_PARAMS = {"hw_id": "fuzz", "design_id": "fuzz", "job_id": "fuzz"}

Path = tuple[str | int, ...]

_DESIGN = {
    "title": "fuzz",
    "kind": "5r",
    "geometry": {"l1": 1.0},
    "joints": {"theta1": 0.0, "theta2": 3.0},
    "view": {"position": [1.0, 1.0, 1.0], "look_at": [0.0, 0.0, 0.0]},
}
#: seed bodies of the design routes (the robot routes' seeds are api_bodies.route_bodies)
DESIGN_SEEDS: dict[str, Any] = {
    "/api/v1/designs": _DESIGN,
    "/api/v1/designs/import": {"format": "parolab-design", "version": 1, "design": _DESIGN},
}


def _spec() -> dict[str, Any]:
    return client().get("/openapi.json").json()


def _resolve(spec: dict[str, Any], s: dict[str, Any] | None) -> dict[str, Any]:
    while s and "$ref" in s:
        s = spec["components"]["schemas"][s["$ref"].rsplit("/", 1)[1]]
    return s or {}


def _branches(spec: dict[str, Any], s: dict[str, Any] | None) -> list[dict[str, Any]]:
    s = _resolve(spec, s)
    alts = s.get("anyOf") or s.get("oneOf") or s.get("allOf")
    return [b for a in alts for b in _branches(spec, a)] if alts else [s]


def _is_numeric(spec: dict[str, Any], s: dict[str, Any] | None) -> bool:
    return any(b.get("type") in ("number", "integer") for b in _branches(spec, s))


def _properties(spec: dict[str, Any], s: dict[str, Any] | None) -> dict[str, Any]:
    return {k: v for b in _branches(spec, s) for k, v in (b.get("properties") or {}).items()}


def _child(spec: dict[str, Any], s: dict[str, Any] | None, key: str | int) -> dict[str, Any] | None:
    for b in _branches(spec, s):
        if isinstance(key, int) and isinstance(b.get("items"), dict):
            return b["items"]
        if isinstance(key, str):
            if key in (b.get("properties") or {}):
                return b["properties"][key]
            if isinstance(b.get("additionalProperties"), dict):
                return b["additionalProperties"]
    return None


def _schema_numbers(spec: dict[str, Any], s: dict[str, Any] | None, path: Path, depth: int = 0) -> list[Path]:
    """Numeric properties declared by the schema under ``path`` (an absent optional object)."""
    if _is_numeric(spec, s):
        return [path]
    if depth > 3:
        return []
    return [
        p for k, v in _properties(spec, s).items() for p in _schema_numbers(spec, v, (*path, k), depth + 1)
    ]


def numeric_fields(spec: dict[str, Any], s: dict[str, Any] | None, body: Any, path: Path = ()) -> list[Path]:
    """Every numeric field of ``body`` under schema ``s`` (see the section comment)."""
    if isinstance(body, bool) or body is None or isinstance(body, str):
        return []
    if isinstance(body, int | float):
        return [path]
    if isinstance(body, list):
        return numeric_fields(spec, _child(spec, s, 0), body[0], (*path, 0)) if body else []
    out = [p for k, v in body.items() for p in numeric_fields(spec, _child(spec, s, k), v, (*path, k))]
    for k, v in _properties(spec, s).items():
        if k not in body:
            out += _schema_numbers(spec, v, (*path, k))
    return out


def _with(body: Any, path: Path, value: Any) -> Any:
    """A copy of ``body`` with ``path`` set to ``value`` (absent objects created)."""
    out = json.loads(json.dumps(body))
    parent = out
    for p in path[:-1]:
        if isinstance(parent, dict) and not isinstance(parent.get(p), dict | list):
            parent[p] = {}
        parent = parent[p]
    parent[path[-1]] = value
    return out


def _minimal(spec: dict[str, Any], s: dict[str, Any] | None, depth: int = 0) -> Any:
    """A body of the schema's required fields (for routes without a seed in api_bodies)."""
    b = _branches(spec, s)[0]
    t = b.get("type")
    if "enum" in b:
        return b["enum"][0]
    if t in ("number", "integer"):
        return 1
    if t == "string":
        return "fuzz"
    if t == "boolean":
        return False
    if t == "array":
        return []
    if t == "object" and depth < 4:
        props = b.get("properties") or {}
        return {k: _minimal(spec, props[k], depth + 1) for k in b.get("required", []) if k in props}
    return None


@cache
def schema_routes() -> list[tuple[str, str, Any, list[Path]]]:
    """(method, concrete path, seed body, numeric fields) of every body route of the schema."""
    spec = _spec()
    seeds = {path: body for _, path, body in ROUTES} | DESIGN_SEEDS
    out = []
    for template, ops in spec["paths"].items():
        for method, op in ops.items():
            if "requestBody" not in op:
                continue
            schema = op["requestBody"]["content"]["application/json"]["schema"]
            kinds = sorted(robots.REGISTRY) if "{kind}" in template else [""]
            for kind in kinds:
                path = template.replace("{kind}", kind).format(**PATH_PARAMS)
                body = seeds.get(path)
                if body is None:
                    body = _minimal(spec, schema)
                out.append((method.upper(), path, body, numeric_fields(spec, schema, body)))
    return out


#: values each field gets (a rotating share of FIELD_VALUES: all of them would take ~2 min)
VALUES_PER_FIELD = 5


def sweep_plan(fields: list[Path]) -> list[tuple[Path, Any]]:
    """The (field, value) pairs sent to one route: each field gets VALUES_PER_FIELD values,
    the share rotating from field to field, and every value goes to some field of the route
    (deterministic: the same pairs on every run)."""
    n, f = len(FIELD_VALUES), len(fields)
    if not f:
        return []
    # field k gets the values k * rounds ... k * rounds + rounds - 1 (mod n): consecutive
    # shares, which together cover every value once f * rounds >= n
    rounds = min(n, max(VALUES_PER_FIELD, -(-n // f)))
    return [(fields[k], FIELD_VALUES[(k * rounds + r) % n]) for k in range(f) for r in range(rounds)]


def test_the_sweep_plan_covers_every_field_and_value() -> None:
    for f in (1, 2, 3, 7, 14, 30):
        fields: list[Path] = [(str(i),) for i in range(f)]
        plan = sweep_plan(fields)
        assert {p for p, _ in plan} == set(fields)
        assert {json.dumps(v) for _, v in plan} == {json.dumps(v) for v in FIELD_VALUES}
        per_field = {p: {json.dumps(v) for q, v in plan if q == p} for p in fields}
        assert all(len(v) >= min(VALUES_PER_FIELD, len(FIELD_VALUES)) for v in per_field.values()), per_field


def _no_non_finite(text: str) -> bool:
    def refuse(token: str) -> Any:
        raise ValueError(token)

    try:
        json.loads(text, parse_constant=refuse)
    except ValueError:
        return False
    return True


def test_every_body_route_of_the_schema_is_swept() -> None:
    """The robot routes of the fuzz seeds are all in the schema sweep, every numeric field of
    the seed is swept, and a robot route without a seed is one the robot does not serve."""
    swept = {(m, p): (b, f) for m, p, b, f in schema_routes()}
    assert {("POST", p) for _, p, _ in ROUTES} <= set(swept)
    plane = swept[("POST", "/api/v1/robots/5r/task-plane")][1]
    assert ("samples",) in plane and ("geometry", "l1") in plane
    fields = swept[("POST", "/api/v1/robots/5r/simulate")][1]
    assert ("duration",) in fields and ("start", "joints", "theta1") in fields and ("gains", "kp") in fields
    seeded = {p for _, p, _ in ROUTES}
    for (method, path), (body, _) in swept.items():
        if path.startswith("/api/v1/robots/") and path not in seeded:
            r = client().request(method, path, json=body)
            unserved = r.status_code == 404 or (
                r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "kind"]
            )
            assert unserved, (path, "needs a seed body in api_bodies", r.text[:200])


@pytest.fixture(scope="module")
def sweep_client(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """The fuzz app with its designs in a temporary directory (the sweep creates some)."""
    from fastapi.testclient import TestClient

    from app.api import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=str(tmp_path_factory.mktemp("designs"))))
    app.state.jobs = PlanOnlyJobs()
    return TestClient(app, raise_server_exceptions=False)


#: the sweep in one test per robot kind ("" = the routes of no robot: designs, ...), each a
#: few seconds (one test of every route took ~30 s)
SWEEP_GROUPS = [*sorted(robots.REGISTRY), ""]


def _route_group(path: str) -> str:
    """The robot kind whose route ``path`` is ("" for a route of no robot)."""
    parts = path.split("/")
    return parts[4] if path.startswith("/api/v1/robots/") and len(parts) > 4 else ""


def test_the_sweep_groups_split_every_route_once() -> None:
    groups = [_route_group(p) for _, p, _, _ in schema_routes()]
    assert set(groups) == set(SWEEP_GROUPS)  # no route left out, no group without a route
    assert _route_group("/api/v1/robots/2rpr-pr/fk") == "2rpr-pr" and _route_group("/api/v1/designs") == ""


@pytest.mark.parametrize("group", SWEEP_GROUPS, ids=lambda g: g or "no-robot")
def test_every_numeric_field_of_every_route_gets_every_extreme(sweep_client: Any, group: str) -> None:
    """No 5xx, and no NaN or infinity in a 2xx body, for each (route, field, value) of the
    sweep plan; nor a numeric failure that escaped the declared ranges (answered 422 by the
    last-resort handler, and a bug in a range). The routes of robot ``group``."""
    sent, failures = 0, []
    routes = [r for r in schema_routes() if _route_group(r[1]) == group]
    assert routes
    for method, path, body, fields in routes:
        for field, value in sweep_plan(fields):
            content = json.dumps(_with(body, field, value))
            r = sweep_client.request(
                method, path, content=content, headers={"content-type": "application/json"}
            )
            sent += 1
            escaped = r.status_code == 422 and "value_error.numeric" in r.text
            if r.status_code >= 500 or escaped or (r.status_code < 300 and not _no_non_finite(r.text)):
                failures.append((r.status_code, path, ".".join(map(str, field)), value, r.text[:200]))
    print(f"schema sweep: {sent} requests, {len(failures)} failures")
    assert not failures, failures[:20]
