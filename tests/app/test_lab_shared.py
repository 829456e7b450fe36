"""Analyses shared by the tabs of a process: the Taylor panel's default analysis is computed
once however many tabs open on the same design, and concurrent requests wait for one
computation."""

from __future__ import annotations

import threading
import time

from _viser_client import RawTab
from conftest import wait_for

import robots
from app.lab import shared
from app.lab.panels.taylor import TaylorPanel
from app.lab.shared import SharedResults, design_key


def test_concurrent_requests_compute_once_and_failures_are_not_cached():
    cache: SharedResults[int] = SharedResults(max_entries=2)
    calls = []

    def slow() -> int:
        calls.append(1)
        time.sleep(0.2)
        return 42

    out: list[int] = []
    threads = [threading.Thread(target=lambda: out.append(cache.get("k", slow))) for _ in range(5)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out == [42] * 5 and len(calls) == 1 and cache.computed == 1

    def broken() -> int:
        raise ValueError("no")

    for _ in range(2):
        try:
            cache.get("bad", broken)
        except ValueError:
            pass
        else:
            raise AssertionError("the error must reach the caller")
    assert len(cache) == 1
    cache.get("a", lambda: 1)
    cache.get("b", lambda: 2)
    assert len(cache) == 2 and cache.get("k", lambda: 0) == 0  # "k", least recently used, went


def test_design_keys_tell_geometries_and_requests_apart():
    r = robots.get("3rpr")
    g = r.default_geometry
    g2 = r.geometry({**robots.geometry_to_dict(g), "l2": robots.geometry_to_dict(g)["l2"] * 1.01})
    body = {"point": "x", "span": [0.1]}
    assert design_key("3rpr", g, body) == design_key("3rpr", r.default_geometry, dict(body))
    assert design_key("3rpr", g, body) != design_key("3rpr", g2, body)
    assert design_key("3rpr", g, body) != design_key("3rpr", g, {**body, "span": [0.2]})
    assert design_key("3rpr", g, body) != design_key("2rpr-pr", g, body)
    stewart = robots.get("stewart")  # a geometry holding arrays
    assert "rho_min" in design_key("stewart", stewart.default_geometry, {})


def test_four_tabs_on_one_design_pay_the_taylor_analysis_once(lab, monkeypatch):
    robot = robots.get("2rpr-pr")
    calls = []
    analyse = robot.taylor_stability

    def counted(g, body):
        calls.append(body["samples"])
        return analyse(g, body)

    monkeypatch.setattr(robot, "taylor_stability", counted)
    shared.TAYLOR.clear()
    tabs = [RawTab(lab.port) for _ in range(4)]
    try:

        def panels() -> list[TaylorPanel]:
            return [p for s in lab.sessions.values() for p in s.panels if isinstance(p, TaylorPanel)]

        assert wait_for(lambda: len(panels()) == 4 and all(p.data is not None for p in panels()), 60)
        assert all(p.worker.wait_idle(30) for p in panels())
        # one sign map and one perturbation (the start at three times the probe), not 4 x 2
        assert sorted(calls) == [3, 31], calls
        assert len({id(p.data) for p in panels()}) == 1  # the same result object in every tab
    finally:
        for t in tabs:
            t.close()
