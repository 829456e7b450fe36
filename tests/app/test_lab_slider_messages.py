"""What one slider move sends: with every plot hidden (the "Robot" view a tab opens on) a move
sends the robot, its ghosts, the solution table and the pose, and nothing to a board; what a
hidden plot skipped is drawn, at the current joints, once it is shown; the ghosts' balls
follow their modes; the assembly-mode menu follows the solutions' kinds. A raw tab; the moves
are the slider's handler called as viser calls it (``bench_slider_cpu.py`` does the same)."""

from __future__ import annotations

import collections

import numpy as np
import pytest
import viser
from _viser_client import RawTab
from conftest import free_port, switch_robot, wait_for
from viser.infra import _async_message_buffer as buffer

from app.lab.boards import TAG_STILL_PX, Board
from app.lab.guard import set_value
from app.lab.session.ghosts import _anchor

#: per robot: the nodes and widgets a move writes, each at most once (messages per move)
PER_MOVE = {
    "2rpr-pr": 11,  # 2 line nodes, joints, slider box, 3 ghost balls, ghost lines, table, 3 poses
    "5r": 8,  # 1 line node, joints, 1 ghost ball, ghost lines, 2 tables, 2 poses
    "3rpr": 12,  # 2 line nodes, joints, platform, 3 ghost balls, ghost lines, table, 3 poses
}


def _move(s, v: float) -> None:
    q = np.array([h.value for h in s.joint_sliders], dtype=float)
    q[0] = v
    _goto(s, q)


def _first_session(lab):
    """The session of the lab's one tab, once its panels are built."""
    assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()), 60)
    (s,) = lab.sessions.values()
    return s


@pytest.fixture
def tab_session(lab):
    """A raw tab's session (the lab's first robot), the tab closed after the test."""
    tab = RawTab(lab.port)
    try:
        yield _first_session(lab)
    finally:
        tab.close()


def _goto(s, q: np.ndarray) -> None:
    with s._syncing:  # the tab's message sets the values; then viser calls the handler
        for h, v in zip(s.joint_sliders, q, strict=True):
            h.value = float(v)
    s._on_joint_slider(None)


def _sweep(s, n: int) -> list[float]:
    lo, hi = s.robot.joint_limits(s.g)
    q0 = float(s.q[0])
    amp = 0.04 * (hi[0] - lo[0])
    return [q0 + amp * (k + 1) / n for k in range(n)]


def _pose_shown(s) -> bool:
    """The pose boxes (written on viser's event loop) show the drawn pose."""
    want = np.round(np.real(s.x), 4)
    got = np.array([h.value for h in s.pose_numbers])
    return bool(np.allclose(got, want, atol=0.51e-4))  # TypedBoxes' tolerance


@pytest.fixture
def queued(monkeypatch):
    """Every message viser queues, with the buffer it went to."""
    log: list[tuple[object, object]] = []
    push = buffer.AsyncMessageBuffer.push

    def recording(self, message):
        log.append((self, message))
        push(self, message)

    monkeypatch.setattr(buffer.AsyncMessageBuffer, "push", recording)
    return log


def _target(m: object) -> str:
    return str(getattr(m, "name", None) or getattr(m, "uuid", ""))


@pytest.mark.parametrize("kind", list(PER_MOVE))
def test_a_move_with_the_plots_hidden_sends_nothing_to_a_board(lab, queued, kind):
    tab = RawTab(lab.port)
    try:
        s = switch_robot(lab, tab, kind) if kind != "2rpr-pr" else _first_session(lab)
        assert not any(b.visible for b in s.boards.values())
        mine = s.client._websock_connection.get_message_buffer()
        values = _sweep(s, 6)
        _move(s, values[0])
        assert wait_for(lambda: _pose_shown(s), 20)
        queued.clear()
        for v in values[1:]:
            _move(s, v)
            assert wait_for(lambda: _pose_shown(s), 20)
        slider = s.joint_sliders[0]._impl.uuid  # the handler's own write above, not the move's
        sent = [m for b, m in queued if b is mine and _target(m) != slider]
        targets = [_target(m) for m in sent]
        assert not [t for t in targets if t.startswith("/boards/")], targets
        moves = len(values) - 1
        per_target = collections.Counter(targets)
        # each node or widget is written at most once a move; those written on every move
        # are the listed ones (the status line or the mode menu change now and then)
        assert max(per_target.values()) <= moves, per_target
        every = [t for t, n in per_target.items() if n == moves]
        assert len(every) <= PER_MOVE[kind], per_target
        # the robot moved each time: its joints were sent on every move
        assert per_target[f"{s._drawing.root}/joints"] == moves
    finally:
        tab.close()


def test_a_hidden_complex_plane_shows_the_current_solutions_when_shown(tab_session):
    s = tab_session
    board = s.boards["complex"]
    for v in _sweep(s, 5):
        _move(s, v)
    assert "pick/solutions" not in board._nodes
    with s.lock:
        set_value(s.view_dropdown, board.title)
        s._apply_view()
        phi = s.fk.pose[s.order, s.robot.pose_names.index("phi")]
        (panel,) = [p for p in s.panels if type(p).__name__ == "ComplexPlanePanel"]
        want = board.to_world(panel._uv(phi))[:, :2]
        got = np.asarray(board._nodes["pick/solutions"].points, dtype=float)[:, :2]
        np.testing.assert_allclose(got, want, atol=1e-5)
        tags = [
            board._label_text[k[len("label/") :]][0] for k in board._nodes if k.startswith("label/tag_sigma")
        ]
        assert sorted(tags) != [] and all(t.startswith("σ") for t in tags)
        # shown: a move now draws at once
        _move(s, float(s.q[0]) + 0.01)
        phi = s.fk.pose[s.order, s.robot.pose_names.index("phi")]
        got = np.asarray(board._nodes["pick/solutions"].points, dtype=float)[:, :2]
        np.testing.assert_allclose(got, board.to_world(panel._uv(phi))[:, :2], atol=1e-5)


def test_a_hidden_5r_real_plane_shows_the_current_circles_when_shown(lab):
    tab = RawTab(lab.port)
    try:
        s = switch_robot(lab, tab, "5r")
        board = s.boards["real"]
        for v in _sweep(s, 5):
            _move(s, v)
        assert "curve/circle1" not in board._nodes  # hidden: not computed, not drawn
        with s.lock:
            set_value(s.view_dropdown, board.title)
            s._apply_view()
            rp = s.robot.real_plane(s.g, s.q)
            got = np.asarray(board._nodes["curve/circle1"].points, dtype=float)
            first = np.concatenate([np.asarray(c, dtype=float) for c in rp.first])
            # every drawn segment starts on the circle of P about B1 at the current joints
            d = np.abs(got[:, 0, None, :2] - board.to_world(first)[None, :, :2]).sum(axis=-1).min(axis=1)
            assert d.max() < 1e-5
            b1 = np.asarray(board._nodes["marker/B1"].position, dtype=float)
            np.testing.assert_allclose(b1[:2], board.to_world(np.asarray(rp.points["B1"]))[:2], atol=1e-6)
    finally:
        tab.close()


def test_ghost_balls_move_with_their_modes(tab_session):
    s = tab_session
    before = None
    for v in _sweep(s, 4):
        _move(s, v)
        with s.lock:
            labels = [lab_ for lab_ in s.real_labels if lab_ != s.selected]
            assert len(labels) >= 1
            now = []
            for i, lab_ in enumerate(labels):
                prims = s.robot.scene(s.g, s.q, np.real(s.fk.pose[s.order[lab_]]))
                h = s._ghost_handles[i]
                assert h.visible and s._ghost_labels[i] == lab_
                np.testing.assert_allclose(h.position, _anchor(prims), atol=1e-9)
                now.append(np.array(h.position))
            if before is not None and len(before) == len(now):
                assert max(np.abs(a - b).max() for a, b in zip(before, now, strict=True)) > 1e-6
            before = now


def test_the_mode_menu_follows_the_solutions_kinds(tab_session):
    """The menu's labels are remembered while the solutions keep their kinds: a move into the
    region with another number of real modes must change them."""
    s = tab_session
    lo, hi = s.robot.joint_limits(s.g)
    counts: dict[int, np.ndarray] = {}
    for a in np.linspace(lo[0], hi[0], 13)[1:-1]:
        for b in np.linspace(lo[1], hi[1], 13)[1:-1]:
            q = np.round(np.array([a, b]), 3)
            counts.setdefault(int(s.robot.fk(s.g, q).real.sum()), q)
    assert len(counts) >= 2, counts
    seen = set()
    for q in counts.values():
        _goto(s, q)
        with s.lock:
            want = tuple(s.solution_label(i) for i in range(s.fk.count))
            assert tuple(s.mode_dropdown.options) == want
            seen.add(want)
    assert len(seen) == len(counts)


def test_a_reclaim_waits_for_the_last_open_tab(lab):
    """Closing one of two tabs collects nothing (the other tab would stall under the full
    collection); closing the last one collects once."""
    tabs = [RawTab(lab.port) for _ in range(2)]
    try:
        assert wait_for(lambda: len(lab.sessions) == 2 and all(s.panels for s in lab.sessions.values()), 60)
        lab._reclaim.delay_s = 0.2
        runs, skipped = lab._reclaim.runs, lab._reclaim.skipped
        tabs[0].close()
        assert wait_for(lambda: lab._reclaim.skipped > skipped, 10)
        assert lab._reclaim.runs == runs
        tabs[1].close()
        assert wait_for(lambda: lab._reclaim.runs > runs, 10)
        assert lab._reclaim.runs == runs + 1
    finally:
        for t in tabs:
            t.close()


def test_point_tags_are_laid_out_again_only_when_a_point_moved_more_than_a_pixel():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        b = Board(server.scene, "t", 2.0, (0.0, 1.0), (0.0, 1.0), title="T", xlabel="x", ylabel="y")
        px_per_unit = b.size / b._px  # one data unit in screen pixels
        uv = np.array([[0.3, 0.3], [0.6, 0.6]])
        b.point_labels("s", uv, ["σ1", "σ2"])
        first = np.array(b._nodes["label/tag_s_0"].position)
        b.point_labels("s", uv + 0.5 * TAG_STILL_PX / px_per_unit, ["σ1", "σ2"])
        np.testing.assert_array_equal(b._nodes["label/tag_s_0"].position, first)  # kept
        b.point_labels("s", uv + 5 * TAG_STILL_PX / px_per_unit, ["σ1", "σ2"])
        moved = np.array(b._nodes["label/tag_s_0"].position)
        np.testing.assert_allclose(moved[:2] - first[:2], 5 * TAG_STILL_PX * b._px, atol=1e-9)
        b.point_labels("s", uv + 5 * TAG_STILL_PX / px_per_unit, ["σ2", "σ1"])  # new texts
        assert b._label_text["tag_s_0"][0] == "σ2"
    finally:
        server.stop()
