"""Saved designs: the store on SQLite and on a real PostgreSQL, its schema migrations, the
REST routes (validation through the robots' FK checks, edit keys, export/import), and a
server killed with SIGKILL in the middle of a burst of saves that loses none it
acknowledged."""

from __future__ import annotations

import http.client
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
import sqlalchemy as sa
from _postgres import PostgresServer
from childproc import LineReader
from conftest import free_port
from fastapi.testclient import TestClient

import app.designs as D
import robots
from app.api import create_app
from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def body(kind: str = "2rpr-pr", **over) -> dict:
    r = robots.get(kind)
    joints = r.joints_dict(r.home(r.default_geometry))
    return {"title": f"my {kind}", "kind": kind, "joints": joints, **over}


def saved(kind: str = "2rpr-pr", **over) -> dict:
    return D.validate_design(D.DesignBody(**body(kind, **over)))


# ----------------------------------------------------------------------------- store


@pytest.fixture(scope="module")
def postgres():
    server = PostgresServer(free_port())
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def store_url(request, tmp_path):
    if request.param == "sqlite":
        return D.database_url(None, str(tmp_path / "data"))
    return D.database_url(request.getfixturevalue("postgres").new_database(), None)


def test_store_round_trip(store_url):
    store = D.DesignStore(store_url)
    try:
        assert store.schema_version() == 1
        a, key_a = store.create(saved("2rpr-pr"))
        b, _ = store.create(saved("3rpr", public=False))
        c, _ = store.create(saved("5r", title="five bar"))
        assert len({a.id, b.id, c.id}) == 3 and all(len(x.id) == 8 for x in (a, b, c))
        got = store.get(a.id)
        assert got.design == a.design and got.design["geometry"]["a2"] == -0.7
        listed = store.list()
        assert [r["id"] for r in listed] == [c.id, a.id]  # private b not listed; newest first
        assert [r["id"] for r in store.list(kind="5r")] == [c.id]
        assert store.get(b.id).design["kind"] == "3rpr"  # private designs open by id

        time.sleep(0.01)
        new = store.update(a.id, key_a, saved("2rpr-pr", title="renamed", assembly_mode=1))
        assert new.updated > a.updated and new.created == a.created
        assert store.get(a.id).design["title"] == "renamed"
        assert store.get(a.id).design["assembly_mode"] == 1
        assert store.list()[0]["id"] == a.id  # most recently updated first
        with pytest.raises(D.WrongKey):
            store.update(a.id, "not-the-key", saved())
        with pytest.raises(D.WrongKey):
            store.delete(a.id, "not-the-key")
        store.delete(a.id, key_a)
        with pytest.raises(D.DesignNotFound):
            store.get(a.id)
        with pytest.raises(D.DesignNotFound):
            store.delete(a.id, key_a)
    finally:
        store.close()


def test_store_refuses_a_newer_schema(store_url):
    store = D.DesignStore(store_url)
    with store.engine.begin() as conn:
        conn.execute(D.schema_table.update().values(version=D.SCHEMA_VERSION + 1))
    store.close()
    with pytest.raises(ValueError, match=r"schema version 2, newer than this ParoLab's 1"):
        D.DesignStore(store_url).open()


def test_migration_applies_missing_steps_once(store_url, monkeypatch):
    """A database at version 1 meets a ParoLab at version 2: step 2 runs once, in order,
    and the version table then says 2; existing designs survive."""
    old = D.DesignStore(store_url)
    rec, _ = old.create(saved())
    old.close()

    calls = []

    def v2(conn: sa.Connection) -> None:
        calls.append(2)
        conn.execute(sa.text("ALTER TABLE designs ADD COLUMN note VARCHAR(40)"))

    monkeypatch.setattr(D, "SCHEMA_VERSION", 2)
    monkeypatch.setitem(D.MIGRATIONS, 2, v2)
    for _ in range(2):
        store = D.DesignStore(store_url)
        assert store.schema_version() == 2
        store.close()
    assert calls == [2]
    store = D.DesignStore(store_url)
    with store.engine.connect() as conn:
        assert conn.execute(sa.text("SELECT note FROM designs")).scalars().all() == [None]
    assert store.get(rec.id).design == rec.design
    store.close()


def test_servers_opening_a_fresh_database_at_once_migrate_it_once(store_url):
    """Eight stores open the same new database at the same moment: every open succeeds and
    the version table holds one row (the migration ran under the lock, once)."""
    stores = [D.DesignStore(store_url) for _ in range(8)]
    errors: list[BaseException] = []
    gate = threading.Barrier(len(stores))

    def open_one(store: D.DesignStore) -> None:
        gate.wait()
        try:
            store.open()
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=open_one, args=(s,)) for s in stores]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert errors == []
    with stores[0].engine.connect() as conn:
        assert conn.execute(sa.select(D.schema_table.c.version)).scalars().all() == [1]
    for s in stores:
        s.close()


def test_sqlite_file_is_under_the_data_dir_in_wal_mode(tmp_path):
    data = tmp_path / "nested" / "data"
    store = D.DesignStore(D.database_url(None, str(data)))
    store.create(saved())
    store.close()
    with sqlite3.connect(data / "designs.sqlite3") as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        assert conn.execute("SELECT count(*) FROM designs").fetchone() == (1,)


def test_database_urls(tmp_path, monkeypatch):
    assert D.database_url("postgresql://u@h/db", None) == "postgresql+psycopg://u@h/db"
    assert D.database_url("postgres://u@h/db", "/ignored") == "postgresql+psycopg://u@h/db"
    assert D.database_url(None, "/srv/parolab") == "sqlite:////srv/parolab/designs.sqlite3"
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert D.default_data_dir() == tmp_path / "xdg" / "parolab"


def test_unwritable_data_dir_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(ValueError, match="cannot create the data directory"):
        D.DesignStore(D.database_url(None, str(blocker / "data"))).open()


# ----------------------------------------------------------------------------- REST


@pytest.fixture()
def api(tmp_path):
    with TestClient(create_app(Settings(data_dir=str(tmp_path)))) as c:
        yield c


def test_rest_create_read_update_delete(api):
    r = api.post("/api/v1/designs", json=body(view={"position": [1, 2, 3], "look_at": [0, 0, 0]}))
    assert r.status_code == 201, r.text
    d = r.json()
    key, design_id = d.pop("edit_key"), d["id"]
    assert len(key) >= 24
    assert d["geometry"] == robots.get("2rpr-pr").describe()["geometry"]  # the full geometry
    assert d["pose"]["phi"] == pytest.approx(3.141592653589793)
    assert d["view"] == {"position": [1, 2, 3], "look_at": [0, 0, 0], "up": [0, 0, 1]}
    assert api.get(f"/api/v1/designs/{design_id}").json() == d
    assert [x["id"] for x in api.get("/api/v1/designs").json()] == [design_id]

    change = body(title="λπ transition", assembly_mode=1)
    r = api.put(f"/api/v1/designs/{design_id}", json=change)
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["header", "X-Design-Key"]
    r = api.put(f"/api/v1/designs/{design_id}", json=change, headers={"X-Design-Key": "wrong"})
    assert r.status_code == 403
    r = api.put(f"/api/v1/designs/{design_id}", json=change, headers={"X-Design-Key": key})
    assert r.status_code == 200 and r.json()["title"] == "λπ transition"
    assert r.json()["assembly_mode"] == 1 and r.json()["created"] == d["created"]

    assert api.delete(f"/api/v1/designs/{design_id}", headers={"X-Design-Key": "wrong"}).status_code == 403
    assert api.delete(f"/api/v1/designs/{design_id}", headers={"X-Design-Key": key}).status_code == 204
    assert api.get(f"/api/v1/designs/{design_id}").status_code == 404
    assert api.get(f"/api/v1/designs/{design_id}/export").status_code == 404
    r = api.put(f"/api/v1/designs/{design_id}", json=change, headers={"X-Design-Key": key})
    assert r.status_code == 404


def test_rest_refuses_what_fk_refuses(api):
    """The joint checks are FK's: the same joint outside the declared range gets the same 422."""
    joints = {"l1": -1.0, "l2": 0.5}
    fk = api.post("/api/v1/robots/2rpr-pr/fk", json={"joints": joints})
    saved_r = api.post("/api/v1/designs", json=body(joints=joints))
    assert fk.status_code == saved_r.status_code == 422
    assert saved_r.json()["detail"] == fk.json()["detail"]
    assert saved_r.json()["detail"][0]["loc"] == ["body", "joints", "l1"]


@pytest.mark.parametrize(
    ("over", "loc"),
    [
        ({"kind": "9rpr"}, ["body", "kind"]),
        ({"title": "   "}, ["body", "title"]),
        ({"joints": {"l1": 0.5}}, ["body", "joints"]),
        ({"joints": {"l1": [0.5, 0.6], "l2": 0.5}}, ["body", "joints", "l1"]),
        ({"geometry": {"a1": "wide"}}, ["body", "geometry", "a1"]),
        ({"assembly_mode": 6}, ["body", "assembly_mode"]),  # the 2RPR-PR has 6 FK solutions
        ({"assembly_mode": -1}, ["body", "assembly_mode"]),
        ({"working_mode": 1}, ["body", "working_mode"]),  # and 1 IK solution
        ({"view": {"position": [1e9, 0, 0], "look_at": [0, 0, 0]}}, ["body", "view", "position"]),
        ({"workspace": {"box": {"min": [0], "max": [1]}}}, ["body", "workspace", "box", "cells"]),
        ({"workspace": {"geometry": {}, "box": {}}}, ["body", "workspace", "geometry"]),
        ({"colour": "red"}, ["body", "colour"]),
    ],
)
def test_rest_422_names_the_field(api, over, loc):
    r = api.post("/api/v1/designs", json={**body(), **over})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][: len(loc)] == loc
    assert api.get("/api/v1/designs").json() == []  # nothing was stored


@pytest.mark.parametrize("kind", ["2rpr-pr", "3rpr", "5r"])
def test_rest_modes_are_checked_against_the_solutions(api, kind):
    """Every FK solution at the joints is a valid assembly mode (its pose is stored), one
    more is a 422; the working modes are the IK solutions of that pose."""
    joints = body(kind)["joints"]
    sols = api.post(f"/api/v1/robots/{kind}/fk", json={"joints": joints}).json()["solutions"]
    assert len(sols) >= 2
    for mode, sol in enumerate(sols):
        ik = api.post(f"/api/v1/robots/{kind}/ik", json={"pose": sol["pose"]}).json()["solutions"]
        d = api.post("/api/v1/designs", json=body(kind, assembly_mode=mode, working_mode=len(ik) - 1))
        assert d.status_code == 201, d.text
        assert d.json()["pose"] == sol["pose"] and d.json()["working_mode"] == len(ik) - 1
        d = api.post("/api/v1/designs", json=body(kind, assembly_mode=mode, working_mode=len(ik)))
        assert d.status_code == 422 and d.json()["detail"][0]["loc"] == ["body", "working_mode"]
    d = api.post("/api/v1/designs", json=body(kind, assembly_mode=len(sols)))
    assert d.status_code == 422 and f"{len(sols)} FK solutions" in d.json()["detail"][0]["msg"]


def test_rest_workspace_parameters_are_kept(api):
    ws = {"box": {"min": [-1, -1], "max": [1, 1], "cells": [4, 4]}, "method": "uniform", "points": 1000}
    d = api.post("/api/v1/designs", json=body(workspace=ws)).json()
    assert d["workspace"]["box"] == {"min": [-1, -1], "max": [1, 1], "cells": [4, 4]}
    assert d["workspace"]["method"] == "uniform" and d["workspace"]["points"] == 1000
    assert "geometry" not in d["workspace"]


def test_rest_export_import(api):
    d = api.post("/api/v1/designs", json=body("3rpr", public=False, assembly_mode=1)).json()
    r = api.get(f"/api/v1/designs/{d['id']}/export")
    assert r.status_code == 200
    assert r.headers["content-disposition"] == f'attachment; filename="parolab-design-{d["id"]}.json"'
    doc = r.json()
    assert doc["format"] == "parolab-design" and doc["version"] == 1
    assert doc["design"]["geometry"] == d["geometry"] and "id" not in doc["design"]

    r = api.post("/api/v1/designs/import", json=doc)
    assert r.status_code == 201
    copy = r.json()
    assert copy["id"] != d["id"] and copy["edit_key"] != d["edit_key"]
    same = ("title", "kind", "geometry", "joints", "assembly_mode", "working_mode", "pose", "public")
    assert {k: copy[k] for k in same} == {k: d[k] for k in same}

    bad = api.post("/api/v1/designs/import", json={**doc, "format": "other"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "format"]
    bad = api.post("/api/v1/designs/import", json={**doc, "design": {**doc["design"], "kind": "x"}})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "kind"]


def test_rest_list_filters_and_pages(api):
    ids = [api.post("/api/v1/designs", json=body(k)).json()["id"] for k in ("5r", "3rpr", "5r")]
    assert [x["id"] for x in api.get("/api/v1/designs", params={"kind": "5r"}).json()] == [ids[2], ids[0]]
    assert [x["id"] for x in api.get("/api/v1/designs", params={"limit": 1, "offset": 1}).json()] == [ids[1]]
    assert api.get("/api/v1/designs", params={"limit": 0}).status_code == 422


def test_rest_on_postgresql(postgres, tmp_path):
    """``--database-url postgresql://...``: the same routes on a real PostgreSQL."""
    settings = Settings(data_dir=str(tmp_path), database_url=postgres.new_database())
    with TestClient(create_app(settings)) as c:
        d = c.post("/api/v1/designs", json=body("3rpr", title="on postgres", assembly_mode=1)).json()
        assert c.get(f"/api/v1/designs/{d['id']}").json() == {k: v for k, v in d.items() if k != "edit_key"}
        assert [x["id"] for x in c.get("/api/v1/designs").json()] == [d["id"]]
        doc = c.get(f"/api/v1/designs/{d['id']}/export").json()
        copy = c.post("/api/v1/designs/import", json=doc).json()
        assert copy["joints"] == d["joints"] and copy["id"] != d["id"]
        assert (
            c.delete(f"/api/v1/designs/{d['id']}", headers={"X-Design-Key": d["edit_key"]}).status_code == 204
        )
        assert c.get(f"/api/v1/designs/{d['id']}").status_code == 404
    assert not (tmp_path / "designs.sqlite3").exists()


def test_rest_full_store_is_a_507(tmp_path):
    with TestClient(create_app(Settings(data_dir=str(tmp_path), max_designs=2))) as c:
        first = c.post("/api/v1/designs", json=body()).json()
        assert c.post("/api/v1/designs", json=body()).status_code == 201
        r = c.post("/api/v1/designs", json=body())
        assert r.status_code == 507 and "maximum of 2 designs" in r.json()["detail"]
        assert (
            c.delete(
                f"/api/v1/designs/{first['id']}", headers={"X-Design-Key": first["edit_key"]}
            ).status_code
            == 204
        )
        assert c.post("/api/v1/designs", json=body()).status_code == 201
        assert len(c.get("/api/v1/designs").json()) == 2


def test_database_down_is_a_503(api):
    store = api.app.state.designs
    store.open()
    store._engine.dispose()
    store._engine = sa.create_engine("sqlite:////nonexistent-dir/x.sqlite3")
    r = api.get("/api/v1/designs")
    assert r.status_code == 503 and "unavailable" in r.json()["detail"]


def test_share_link_redirects_to_the_lab_with_the_id_in_the_websocket_url(api):
    d = api.post("/api/v1/designs", json=body()).json()
    assert d["share"] == f"/d/{d['id']}"
    r = api.get(d["share"], follow_redirects=False)
    assert r.status_code == 307
    ws = f"ws://testserver:8080/design/{d['id']}"
    assert r.headers["location"] == f"http://testserver:8080/?websocket={urllib.parse.quote(ws, safe='')}"
    assert api.get("/d/nope", follow_redirects=False).status_code == 404
    assert D.lab_share_url("https://lab.example/", "abc").startswith(
        "https://lab.example/?websocket=wss%3A%2F%2Flab.example%2Fdesign%2Fabc"
    )
    assert D.design_id_from_ws_path(f"/design/{d['id']}") == d["id"]
    assert D.design_id_from_ws_path("/") is None
    assert D.design_id_from_ws_path("/design/../x") is None


def test_cli_refuses_a_database_it_cannot_use(tmp_path):
    """``python -m app`` opens and migrates the design database before serving: a data dir
    that cannot be created, or a database of a newer ParoLab, stops the start (exit 2)."""
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    newer = tmp_path / "newer"
    store = D.DesignStore(D.database_url(None, str(newer)))
    with store.engine.begin() as conn:
        conn.execute(D.schema_table.update().values(version=D.SCHEMA_VERSION + 1))
    store.close()
    for data, message in ((blocker / "data", "data directory"), (newer, "newer than")):
        done = subprocess.run(
            [sys.executable, "-m", "app", "--port", str(free_port()), "--lab-port", str(free_port())]
            + ["--data-dir", str(data)],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=90,
        )
        assert done.returncode == 2, done.stdout + done.stderr
        assert message in done.stderr and "Press Ctrl-C" not in done.stdout


# ----------------------------------------------------------------------------- nothing lost


def _start(port: int, data: Path) -> tuple[subprocess.Popen, LineReader]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("PAROLAB_HARDWARE_TOKEN", None)
    env.pop("PAROLAB_DATABASE_URL", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", "127.0.0.1", "--port", str(port)]
        + ["--lab-port", str(free_port()), "--data-dir", str(data)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        start_new_session=True,  # its own process group: SIGKILL takes the Dask workers too
    )
    out = LineReader(proc)
    out.wait_for(lambda line: "Press Ctrl-C" in line, 90.0)
    return proc, out


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def _post(port: int, payload: dict) -> dict:
    req = urllib.request.Request(
        f"http://127.0.0.1:{port}/api/v1/designs",
        data=json.dumps(payload).encode(),
        headers={"Content-Type": "application/json"},
        method="POST",
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        assert r.status == 201
        return json.loads(r.read())


@pytest.mark.timeout(300)
def test_sigkill_during_a_burst_of_saves_loses_nothing_acknowledged(tmp_path):
    port, data = free_port(), tmp_path / "data"
    proc, _ = _start(port, data)
    acked: dict[str, dict] = {}
    failed: list[str] = []
    enough = threading.Event()
    stop = threading.Event()
    lock = threading.Lock()

    def burst(worker: int) -> None:
        """Saves back to back until the server dies (4 of these run at once)."""
        i = 0
        while not stop.is_set():
            kind = ("2rpr-pr", "5r", "3rpr")[i % 3]
            try:
                d = _post(port, body(kind, title=f"save {worker}.{i}", assembly_mode=i % 2))
            except (OSError, http.client.HTTPException) as exc:  # sent, never acknowledged
                with lock:
                    failed.append(repr(exc))
                return
            with lock:
                acked[d["id"]] = d
                if len(acked) >= 40:
                    enough.set()
            i += 1

    threads = [threading.Thread(target=burst, args=(w,), daemon=True) for w in range(4)]
    try:
        for t in threads:
            t.start()
        assert enough.wait(120), f"40 saves were not acknowledged: {failed}"
        os.killpg(proc.pid, signal.SIGKILL)  # in the middle of the burst
        proc.wait(10)
        for t in threads:
            t.join(60)
        assert not any(t.is_alive() for t in threads) and len(failed) == 4
    finally:
        stop.set()
        _kill(proc)
    in_flight = len(failed)

    with sqlite3.connect(data / "designs.sqlite3") as conn:  # after the crash, before any repair
        assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]

    proc, _ = _start(port, data)
    try:
        for design_id, d in acked.items():
            with urllib.request.urlopen(
                f"http://127.0.0.1:{port}/api/v1/designs/{design_id}", timeout=30
            ) as r:
                back = json.loads(r.read())
            assert back == {k: v for k, v in d.items() if k != "edit_key"}
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/designs?limit=500", timeout=30) as r:
            listed = {x["id"] for x in json.loads(r.read())}
        assert set(acked) <= listed and len(listed) - len(acked) <= in_flight
        _post(port, body(title="after the restart"))  # and the store still takes saves
    finally:
        _kill(proc)
    with sqlite3.connect(data / "designs.sqlite3") as conn:
        assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        for (text,) in conn.execute("SELECT body FROM designs"):
            D.DesignBody(**{k: v for k, v in json.loads(text).items() if k != "pose"})
    assert len(acked) >= 40
