"""A HyReCRo slider move re-sends the held foot's box only when that foot moved: dragging a
joint of the free leg leaves it in place (no message), attaching the other foot moves it."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for

from app.lab.panels.hyrecro import HyReCRoPanel
from app.lab.server import LabServer


@pytest.fixture(scope="module")
def hyrecro_tab() -> Iterator[tuple[Any, HyReCRoPanel, list[dict[str, Any]]]]:
    lab = LabServer("127.0.0.1", free_port(), kind="hyrecro")
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(s.panels for s in lab.sessions.values()), 60)
        s = next(iter(lab.sessions.values()))
        panel = next(p for p in s.panels if isinstance(p, HyReCRoPanel))
        added: list[dict[str, Any]] = []  # the held foot's box each time it is (re-)added
        add_box = s.client.scene.add_box

        def counting_add_box(name: str, **kwargs: Any) -> Any:
            if name == "/panels/hyrecro/fixed_foot":
                added.append(kwargs)
            return add_box(name, **kwargs)

        s.client.scene.add_box = counting_add_box  # type: ignore[method-assign,assignment]
        yield s, panel, added
    finally:
        tab.close()
        lab.stop()


def test_the_held_foot_is_sent_only_when_it_moves(hyrecro_tab):
    s, panel, added = hyrecro_tab
    assert panel.fixed == "A"
    q0 = s.q.copy()
    for k in range(5):  # leg B's first actuator: foot A (held) stays where it is
        q = q0.copy()
        q[4] += 0.5 * (k + 1)
        s.set_joints(q)
    assert not np.allclose(s.q, q0)
    assert added == []
    s.set_joints(q0)  # home: both feet on beam b1, foot B may attach
    assert panel.switch_foot()
    assert panel.fixed == "B" and len(added) == 1  # now foot B is held: its box is drawn
    T_B = panel.T_world_B
    assert np.allclose(added[0]["position"], T_B[:3, :3] @ np.array([0.0, 0.15 * s.g.p, 0.0]) + T_B[:3, 3])
    s.set_joints(q0 + np.eye(len(q0))[0] * 0.5)  # leg A moves: foot B stays held
    assert len(added) == 1
