"""A hidden board sends nothing and a hidden board's worker computes nothing; both catch up
with the latest state when the board is shown. A board's point tags never overlap."""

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


def _boxes(places):
    from app.lab.boards import TAG_CHAR_W, TAG_H

    out = []
    for p in places:
        w = TAG_CHAR_W * len(p.text)
        x0 = p.corner[0] if p.anchor == "bottom-left" else p.corner[0] - w
        out.append((x0, p.corner[1], x0 + w, p.corner[1] + TAG_H))
    return out


def test_point_tags_of_a_cluster_do_not_overlap_and_coincident_points_share_one():
    from app.lab.boards import layout_tags

    # the Stewart's complex plane: six clusters of seven solutions 5-10 px apart
    centres = np.array([[200.0 + 120 * np.cos(a), 200 + 120 * np.sin(a)] for a in np.arange(6) * np.pi / 3])
    spread = np.array([[9.0 * (k % 3), 5.0 * k] for k in range(7)])
    pts = np.concatenate([c + spread for c in centres])
    pts = np.concatenate([pts, pts[:2] + 0.5])  # two points on top of earlier ones
    texts = [f"σ{i + 1}" for i in range(len(pts))]
    places = layout_tags(pts, texts)
    assert [p.text for p in places if " " in p.text] == ["σ1 σ43", "σ2 σ44"]
    assert len(places) == len(pts) - 2
    boxes = _boxes(places)
    for i, a in enumerate(boxes):
        for b in boxes[:i]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)
    # every tag stays beside its cluster, and the first tag takes the place right of its point
    assert places[0].corner[0] > pts[0, 0] and not places[0].pushed
    for p in places:
        assert np.hypot(*(np.array(p.corner) - np.array(p.point))) < 9 * 11.0 + 100
    # a long tag near the board's right edge goes to the left of its point
    (edge,) = layout_tags(np.array([[380.0, 200.0]]), ["σ17 σ19 σ23"], frame=400.0)
    assert edge.anchor == "bottom-right" and edge.corner[0] < 380.0
    # six points in one place: one short tag
    (pile,) = layout_tags(np.full((6, 2), 50.0), [f"σ{i}" for i in (17, 19, 23, 27, 34, 35)])
    assert pile.text == "σ17 σ19 +4"
    # a lone point's tag is right of it, just above (not pushed: no leader line)
    (lone,) = layout_tags(np.array([[10.0, 10.0]]), ["σ1"])
    assert lone.corner == (16.0, 16.0) and lone.anchor == "bottom-left" and not lone.pushed
