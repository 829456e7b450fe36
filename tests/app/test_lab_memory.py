"""Nothing of a tab outlives it: after its websocket closes, the session, its panels and
viser's client handle are garbage (weak references die), for a tab that switched robot too;
and the handles of one viser props class share one type-hint table."""

from __future__ import annotations

import gc
import weakref

from _viser_client import RawTab
from conftest import wait_for

from app.lab import viser_hints


def test_closed_tabs_leave_no_session_panel_or_client_behind(lab):
    tabs = [RawTab(lab.port) for _ in range(2)]
    refs: list[weakref.ref[object]] = []
    try:
        assert wait_for(lambda: len(lab.sessions) == 2, 60)
        first = {cid: s for cid, s in lab.sessions.items()}
        s = first[min(first)]
        refs.append(weakref.ref(s))  # the session a robot switch replaces
        lab.switch_robot(s.client, "3rpr")
        assert wait_for(lambda: sorted(s.robot.kind for s in lab.sessions.values()) == ["2rpr-pr", "3rpr"])
        for s in lab.sessions.values():
            refs += [weakref.ref(s), weakref.ref(s.client), *(weakref.ref(p) for p in s.panels)]
        del first, s
    finally:
        for t in tabs:
            t.close()
    assert wait_for(lambda: not lab.sessions, 30)

    def all_gone() -> bool:
        gc.collect()
        return all(r() is None for r in refs)

    assert wait_for(all_gone, 20, interval=0.5), [type(r()).__name__ for r in refs if r() is not None]
    assert len(refs) > 1 + 2 * 2  # the panels were there to check


def test_handles_of_one_props_class_share_their_type_hints(lab):
    viser_hints.install()
    a = lab.server.scene.add_icosphere("/hints/a", radius=0.1)
    b = lab.server.scene.add_icosphere("/hints/b", radius=0.2)
    try:
        assert a._prop_hints is b._prop_hints and "radius" in a._prop_hints
        b.radius = 0.3  # the shared table still casts and sends assignments
        assert b.radius == 0.3
    finally:
        a.remove()
        b.remove()


def test_a_class_leaving_is_collected_once_after_its_last_tab(lab):
    """The sessions of closed tabs are freed by the server's one collection after the last
    close (automatic collection is off here: only the server's own can free the cycles)."""
    tabs = [RawTab(lab.port) for _ in range(3)]
    assert wait_for(lambda: len(lab.sessions) == 3 and all(s.panels for s in lab.sessions.values()), 60)
    refs = [weakref.ref(s) for s in lab.sessions.values()]
    runs = lab._reclaim.runs
    gc.collect()
    gc.disable()
    try:
        for t in tabs:
            t.close()
        assert wait_for(lambda: not lab.sessions, 30)
        assert wait_for(lambda: lab._reclaim.runs > runs, 10)
        assert lab._reclaim.runs == runs + 1  # three closes, one collection
        assert all(r() is None for r in refs), "a closed session outlived the collection"
    finally:
        gc.enable()
