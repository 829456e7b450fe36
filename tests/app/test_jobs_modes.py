"""What workspace a robot offers, and the box search of IK-based workspaces."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from app import jobs as J
from kinematics import FieldError

STEWART = {
    "type": "constant-orientation",
    "constraint": "solve",
    "orientation": {"alpha": 0.0, "beta": 0.0, "gamma": -0.5},
    "collisions": True,
}


def test_modes_offer_only_what_the_robot_computes():
    assert J.workspace_modes("stewart") == [("constant-orientation", "solve")]  # no FK sampling
    assert J.workspace_modes("2rpr-pr") == [("reachable", "")]
    assert J.workspace_modes("3rrr") == [
        ("reachable", ""),
        ("constant-orientation", "inequalities"),
        ("constant-orientation", "solve"),
    ]


def test_stewart_solve_box_is_found_by_ik_sampling_around_the_robot():
    with pytest.raises(FieldError) as err:  # no FK sampling and no hint where to look
        J.suggest_box("stewart", STEWART)
    assert err.value.field == "constraint"
    box = J.suggest_box("stewart", STEWART, samples=4000, around=([0.0, 0.0, 0.74], 1.4))
    lo, hi = np.array(box["min"]), np.array(box["max"])
    home = np.array([0.0, 0.0, 0.74])  # the home pose of table 7.2 (z of the platform)
    assert np.all(lo < home) and np.all(home < hi)
    assert np.all(hi - lo < 2.0) and lo[2] > 0.3  # tighter than the 2.8 m search cube, above the base


def test_submission_sets_the_deadline_from_the_request():
    body = {
        **STEWART,
        "method": "gg",
        "time_budget_s": 5.0,
        "box": {"min": [-0.3, -0.3, 0.6], "max": [0.3, 0.3, 0.9], "cells": [8, 8, 8]},
    }
    plan = J.plan_workspace("stewart", body)
    assert plan.deadline is None and plan.time_budget_s == 5.0

    class Recorder(J.JobManager):
        sent: list[object]

        def start(self) -> None:  # no cluster: record what would be sent
            self.client = type("C", (), {"submit": lambda _s, fn, p, *a, **k: self.sent.append(p)})()

    m = Recorder()
    m.sent = []
    t0 = time.time()
    m.submit(plan)
    (sent,) = m.sent
    assert t0 <= sent.deadline - 5.0 <= time.time()
    fixed = dataclasses.replace(plan, deadline=t0 + 1.0)  # the lab's click + budget is kept
    m.submit(fixed)
    assert m.sent[-1].deadline == t0 + 1.0
