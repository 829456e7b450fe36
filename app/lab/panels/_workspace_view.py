"""What the workspace panel and the design sweep share: the tab's job manager, watching jobs
with one progress bar, and drawing a workspace's points (a board for 2D, a cloud for 3D).

No maths: the points come from :class:`kinematics.workspace.WorkspaceResult` methods, the
board's ranges and labels from the result's grid and the plan's axes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from app import jobs as J

if TYPE_CHECKING:
    import viser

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
    progress: viser.GuiProgressBarHandle,
    closed: Callable[[], bool],
    interval: float = 0.25,
) -> list[dict[str, Any]]:
    """Poll jobs ``ids`` until all are finished (or ``closed()``), showing their mean progress
    in percent on ``progress``; returns their last status JSON, in order."""
    while True:
        states = [manager.status(j) for j in ids]
        progress.value = 100.0 * float(np.mean([st["progress"] for st in states]))
        if closed() or all(st["status"] in FINISHED for st in states):
            return states
        time.sleep(interval)


def workspace_board(session: Session, name: str, title: str, res: Any, plan: Any) -> Board:
    """The board ``name`` spanning the box of a 2D workspace result, axes named by the plan."""
    (x0, y0), (x1, y1) = res.grid.lo, res.grid.hi
    board = session.board(
        name, xrange=(x0, x1), yrange=(y0, y1), title=title, xlabel=plan.axes[0], ylabel=plan.axes[1]
    )
    board.set_ranges((x0, x1), (y0, y1))
    return board


def add_cloud(
    scene: viser.SceneApi,
    path: str,
    res: Any,
    pts: np.ndarray,
    color: tuple[int, int, int],
    offset: Sequence[float] = (0.0, 0.0, 0.0),
) -> viser.PointCloudHandle:
    """A 3D workspace's points as one cloud node, dots sized by the result's cells."""
    return scene.add_point_cloud(
        path,
        (pts + np.asarray(offset, dtype=np.float32)).astype(np.float32),
        np.broadcast_to(np.array(color, dtype=np.uint8), (len(pts), 3)).copy(),
        point_size=float(np.min(res.grid.cell_size)) * 0.6,
        precision="float32",
    )
