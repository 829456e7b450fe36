"""The Stewart collision model's cache of checked link pairs per design
(:func:`kinematics.stewart_collision.checked_pairs`) is shared by every tab's thread: threads
hammering it with more designs than it keeps get the right pairs, raise nothing, and leave
it within its bound; and it drops the design used least recently. The pre-test of
``colliding_pairs`` drops no colliding pair."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator

import numpy as np
import pytest

from kinematics import stewart_collision as C
from robots.stewart import Stewart

G = Stewart().default_geometry


@pytest.fixture
def small_cache(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """An empty cache of 3 designs (evictions on nearly every miss), restored afterwards."""
    monkeypatch.setattr(C, "_CHECKED", type(C._CHECKED)())
    monkeypatch.setattr(C, "_CHECKED_MAX", 3)
    yield


def _design(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Design ``k``: the default one with its base joints scaled; every 3rd has two
    platform joints in common (a pair that is not checked), so designs differ in pairs."""
    a, b = np.array(G.A, dtype=float) * (1.0 + 0.01 * k), np.array(G.B, dtype=float)
    if k % 3 == 0:
        b[1] = b[0]
    return a, b


def test_threads_hammering_the_cache_get_the_right_pairs_and_keep_it_bounded(small_cache: None) -> None:
    designs = [_design(k) for k in range(12)]
    expected = [C._checked_pairs(a, b, C.CollisionModel()) for a, b in designs]
    assert (1, 2) not in expected[0] and (1, 2) in expected[1]  # the designs do differ
    n_threads, rounds = 8, 1500
    start = threading.Barrier(n_threads)
    errors: list[BaseException] = []
    wrong: list[int] = []
    sizes: list[int] = []

    def hammer(t: int) -> None:
        try:
            start.wait(30)
            for r in range(rounds):
                k = (t * 5 + r) % len(designs)
                if C.checked_pairs(*designs[k]) != expected[k]:
                    wrong.append(k)
                with C._CHECKED_LOCK:  # between an insert and its eviction, the size is MAX + 1
                    sizes.append(len(C._CHECKED))
        except BaseException as exc:  # noqa: BLE001  (reported by the assert below)
            errors.append(exc)

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads between nearly every bytecode
    try:
        threads = [threading.Thread(target=hammer, args=(t,)) for t in range(n_threads)]
        for th in threads:
            th.start()
        for th in threads:
            th.join(120)
    finally:
        sys.setswitchinterval(old)
    assert not any(th.is_alive() for th in threads)
    assert errors == []
    assert wrong == []
    assert len(sizes) == n_threads * rounds
    assert max(sizes) <= C._CHECKED_MAX
    assert len(C._CHECKED) == C._CHECKED_MAX


def test_the_cache_drops_the_design_used_least_recently(small_cache: None) -> None:
    d = [_design(k) for k in range(4)]
    for k in range(3):
        C.checked_pairs(*d[k])
    C.checked_pairs(*d[0])  # design 0 used again: design 1 is now the oldest
    C.checked_pairs(*d[3])
    kept = [(a, b) for a, b, _m in C._CHECKED]  # the keys: (a, b) as bytes, the model
    assert kept == [(a.tobytes(), b.tobytes()) for a, b in (d[2], d[0], d[3])]
    pairs = C.checked_pairs(*d[0])
    pairs.append((9, 9))  # a caller's copy: the cached list is not changed
    assert C.checked_pairs(*d[0]) == C._checked_pairs(*d[0], C.CollisionModel())


def test_the_capsule_pre_test_clears_only_pairs_that_fcl_finds_apart() -> None:
    """``colliding_pairs`` (a vectorised capsule pre-test, then fcl) equals fcl asked about
    every checked pair, on poses where about half collide, for two designs (the table 7.2
    double ring, and a 6-3 one whose leg pairs differ)."""
    import fcl

    rng = np.random.default_rng(3)
    x0 = np.array([0.0, 0.0, 0.74, 0.0, 0.0, 0.5])
    X = x0 + rng.uniform(-1, 1, (400, 6)) * np.array([0.3, 0.3, 0.3, 0.6, 0.6, 0.9])
    for a, b in (_design(1), _design(3)):
        found = 0
        for x in X:
            shapes = C.link_shapes(a, b, x)
            objs = [fcl.CollisionObject(fcl.Cylinder(r, h), fcl.Transform(R, c)) for r, h, R, c in shapes]
            every = [
                (i, k)
                for i, k in C.checked_pairs(a, b)
                if fcl.collide(objs[i], objs[k], fcl.CollisionRequest(), fcl.CollisionResult()) > 0
            ]
            assert C.colliding_pairs(a, b, x) == every, x
            found += bool(every)
        assert 0.2 * len(X) < found < 0.9 * len(X)  # both outcomes occur
