"""A long synchronous verb stops when its client disconnects: the worker thread reaches its
next cancellation checkpoint, sees the disconnect and stops, instead of computing a result
for nobody.

The tests hold the computation at its first chunk until the server has seen the
disconnect (so no timing window decides the outcome), then count the chunks computed."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import uvicorn
from api_bodies import SIMULATE_5R
from conftest import free_port, wait_for

import robots
from app.api import create_app
from app.api.routers import dynamics as dynamics_router
from app.api.routers import robots as robots_router
from app.settings import Settings
from kinematics.cancel import Cancelled, cancel_requested

#: longest wait for the server to see the disconnect (a failure, not a timing target)
SEEN = 30.0


@pytest.fixture(scope="module")
def port() -> Iterator[int]:
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(create_app(Settings()), host="127.0.0.1", port=port, log_level="warning")
    )
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    assert wait_for(lambda: server.started, timeout=30)
    yield port
    server.should_exit = True
    thread.join(timeout=10)


def _send(port: int, path: str, body: dict[str, Any]) -> socket.socket:
    """Send a POST and return the open socket (the caller closes it: a disconnect)."""
    data = json.dumps(body).encode()
    s = socket.create_connection(("127.0.0.1", port))
    head = (
        f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(data)}\r\n\r\n"
    )
    s.sendall(head.encode() + data)
    return s


def _hold_until_cancelled(seen: threading.Event) -> None:
    """Wait in the worker thread until the server has seen the disconnect."""
    wait_for(cancel_requested, timeout=SEEN)
    if cancel_requested():
        seen.set()


def _held_fk(
    monkeypatch: pytest.MonkeyPatch, robot: Any, counted: Callable[[Any], bool] = lambda q: True
) -> tuple[list[int], threading.Event]:
    """Count the robot's FK calls on ``counted`` joints (their rows) and hold the first one
    until the server has seen the disconnect; returns the counts and the "seen" event."""
    fk = type(robot).fk
    calls: list[int] = []
    seen = threading.Event()

    def counting_fk(self: Any, g: Any, q: Any) -> Any:
        if counted(q):
            calls.append(len(q))
            if len(calls) == 1:
                _hold_until_cancelled(seen)
        return fk(self, g, q)

    monkeypatch.setattr(type(robot), "fk", counting_fk)
    return calls, seen


def _stops_at(monkeypatch: pytest.MonkeyPatch, module: Any) -> threading.Event:
    """An event set when ``module.checkpoint`` stops the computation (raises Cancelled)."""
    checkpoint = module.checkpoint
    stopped = threading.Event()

    def watched_checkpoint() -> None:
        try:
            checkpoint()
        except Cancelled:
            stopped.set()
            raise

    monkeypatch.setattr(module, "checkpoint", watched_checkpoint)
    return stopped


def _disconnect_once_started(port: int, path: str, body: dict[str, Any], started: Callable[[], bool]) -> None:
    """POST ``body`` to ``path`` and close the socket once ``started()`` (the held point)."""
    s = _send(port, path, body)
    assert wait_for(started, timeout=SEEN)
    s.close()


def test_a_disconnect_stops_an_fk_batch(port: int, monkeypatch: pytest.MonkeyPatch) -> None:
    stewart = robots.get("stewart")
    calls, seen = _held_fk(monkeypatch, stewart)
    stopped = _stops_at(monkeypatch, robots_router)
    rows = stewart.max_fk_batch
    home = stewart.home(stewart.default_geometry)
    joints = {n: [float(v)] * rows for n, v in zip(stewart.joint_names, home, strict=True)}
    _disconnect_once_started(port, "/api/v1/robots/stewart/fk", {"joints": joints}, lambda: len(calls) >= 1)
    assert wait_for(stopped.is_set, timeout=SEEN), "the batch did not stop at its next checkpoint"
    assert seen.is_set()
    chunks = -(-rows // max(1, rows // robots_router.FK_CHUNKS))
    # one chunk computed (the held one), then the checkpoint stopped the other chunks
    assert len(calls) == 1 < chunks, calls


def test_a_disconnect_stops_a_simulation(port: int, monkeypatch: pytest.MonkeyPatch) -> None:
    seen, reached = threading.Event(), threading.Event()
    runs: list[Any] = []
    trajectory_json: Callable[..., Any] = dynamics_router.trajectory_json

    def held_cancel() -> bool:
        reached.set()
        _hold_until_cancelled(seen)
        return cancel_requested()

    def recorded(robot: Any, run: Any) -> Any:
        runs.append(run)
        return trajectory_json(robot, run)

    monkeypatch.setattr(dynamics_router, "cancel_requested", held_cancel)
    monkeypatch.setattr(dynamics_router, "trajectory_json", recorded)
    body = {**SIMULATE_5R, "duration": 19.0, "dt": 1e-3}
    _disconnect_once_started(port, "/api/v1/robots/5r/simulate", body, reached.is_set)
    assert wait_for(lambda: bool(runs), timeout=SEEN)
    assert seen.is_set()
    run = runs[0]
    assert run.stopped == "cancelled"
    # stopped at its first cancellation check, CHUNK_STEPS steps in
    assert run.trajectory.steps < run.steps_planned, (run.trajectory.steps, run.steps_planned)


def test_the_server_answers_after_the_disconnects(port: int) -> None:
    s = _send(port, "/api/v1/robots/5r/fk", {"joints": {"theta1": 0.0, "theta2": 3.0}})
    reply = s.recv(65536).decode()
    s.close()
    assert reply.startswith("HTTP/1.1 200"), reply[:200]


def test_a_disconnect_stops_a_plan_on_a_cold_lattice(port: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """The planning grid's FK runs in GRID_FK_CHUNKS batches: held at the first one until
    the disconnect is seen, the plan stops at the next checkpoint (the A* search, compiled,
    reads a stop flag instead: tests/kinematics/test_planning.py)."""
    from robots import _planning

    fivebar = robots.get("5r")
    # a batch of the grid, not an endpoint
    grid_calls, seen = _held_fk(monkeypatch, fivebar, lambda q: getattr(q, "ndim", 1) == 2 and len(q) > 2)
    stopped = _stops_at(monkeypatch, _planning)
    home = fivebar.home(fivebar.default_geometry)
    names = fivebar.joint_names
    body = {
        "start": {"joints": dict(zip(names, map(float, home), strict=True))},
        "goal": {"joints": dict(zip(names, map(float, home + 0.05), strict=True))},
        "planner": "astar",
        "grid": 37,  # a lattice no other test plans (cold: not in the grid cache)
    }
    _disconnect_once_started(port, "/api/v1/robots/5r/plan", body, lambda: len(grid_calls) >= 1)
    assert wait_for(stopped.is_set, timeout=SEEN), "the plan did not stop at its next checkpoint"
    assert seen.is_set()
    assert len(grid_calls) == 1 < _planning.GRID_FK_CHUNKS, grid_calls
