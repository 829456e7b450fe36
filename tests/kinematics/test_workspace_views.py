"""Drawable views of a workspace: the marching-cubes boundary of a ball of cells, the fig.
6.9 slice, equal-scale ranges; and the batch pacing that keeps a time budget."""

from __future__ import annotations

import time

import numpy as np
import pytest

from kinematics import workspace as W
from kinematics.workspace.database import _Pace
from kinematics.workspace_views import boundary_surface, fullest_layer, slice_cells, square_ranges

R = 0.6


def _ball(hole: bool = False) -> W.WorkspaceResult:
    """Reached cells: the ball |x| < R in a 24^3 grid over [-1, 1]^3 (optionally with an
    unreached cell at its centre, as a sparse sample leaves)."""
    grid = W.grid_from([-1.0] * 3, [1.0] * 3, [24] * 3)
    centres = grid.centers(np.arange(grid.size))
    counts = (np.linalg.norm(centres, axis=1) < R).astype(np.int64)
    if hole:
        counts[int(np.argmin(np.linalg.norm(centres, axis=1)))] = 0
    cells = np.flatnonzero(counts)
    return W.WorkspaceResult(
        grid=grid,
        points=centres[cells],
        joints=np.zeros((len(cells), 3)),
        cell=cells,
        counts=counts,
        samples=len(cells),
        generated=len(cells),
        seconds=0.0,
        method="test",
        status="done",
    )


def test_boundary_surface_of_a_ball_is_a_sphere():
    res = _ball(hole=True)
    v, f = boundary_surface(res)
    assert v.dtype == np.float32 and f.dtype == np.uint32 and len(f) > 500
    r = np.linalg.norm(v, axis=1)
    h = float(res.grid.cell_size[0])
    # one closed outer surface at the ball's radius: the interior hole was filled
    assert abs(float(np.median(r)) - R) < h and r.min() > R - 2 * h and r.max() < R + h
    assert f.max() < len(v)


def test_boundary_surface_refuses_2d_and_is_empty_without_cells():
    grid = W.grid_from([0.0, 0.0], [1.0, 1.0], [4, 4])
    empty2d = W.WorkspaceResult(
        grid, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int), np.zeros(16, int), 0, 0, 0.0, "t", "done"
    )
    with pytest.raises(ValueError, match="3D"):
        boundary_surface(empty2d)
    res = _ball()
    none = W.WorkspaceResult(
        res.grid,
        res.points[:0],
        res.joints[:0],
        res.cell[:0],
        np.zeros_like(res.counts),
        0,
        0,
        0.0,
        "t",
        "done",
    )
    v, f = boundary_surface(none)
    assert v.shape == (0, 3) and f.shape == (0, 3)


def test_slice_of_the_ball_is_a_disc_in_the_other_two_axes():
    res = _ball()
    inside, boundary, axes = slice_cells(res, 2, 0.01)
    assert axes == (0, 1) and inside.shape[1] == 2
    assert np.all(np.linalg.norm(inside, axis=1) < R) and len(boundary) < len(inside)
    assert np.linalg.norm(boundary, axis=1).min() > 0.6 * R  # the rim, not the middle
    assert abs(fullest_layer(res, 2)) <= res.grid.cell_size[2]


def test_square_ranges_have_equal_spans():
    xr, yr = square_ranges([0.0, -1.0], [4.0, 1.0])
    assert np.isclose(xr[1] - xr[0], yr[1] - yr[0]) and xr[0] < 0.0 and xr[1] > 4.0
    assert np.isclose(sum(yr) / 2, 0.0)


def test_pace_keeps_batches_inside_the_time_left():
    free = _Pace(deadline=None, slice_s=0.25, first=256)
    free.record(1000, 1.0)
    assert free.limit(10_000) == 10_000  # no deadline: batches do not depend on timing
    pace = _Pace(deadline=time.perf_counter() + 60.0, slice_s=0.25, first=256)
    assert pace.limit(10_000) == 256  # nothing measured yet
    pace.record(1000, 1.0)  # 1 ms per sample
    assert pace.limit(10_000) == 250  # one slice
    soon = _Pace(deadline=time.perf_counter() + 0.05, slice_s=0.25)
    soon.record(1000, 1.0)
    assert 16 <= soon.limit(10_000) <= 50  # what 50 ms allow, at least 16
