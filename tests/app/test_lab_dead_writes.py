"""No GUI write lands on a closed tab: slider moves and a robot switch racing the tab's
close (raw tabs) queue nothing on the gone connection (viser warns "Queued a ... on a
closed connection" for such a write)."""

from __future__ import annotations

import warnings

from _viser_client import RawTab, raw_tab_on
from conftest import wait_for


def _dead_writes(caught: list[warnings.WarningMessage]) -> list[str]:
    return sorted({str(w.message)[:60] for w in caught if "closed connection" in str(w.message)})


def test_slider_moves_and_a_switch_racing_the_close_write_nothing_to_the_gone_tab(lab):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        moves = 0
        for i in range(6):
            tab = RawTab(lab.port)
            assert wait_for(lambda: len(lab.sessions) == 1, 60)
            (s,) = lab.sessions.values()
            slider = s.joint_sliders[0]
            lo, hi = float(slider.min), float(slider.max)
            robot = tab.wait_dropdown("Robot")
            assert robot is not None
            for k in range(30):  # a burst of moves, the last ones still queued at the close
                tab.set_gui_value(slider._impl.uuid, lo + (hi - lo) * ((k * 7 + i) % 30) / 30)
                moves += 1
            if i % 2:
                tab.set_gui_value(robot, "5r")  # a switch racing the close too
            tab.close()
            assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
    assert moves == 180
    assert _dead_writes(caught) == []


def test_a_playback_under_way_stops_at_the_tabs_close_and_writes_nothing_after(lab):
    from app.lab.panels.threerpr import ThreeRPRPanel

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tab, s = raw_tab_on(lab, "3rpr")
        (panel,) = [p for p in s.panels if isinstance(p, ThreeRPRPanel)]
        play = panel.t0  # 240 steps over 8 s
        play.start()
        assert wait_for(lambda: float(play.progress.value) > 5.0, 30)
        tab.close()
        assert wait_for(lambda: not play.running, 20)  # ended by the guard, not by the path's end
        assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
    assert float(play.progress.value) < 100.0
    assert _dead_writes(caught) == []


def test_workspace_jobs_under_way_at_the_close_draw_nothing_after_it(lab):
    """The Delta and Stewart workspace slices and the 3RPR joint space compute for 0.1-1 s:
    a tab closed meanwhile gets none of their drawing."""
    from app.lab.panels.delta import DeltaPanel
    from app.lab.panels.stewart import StewartPanel
    from app.lab.panels.threerpr import ThreeRPRPanel

    panels = {"delta": DeltaPanel, "stewart": StewartPanel, "3rpr": ThreeRPRPanel}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for kind, cls in panels.items():
            tab, s = raw_tab_on(lab, kind)
            (panel,) = [p for p in s.panels if isinstance(p, cls)]
            workers = [w for w in s.workers if w in vars(panel).values()]
            assert workers, kind
            for w in workers:
                w._board = None  # run even if its board is hidden
                w.request()
            tab.close()  # while the jobs compute
            assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
            for w in workers:  # the job under way ended (at its drawing), then the worker
                w._thread.join(30)
                assert not w._thread.is_alive(), kind
    assert _dead_writes(caught) == []


def test_job_panels_cancel_their_jobs_at_the_close_and_write_nothing_after(lab, lab_jobs):
    """A barrier job, a workspace job and a design sweep under way when the tab closes: the
    close cancels them all, and the panels' threads end at their next write (the tab's
    guard) without writing to the gone tab."""
    from app.lab.panels.barriers import BarriersPanel
    from app.lab.panels.workspace import WorkspacePanel

    lab.services["jobs"] = lab_jobs
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tab, s = raw_tab_on(lab, "3rrr")
        (barriers,) = [p for p in s.panels if isinstance(p, BarriersPanel)]
        (workspace,) = [p for p in s.panels if isinstance(p, WorkspacePanel)]
        barriers.nodes.value = 120  # minutes of work: only a cancel ends it in time
        barriers._start()
        workspace.budget.value = 60.0
        workspace._start([("run", "uniform", None)])
        workspace.sweep._start()
        started = lambda: barriers._job is not None and workspace._active and workspace.sweep.children  # noqa: E731
        assert wait_for(started, 60), (
            barriers._job,
            workspace._active,
            workspace.state.content,
            workspace.info.content,
            workspace.sweep.children,
            workspace.sweep.legend.content,
        )
        jobs = [barriers._job, *workspace._active, workspace.sweep.sweep_id]
        threads = [barriers._thread, workspace._thread, workspace.sweep._thread]
        tab.close()
        assert wait_for(lambda: not lab.sessions and not lab._tabs, 60)
        assert wait_for(lambda: all(lab_jobs.status(j)["status"] == "cancelled" for j in jobs), 30), [
            lab_jobs.status(j)["status"] for j in jobs
        ]
        for t in threads:
            t.join(10)
            assert not t.is_alive()
    assert _dead_writes(caught) == []
