"""The lab from two worker processes behind one port: tabs land on different workers and
both work, a share link opens in a worker, the teacher's push and goal reach the tabs of
every worker (and a tab that connects after the push), and the take-back restores them."""

from __future__ import annotations

import http.server
import os
import signal
import socket
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for

import app.designs as D
import robots
from app.designs import DesignStore, database_url
from app.lab.front import LabFront, is_websocket
from app.lab.workers import ROW_STRIDE, ClassroomFront, LabWorkers
from app.settings import Settings


@pytest.fixture(scope="module")
def pool(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[LabWorkers, DesignStore]]:
    data = tmp_path_factory.mktemp("workers")
    settings = Settings(data_dir=str(data), lab_port=free_port())
    store = DesignStore(database_url(None, str(data)), settings.max_designs)
    store.open()
    lab = LabWorkers("127.0.0.1", settings.lab_port, 2, settings=settings, kind="2rpr-pr")
    try:
        yield lab, store
    finally:
        lab.stop()
        store.close()


def _save(store: DesignStore, kind: str, dq: float = 0.0) -> tuple[str, np.ndarray]:
    r = robots.get(kind)
    q = r.home(r.default_geometry) + dq
    body = D.DesignBody.model_validate({"title": f"a {kind}", "kind": kind, "joints": r.joints_dict(q)})
    rec, _ = store.create(D.validate_design(body))
    return rec.id, q


def _poses(kind: str, q: np.ndarray) -> np.ndarray:
    r = robots.get(kind)
    fk = r.fk(r.default_geometry, q)
    return np.real(fk.pose).reshape(fk.count, -1)


def _shows(tab: RawTab, kind: str, q: np.ndarray) -> bool:
    """Whether the tab's IK pose numbers show an FK solution of ``kind`` at joints ``q``."""
    names = robots.get(kind).pose_names

    def matches() -> bool:
        if not all(n in tab.values for n in names):
            return False
        x = np.array([float(tab.values[n]) for n in names])
        return bool(np.abs(_poses(kind, q) - x).max(axis=-1).min() <= 2e-4)

    return wait_for(matches, 60)


def test_the_front_tells_websockets_from_page_requests():
    ws = b"GET /design/abc HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\r\n"
    assert is_websocket(ws)
    assert not is_websocket(b"GET / HTTP/1.1\r\nHost: x\r\nX-Upgrade: websocket\r\n\r\n")
    assert not is_websocket(b"GET /?upgrade=websocket HTTP/1.1\r\nHost: x\r\n\r\n")


def _status_through(front: LabFront, head: bytes) -> int:
    """The HTTP status of ``head`` sent through the front."""
    with socket.create_connection(("127.0.0.1", front.port), timeout=30) as c:
        c.sendall(head)
        return int(c.recv(4096).split(b" ", 2)[1])


def test_a_dead_worker_is_skipped_and_none_left_is_a_503():
    """A worker process that has died refuses connections: the front hands its tabs and
    page requests to a live worker instead, and answers 503 only when every worker refuses."""

    class Ok(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Length", "0")
            self.end_headers()

        def log_message(self, *args: object) -> None:
            pass

    live = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Ok)
    threading.Thread(target=live.serve_forever, daemon=True).start()
    dead = free_port()  # nothing listens there
    page = b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
    tab = b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\r\n"
    front = LabFront("127.0.0.1", 0, [dead, live.server_address[1]])
    try:
        # the dead worker (index 0) has the fewest tabs and comes first in turn: skipped
        statuses = [_status_through(front, h) for h in (tab, page, page, tab)]
        assert statuses == [200, 200, 200, 200]
        assert wait_for(lambda: front.tabs == [0, 0], 10), front.tabs  # no tab counted on either
    finally:
        front.stop()
        live.shutdown()
    front = LabFront("127.0.0.1", 0, [dead, free_port()])
    try:
        assert _status_through(front, tab) == 503
        assert front.tabs == [0, 0]
    finally:
        front.stop()


def test_tabs_on_two_workers_work_and_the_teacher_reaches_both(pool):
    lab, store = pool
    teacher = ClassroomFront(lab, store)
    design_id, q_design = _save(store, "3rpr", 0.02)
    tabs = [RawTab(lab.port), RawTab(lab.port)]
    late: RawTab | None = None
    try:
        assert wait_for(lambda: [len(t) for t in lab.call_all("tabs")] == [1, 1], 60)  # one per worker
        r = robots.get("2rpr-pr")
        q0 = r.home(r.default_geometry)
        for tab, dl1 in zip(tabs, (0.05, -0.04), strict=True):  # each worker draws its own tab
            assert wait_for(lambda tab=tab: "l1 [u]" in tab.widgets, 60)
            tab.set_gui_value(tab.widgets["l1 [u]"], float(q0[0] + dl1))
            assert _shows(tab, "2rpr-pr", q0 + np.array([dl1, 0.0]))
        rows = teacher.roster()
        assert sorted(row.id // ROW_STRIDE for row in rows) == [0, 1]
        assert {row.robot for row in rows} == {"2rpr-pr"}

        teacher.push(design_id)
        rows = teacher.roster()
        assert [(row.robot, row.design, row.pushed) for row in rows] == [("3rpr", design_id, True)] * 2
        for tab in tabs:
            assert _shows(tab, "3rpr", q_design)
        teacher.set_goal("", "3rpr", 1)
        assert all(row.reached for row in teacher.roster())  # the pushed home pose is real

        late = RawTab(lab.port)  # connects after the push: opens on the pushed design
        assert wait_for(lambda: len(teacher.roster()) == 3, 60)
        assert _shows(late, "3rpr", q_design)
        assert all(row.robot == "3rpr" and row.pushed for row in teacher.roster())

        teacher.take_back()
        back = {row.id: row for row in teacher.roster()}
        assert [back[i].robot for i in sorted(back)].count("2rpr-pr") == 2  # the two own states
        for tab, dl1 in zip(tabs, (0.05, -0.04), strict=True):
            assert _shows(tab, "2rpr-pr", q0 + np.array([dl1, 0.0]))
        teacher.clear_goal()
        assert not any(row.reached for row in teacher.roster())
    finally:
        for t in [*tabs, late]:
            if t is not None:
                t.close()
    assert wait_for(lambda: [len(t) for t in lab.call_all("tabs")] == [0, 0], 30)


def test_a_share_link_opens_in_a_worker(pool):
    lab, store = pool
    design_id, q = _save(store, "5r", 0.03)
    tab = RawTab(lab.port, path=f"/design/{design_id}")
    try:
        assert _shows(tab, "5r", q)
        rows = ClassroomFront(lab, store).roster()
        assert [(row.robot, row.design) for row in rows] == [("5r", design_id)]
    finally:
        tab.close()


def test_workers_and_hardware_do_not_mix(tmp_path, capsys):
    from app.__main__ import main

    argv = ["--data-dir", str(tmp_path), "--port", str(free_port()), "--lab-port", str(free_port())]
    assert main([*argv, "--lab-workers", "2", "--hardware", f"arm={tmp_path / 'tty'}"]) == 2
    assert "use 1 with --hardware" in capsys.readouterr().err
    assert main([*argv, "--lab-workers", "0"]) == 2
    assert "--lab-workers) must be between 1 and 64" in capsys.readouterr().err


def test_a_killed_worker_is_restarted_and_serves_new_tabs(pool):
    """SIGKILL one worker: the pool starts a new process in its slot (the front's count of
    workers is back to 2, the dead process's tab is not counted), the restarted worker gets
    the teacher's pushed design, and new tabs on both workers work."""
    lab, store = pool
    teacher = ClassroomFront(lab, store)
    design_id, q_design = _save(store, "5r", -0.02)
    teacher.push(design_id)
    doomed = RawTab(lab.port)  # the first tab goes to worker 0 (both have none)
    tabs: list[RawTab] = []
    try:
        assert wait_for(lambda: [len(t) for t in lab.call_all("tabs")] == [1, 0], 60)
        old = lab.workers[0].process
        restarts = lab.restarts
        os.kill(old.pid, signal.SIGKILL)
        assert wait_for(lambda: lab.restarts == restarts + 1, 120)
        assert not old.is_alive()
        assert len(lab.workers) == 2 and all(w.process.is_alive() for w in lab.workers)
        assert lab.workers[0].process.pid != old.pid
        assert wait_for(lambda: lab.front.tabs == [0, 0], 30), lab.front.tabs  # the dead tab is gone
        tabs = [RawTab(lab.port), RawTab(lab.port)]
        assert wait_for(lambda: [len(t) for t in lab.call_all("tabs")] == [1, 1], 60)
        for tab in tabs:  # each opens on the pushed design, the restarted worker's too
            assert _shows(tab, "5r", q_design)
        spec = robots.get("5r").joint_specs(robots.get("5r").default_geometry)[0]
        slider = f"{spec.name} [{spec.unit}]"
        for tab, dq in zip(tabs, (0.03, -0.05), strict=True):  # and each draws its own moves
            assert wait_for(lambda tab=tab: slider in tab.widgets, 60)
            tab.set_gui_value(tab.widgets[slider], float(q_design[0] + dq))
            assert _shows(tab, "5r", q_design + np.array([dq] + [0.0] * (len(q_design) - 1)))
    finally:
        teacher.take_back()
        for t in [doomed, *tabs]:
            t.close()
