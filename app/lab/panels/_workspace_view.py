"""What the workspace panel and the design sweep share: the tab's job manager, watching jobs
with one progress bar and a percentage/ETA line, and drawing a workspace (a board for 2D; a
translucent boundary surface or a point cloud for 3D).

No maths: the points and the surface come from :class:`kinematics.workspace.WorkspaceResult`
and :mod:`kinematics.workspace_views`, the board's ranges and labels from the result's grid
and the plan's axes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from app import jobs as J
from app.lab.guard import TabAlive, set_progress
from kinematics.workspace_views import boundary_surface

if TYPE_CHECKING:
    import viser
    from viser._gui_handles import GuiProgressBarHandle

    from app.lab.boards import Board
    from app.lab.session import Session

#: job states after which nothing changes any more
FINISHED = ("done", "failed", "cancelled")


def jobs_for(session: Session) -> J.JobManager:
    """The shared job manager (``session.app.services["jobs"]``); a lab without the REST API
    gets one in-process cluster for all its tabs."""
    services = session.app.services if session.app is not None else {}
    if "jobs" not in services:
        services.setdefault("jobs", J.JobManager(n_workers=2, processes=False))
    return services["jobs"]


def watch(
    manager: J.JobManager,
    ids: Sequence[str],
    progress: GuiProgressBarHandle,
    alive: TabAlive,
    interval: float = 0.25,
    on_tick: Callable[[float], None] | None = None,
) -> list[dict[str, Any]]:
    """Poll jobs ``ids`` until all are finished, showing their mean progress in percent on
    ``progress`` (and passing the fraction to ``on_tick``) under the tab's guard ``alive``;
    returns their last status JSON, in order. Raises :class:`app.lab.guard.TabClosed` once
    the tab has gone (the panel's ``close`` cancels the jobs)."""
    while True:
        states = [manager.status(j) for j in ids]
        fraction = float(np.mean([st["progress"] for st in states]))
        with alive.drawing():
            set_progress(progress, 100.0 * fraction)
            if on_tick is not None:
                on_tick(fraction)
        if all(st["status"] in FINISHED for st in states):
            return states
        time.sleep(interval)


def progress_text(fraction: float, elapsed_s: float, left_by_budget_s: float | None) -> str:
    """``"42 % · about 3 s left"``: the time left is the smaller of what the budget leaves
    and what the progress so far predicts."""
    left = [] if left_by_budget_s is None else [max(0.0, left_by_budget_s)]
    if fraction > 0.02:
        left.append(elapsed_s * (1.0 - fraction) / fraction)
    eta = f" · about {min(left):.0f} s left" if left else ""
    return f"**{100.0 * fraction:.0f} %**{eta} · {elapsed_s:.1f} s since the click"


def workspace_board(
    session: Session, name: str, title: str, res: Any, plan: Any, units: Sequence[str] = ("", "")
) -> Board:
    """The board ``name`` spanning the box of a 2D workspace result, axes named by the plan
    (with ``units``)."""
    (x0, y0), (x1, y1) = res.grid.lo, res.grid.hi
    xlabel, ylabel = (f"{a} [{u}]" if u else a for a, u in zip(plan.axes, units, strict=False))
    board = session.board(name, xrange=(x0, x1), yrange=(y0, y1), title=title, xlabel=xlabel, ylabel=ylabel)
    board.set_ranges((x0, x1), (y0, y1))
    return board


def add_cloud(
    scene: viser.SceneApi,
    path: str,
    res: Any,
    pts: np.ndarray,
    color: tuple[int, int, int],
    offset: Sequence[float] = (0.0, 0.0, 0.0),
    size: float = 1.0,
) -> viser.PointCloudHandle | None:
    """A 3D workspace's points as one cloud node, dots ``size`` x 0.6 cells wide; None for
    no points (the client refuses an empty cloud)."""
    if len(pts) == 0:
        return None
    return scene.add_point_cloud(
        path,
        (pts + np.asarray(offset, dtype=np.float32)).astype(np.float32),
        np.broadcast_to(np.array(color, dtype=np.uint8), (len(pts), 3)).copy(),
        point_size=float(np.min(res.grid.cell_size)) * 0.6 * size,
        precision="float32",
    )


def add_surface(
    scene: viser.SceneApi,
    path: str,
    res: Any,
    color: tuple[int, int, int],
    opacity: float,
    offset: Sequence[float] = (0.0, 0.0, 0.0),
) -> viser.MeshHandle | None:
    """A 3D workspace as its translucent boundary surface (both sides lit, so the robot
    inside stays visible); None when no cell was reached."""
    verts, faces = boundary_surface(res)
    if len(faces) == 0:
        return None
    return scene.add_mesh_simple(
        path,
        verts + np.asarray(offset, dtype=np.float32),
        faces,
        color=color,
        opacity=float(opacity),
        side="double",
        cast_shadow=False,
        receive_shadow=False,
    )
