"""The teacher's view cannot be bypassed (token rules, constant-time gate, no token in the
logs, Origin and Host checks), and the classroom logic: push, fork, take back, the goal."""

from __future__ import annotations

import logging
import subprocess
import sys

import numpy as np
import pytest
from _emulator import ROOT
from _viser_client import RawTab
from conftest import wait_for
from fastapi.testclient import TestClient
from pydantic import ValidationError

import app.designs as D
import robots
from app.api import create_app
from app.hardware.auth import MAX_FAILURES
from app.lab.classroom import Classroom, Goal, goal_reached
from app.settings import Settings

TOKEN = "a-teacher-token-of-32-characters"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.fixture
def teacher(tmp_path, lab):
    api = create_app(Settings(data_dir=str(tmp_path), teacher_token=TOKEN))
    lab.services["designs"] = api.state.designs
    api.state.classroom = Classroom(lab, api.state.designs)
    with TestClient(api) as client:
        yield client, api


def test_short_or_empty_teacher_tokens_are_refused_at_start():
    for bad in ("", " " * 20, "x" * 15):
        with pytest.raises(ValidationError, match="PAROLAB_TEACHER_TOKEN"):
            Settings(teacher_token=bad)
    env = {"PAROLAB_TEACHER_TOKEN": "short", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)}
    r = subprocess.run(
        [sys.executable, "-m", "app", "--port", "0", "--lab-port", "0"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "PAROLAB_TEACHER_TOKEN (--teacher-token) is 5 characters" in r.stderr
    assert "ParoLab lab" not in r.stdout


def test_without_a_token_the_teacher_view_is_off(tmp_path):
    with TestClient(create_app(Settings(data_dir=str(tmp_path)))) as c:
        r = c.get("/api/v1/classroom", headers=AUTH)
        assert r.status_code == 404 and "--teacher-token" in r.json()["detail"]


def test_wrong_missing_or_malformed_tokens_get_401_and_the_token_is_never_logged(teacher, caplog):
    client, _api = teacher
    caplog.set_level(logging.DEBUG)
    bad = [
        {},
        {"Authorization": "Bearer "},
        {"Authorization": TOKEN},  # no scheme
        {"Authorization": f"Basic {TOKEN}"},
        {"Authorization": f"Bearer {TOKEN[:-1]}"},
        {"Authorization": f"Bearer {TOKEN}x"},
    ]
    for headers in bad:
        r = client.get("/api/v1/classroom", headers=headers)
        assert r.status_code == 401, (headers, r.status_code)
        assert r.headers["WWW-Authenticate"] == "Bearer"
    assert client.get("/api/v1/classroom", headers=AUTH).status_code == 200
    assert client.put("/api/v1/classroom/goal", json={"kind": "3rpr", "modes": 6}).status_code == 401
    assert client.post("/api/v1/classroom/push", json={"design": "x"}).status_code == 401
    logged = "\n".join(r.getMessage() for r in caplog.records)
    assert "teacher token: wrong or missing token" in logged
    assert TOKEN[:12] not in logged


def test_repeated_wrong_tokens_are_throttled(teacher):
    client, _api = teacher
    for _ in range(MAX_FAILURES):
        assert client.get("/api/v1/classroom", headers={"Authorization": "Bearer nope"}).status_code == 401
    r = client.get("/api/v1/classroom", headers=AUTH)  # even the right token waits now
    assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1


def test_cross_origin_pages_and_unknown_hosts_are_refused(teacher):
    client, _api = teacher
    evil = {**AUTH, "Origin": "http://evil.example"}
    assert client.get("/api/v1/classroom", headers=evil).status_code == 403
    same = {**AUTH, "Origin": "http://testserver"}  # TestClient's own Host
    rebound = client.get("/api/v1/classroom", headers={**same, "Host": "rebound.example"})
    assert rebound.status_code == 400  # DNS rebinding: the Host is not trusted
    ok = client.get("/api/v1/classroom", headers={**AUTH, "Origin": "http://127.0.0.1", "Host": "127.0.0.1"})
    assert ok.status_code == 200


def test_the_teacher_page_is_served_and_asks_for_the_token(teacher):
    client, _api = teacher
    r = client.get("/teacher")
    assert r.status_code == 200 and 'type="password"' in r.text and "Authorization" in r.text


def test_push_fork_take_back_and_goal_over_raw_tabs(teacher, lab):
    client, api = teacher
    store = api.state.designs
    r = robots.get("3rpr")
    q = r.home(r.default_geometry)
    rec, _ = store.create(D.validate_design(D.DesignBody(title="t", kind="3rpr", joints=r.joints_dict(q))))
    tabs = [RawTab(lab.port), RawTab(lab.port)]
    try:
        assert wait_for(
            lambda: len(client.get("/api/v1/classroom", headers=AUTH).json()["students"]) == 2, 60
        )
        a, b = sorted(lab.sessions)
        own_q = lab.sessions[a].q + 0.01
        lab.sessions[a].set_joints(own_q)
        assert (
            client.post("/api/v1/classroom/push", json={"design": "nosuch"}, headers=AUTH).status_code == 404
        )
        out = client.post("/api/v1/classroom/push", json={"design": rec.id}, headers=AUTH).json()
        assert out["pushed"]["id"] == rec.id
        assert {s["robot"] for s in out["students"]} == {"3rpr"}
        assert all(s["pushed"] and s["design"] == rec.id for s in out["students"])
        api.state.classroom.fork(b)
        bad = client.put("/api/v1/classroom/goal", json={"kind": "nosuch", "modes": 2}, headers=AUTH)
        assert bad.status_code == 422 and "kind" in str(bad.json())
        n_real = int(r.fk(r.default_geometry, q).real.sum())
        goal = client.put("/api/v1/classroom/goal", json={"design": rec.id, "modes": n_real}, headers=AUTH)
        assert goal.json()["goal"]["kind"] == "3rpr" and not any(
            s["reached"] for s in goal.json()["students"]
        )
        sa = lab.sessions[a]
        for label in list(sa.real_labels):
            sa.select(label)
        rows = {s["id"]: s for s in client.get("/api/v1/classroom", headers=AUTH).json()["students"]}
        assert rows[a]["reached"] and rows[a]["visited"] == n_real
        assert not rows[b]["reached"] and rows[b]["forked"]
        back = client.delete("/api/v1/classroom/push", headers=AUTH).json()
        rows = {s["id"]: s for s in back["students"]}
        assert back["pushed"] is None
        assert rows[a]["robot"] == "2rpr-pr" and rows[b]["robot"] == "3rpr"
        np.testing.assert_allclose(lab.sessions[a].q, own_q, atol=1e-12)
    finally:
        for t in tabs:
            t.close()


def test_goal_reached_needs_the_robot_the_geometry_and_the_count():
    goal = Goal("all", "3rpr", 4, {"a": 1.0})
    assert goal_reached(goal, "3rpr", {"a": 1.0, "b": 2.0}, 4)
    assert not goal_reached(goal, "3rpr", {"a": 1.0}, 3)
    assert not goal_reached(goal, "3rpr", {"a": 1.1}, 4)
    assert not goal_reached(goal, "5r", {"a": 1.0}, 4)


def test_a_tab_that_connects_after_a_push_opens_on_the_pushed_design(teacher, lab):
    client, api = teacher
    r = robots.get("3rpr")
    q = r.home(r.default_geometry) + 0.015
    rec, _ = api.state.designs.create(
        D.validate_design(D.DesignBody(title="late", kind="3rpr", joints=r.joints_dict(q)))
    )
    assert wait_for(lambda: not lab.sessions, 30)  # the tabs of the tests before have gone
    assert client.post("/api/v1/classroom/push", json={"design": rec.id}, headers=AUTH).status_code == 200
    tab = RawTab(lab.port)
    try:

        def rows() -> list[tuple[str, str, bool]]:
            students = client.get("/api/v1/classroom", headers=AUTH).json()["students"]
            return [(s["robot"], s["design"], s["pushed"]) for s in students]

        # the row appears once the tab's session is built and has opened the design
        assert wait_for(lambda: rows() == [("3rpr", rec.id, True)], 60), rows()
        (session,) = lab.sessions.values()
        np.testing.assert_allclose(session.q, q, atol=1e-12)
        client.delete("/api/v1/classroom/push", headers=AUTH)
        assert rows() == [("3rpr", rec.id, False)]  # nothing of its own to return to
    finally:
        tab.close()
