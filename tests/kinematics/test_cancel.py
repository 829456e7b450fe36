"""Cooperative cancellation: a checkpoint raises only inside ``cancellable`` once its stop
function says so, and the stop function does not outlive the block."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import robots
from kinematics.cancel import Cancelled, cancel_requested, cancellable, checkpoint
from robots.hyrecro import HyReCRo


def test_a_checkpoint_outside_cancellable_never_raises() -> None:
    checkpoint()
    assert cancel_requested() is False


def test_a_checkpoint_raises_once_the_caller_asks() -> None:
    stop = threading.Event()
    with cancellable(stop.is_set):
        checkpoint()
        stop.set()
        with pytest.raises(Cancelled):
            checkpoint()
    checkpoint()  # the stop function went with the block


def test_the_stop_function_is_per_thread_context() -> None:
    seen: list[bool] = []
    with cancellable(lambda: True):
        t = threading.Thread(target=lambda: seen.append(cancel_requested()))
        t.start()
        t.join()
        assert cancel_requested()
    assert seen == [False]


def test_hyrecro_collision_free_region_stops_between_branches() -> None:
    hy = robots.get("hyrecro")
    assert isinstance(hy, HyReCRo)
    g = hy.default_geometry
    T = np.eye(4)
    T[0, 3] = 40.0
    with cancellable(lambda: True), pytest.raises(Cancelled):
        hy.feasible_region_collision_free(g, T, 50, 0)
    # R33^2 = 1 (Case 2): two branches, computed when nobody cancels
    regions = hy.feasible_region_collision_free(g, T, 50, 0)
    assert len(regions) == 2 and sum(len(r.points) for r in regions) > 0
