"""Values typed into the IK tab's pose boxes are never replaced by the server: a burst typed
while the tab is still redrawing ends with every typed value in its box and the IK solved for
all of them, a value with more digits than the boxes show stays as typed, and a joint move
still shows the new pose in the boxes. A raw tab stands in for the browser (it sends the
same GUI messages, without viser's 50 ms client throttle)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
import pytest
from _viser_client import RawTab
from conftest import free_port, wait_for

from app.lab.session.controls import POSE_DIGITS


@pytest.fixture()
def stewart_tab() -> Iterator[tuple[RawTab, object]]:
    """A raw tab on a Stewart lab and its session."""
    from app.lab.server import LabServer

    lab = LabServer("127.0.0.1", free_port(), kind="stewart")
    tab = RawTab(lab.port)
    try:
        assert wait_for(lambda: lab.sessions and all(x.panels for x in lab.sessions.values()), 60)
        (s,) = lab.sessions.values()
        yield tab, s
    finally:
        tab.close()
        lab.stop()


def _settled(s, want: np.ndarray) -> bool:
    """Every edit read, the IK solved for ``want`` and the boxes showing it."""
    boxes = np.array([h.value for h in s.pose_numbers])
    return (
        not s.typed_pose.pending()
        and s.ik_x is not None
        and np.allclose(s.ik_x, want, atol=1e-12)
        and np.allclose(boxes, want, atol=1e-12)
    )


class _GatedPool:
    """The tab's callback pool with a gate: while closed, callbacks wait before they start
    (as on a loaded machine, where a pool thread can start long after its message)."""

    def __init__(self, pool: ThreadPoolExecutor) -> None:
        self.pool = pool
        self.open = threading.Event()
        self.open.set()

    def submit(self, fn: Callable[..., object], /, *args: object) -> Future[object]:
        def gated() -> object:
            assert self.open.wait(60)
            return fn(*args)

        return self.pool.submit(gated)


def test_values_typed_during_a_redraw_are_kept(stewart_tab, monkeypatch):
    tab, s = stewart_tab
    boxes = s.pose_numbers
    pool = _GatedPool(s.client.gui._thread_executor)
    monkeypatch.setattr(s.client.gui, "_thread_executor", pool)
    redraws = [0]
    s.on_change(lambda _changed: redraws.__setitem__(0, redraws[0] + 1))
    for k in range(2):
        want = np.array([0.01 * (k + 1), -0.02 * (k + 1), 0.71 + 0.01 * k, 0.05, 0.02, -0.48 + 0.02 * k])
        count = redraws[0]
        with s.lock:  # the tab is redrawing when x arrives; its callback starts at once
            tab.set_gui_value(boxes[0]._impl.uuid, float(want[0]))
            assert wait_for(lambda want=want: boxes[0].value == want[0])
            time.sleep(0.2)  # (the x callback is under way; no timing is asserted)
            pool.open.clear()  # the other values arrive, their callbacks start late
            for h, v in zip(boxes[1:], want[1:], strict=True):
                tab.set_gui_value(h._impl.uuid, float(v))
            assert wait_for(lambda want=want: np.array_equal([h.value for h in boxes], want))
        # the x callback solves and redraws; no write-back may replace the values typed since
        assert wait_for(lambda count=count: redraws[0] > count, 30)
        pool.open.set()
        assert wait_for(lambda want=want: _settled(s, want), 30), ([h.value for h in boxes], s.ik_x)
        # the robot drawn is at the typed pose (the FK's real mode nearest to it)
        assert np.allclose(np.real(s.x), want, atol=1e-6)


def test_digits_beyond_the_shown_ones_stay_as_typed(stewart_tab):
    tab, s = stewart_tab
    boxes = s.pose_numbers
    want = np.array([float(h.value) for h in boxes])
    want[0] = 0.012345  # six decimals; the boxes show the pose to POSE_DIGITS = 4
    assert round(want[0], POSE_DIGITS) != want[0]
    tab.set_gui_value(boxes[0]._impl.uuid, float(want[0]))
    assert wait_for(lambda want=want: _settled(s, want), 30), ([h.value for h in boxes], s.ik_x)
    # a joint move shows the new pose in the boxes, rounded to POSE_DIGITS
    slider = s.joint_sliders[0]
    tab.set_gui_value(slider._impl.uuid, round(float(slider.value) + 0.01, 3))
    assert wait_for(lambda: s.mode == "FK" and abs(s.q[0] - slider.value) < 1e-12, 30)
    x = np.round(np.real(s.x), POSE_DIGITS)
    assert not np.allclose(x, want, atol=1e-3)
    assert wait_for(lambda: np.array_equal([h.value for h in boxes], x), 30), ([h.value for h in boxes], x)
