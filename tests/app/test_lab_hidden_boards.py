"""A hidden board sends nothing and a hidden board's worker computes nothing; both catch up
with the latest state when the board is shown."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import viser
from conftest import free_port, wait_for

from app.lab.boards import Board
from app.lab.panels.blocks import Worker


@pytest.fixture
def scene():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield server.scene
    finally:
        server.stop()


def _board(scene) -> Board:
    return Board(scene, "t", 2.0, (0.0, 1.0), (0.0, 1.0), title="T", xlabel="x", ylabel="y")


def test_calls_on_a_hidden_board_are_made_when_it_is_shown_latest_last(scene):
    b = _board(scene)
    b.visible = False
    first = np.array([[0.1, 0.1], [0.9, 0.9]])
    latest = np.array([[0.2, 0.8], [0.8, 0.2]])
    b.curves("c", [first], (1, 2, 3))
    b.hide("curve/c")
    b.curves("c", [latest], (1, 2, 3))
    b.marker("m", (0.5, 0.5), (9, 9, 9))
    assert "curve/c" not in b._nodes and not any(k.startswith("marker") for k in b._nodes)
    b.visible = True
    node = b._nodes["curve/c"]
    np.testing.assert_allclose(np.asarray(node.points)[0], b.to_world(latest), atol=1e-6)
    assert node.visible  # the hide came before the latest draw, so it is shown
    b.hide("curve/c")  # shown: immediate
    assert not node.visible


def test_a_hidden_boards_worker_waits_until_shown_and_spaces_its_jobs(scene):
    b = _board(scene)
    b.visible = False
    runs: list[float] = []
    lock = threading.Lock()

    def job() -> None:
        with lock:
            runs.append(time.monotonic())

    w = Worker(job, lambda e: None, board=b, min_interval_s=0.3)
    try:
        for _ in range(5):
            w.request()
        time.sleep(0.3)
        assert runs == []
        b.visible = True
        assert wait_for(lambda: len(runs) == 1, 10)
        for _ in range(5):
            w.request()
        assert wait_for(lambda: len(runs) == 2, 10) and w.wait_idle(10)
        assert len(runs) == 2  # five requests during one interval: one more run
        assert runs[1] - runs[0] >= 0.3 - 1e-3
    finally:
        w.close()
