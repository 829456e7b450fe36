"""The Barriers board of the 3RRR says what to do while it is still empty (a raw tab stands
in for the browser): the hint is centred on the board until a run has drawn the workspace,
and gone once the result is drawn."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for

from app import barriers as B
from app.lab.panels.barriers import HINT


@pytest.fixture()
def rrr_session() -> Iterator[object]:
    from app.lab.server import LabServer

    lab = LabServer("127.0.0.1", free_port(), kind="3rrr")
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()), 60)
        (s,) = lab.sessions.values()
        yield s
    finally:
        tab.close()
        lab.stop()


def test_empty_barriers_board_shows_the_hint_until_a_result_is_drawn(rrr_session) -> None:
    s = rrr_session
    panel = next(p for p in s.panels if type(p).__name__ == "BarriersPanel")
    board = s.boards["barriers"]
    assert board.note_lines == list(HINT) and "Run" in HINT[1]
    labels = [board._nodes[f"label/note{i}"] for i in range(len(HINT))]
    assert [h.text for h in labels] == list(HINT)
    assert all(h.visible for h in labels)
    # centred on the square, first line above the second
    local = np.array([h.position for h in labels])
    assert np.allclose(local[:, 0], board.size / 2)
    assert local[0, 1] > board.size / 2 > local[1, 1]
    # a (small) run drawn on the board removes the hint
    plan = B.plan_barriers("3rrr", B.lab_body("3rrr", 6, False))
    outcome = plan.run()
    board.visible = True  # drawn now, not when the view shows it
    panel._draw(plan, outcome)
    assert board.note_lines == []
    assert not any(h.visible for h in labels)
    assert "points/nodes" in board._nodes
