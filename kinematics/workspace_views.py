"""Drawable views of a computed workspace (thesis ch. 6): the boundary of a 3D workspace as
a triangle surface, and the cells cut by a plane (fig. 6.9).

The surface is marching cubes (scikit-image) over the grid of reached cells, after closing
one-cell gaps and filling interior holes (cells that no sample happened to reach but that
are enclosed by reached ones) and a light Gaussian blur of the 0/1 volume, so that a student
sees the hull of the workspace rather than a wall of cubes. Vertices are in the task-space coordinates of the
result's grid.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kinematics.workspace import WorkspaceResult


def boundary_surface(res: WorkspaceResult, smooth: float = 0.6) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(V, 3)`` (float32) and triangles ``(F, 3)`` (uint32) of the boundary of the
    reached cells of a 3D result; ``smooth`` is the blur in cells (0: none). Empty arrays
    when no cell was reached."""
    from scipy import ndimage
    from skimage.measure import marching_cubes

    if res.grid.d != 3:
        raise ValueError(f"boundary_surface needs a 3D workspace, got {res.grid.d} axes")
    # close one-cell gaps between reached cells (two-cell ones when nearly every reached cell
    # is a boundary cell: a sparse sample, e.g. a short budget), then fill
    # the enclosed holes; the padding closes the surface where cells touch the box
    sparse = res.boundary_cells > 0.6 * max(res.cells_reached, 1)  # few samples per region
    gap = 2 if sparse else 1
    occ = ndimage.binary_closing(np.pad(res.occupied, 2 * gap), iterations=gap)
    occ = occ[(slice(2 * gap, -2 * gap),) * 3]
    occ = ndimage.binary_fill_holes(occ | res.occupied)
    vol = np.pad(occ.astype(np.float64), 1)
    if smooth > 0:
        vol = ndimage.gaussian_filter(vol, smooth)
    if not occ.any() or vol.max() <= 0.5:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    h = res.grid.cell_size
    verts, faces, _, _ = marching_cubes(vol, level=0.5, spacing=tuple(float(v) for v in h))
    # padded index j is cell j - 1, whose centre is lo + (j - 1 + 0.5) h
    verts = verts + (res.grid.lo - 0.5 * h)
    return verts.astype(np.float32), faces.astype(np.uint32)


def slice_cells(
    res: WorkspaceResult, axis: int, value: float
) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Fig. 6.9: the reached cells and the boundary cells of the layer cut by the plane
    ``x_axis = value``, as centres ``(k, 2)`` in the two other coordinates, and which two
    axes those are."""
    k = res.grid.layer(axis, value)
    kept = tuple(i for i in range(3) if i != axis)
    out = []
    for grid in (res.occupied, res.boundary):
        ij = np.argwhere(np.moveaxis(grid, axis, 0)[k])
        out.append(res.grid.lo[list(kept)] + (ij + 0.5) * res.grid.cell_size[list(kept)])
    return out[0], out[1], (kept[0], kept[1])


def square_ranges(
    lo: Sequence[float], hi: Sequence[float], pad: float = 0.05
) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and y ranges of equal span holding ``[lo, hi]`` (a square plot then has equal
    scales), centred on the box and padded by ``pad`` of the span."""
    lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    c = 0.5 * (lo_a + hi_a)
    half = 0.5 * float(np.max(hi_a - lo_a)) * (1 + 2 * pad) or 1.0
    return (float(c[0] - half), float(c[0] + half)), (float(c[1] - half), float(c[1] + half))


def fullest_layer(res: WorkspaceResult, axis: int) -> float:
    """The coordinate ``x_axis`` of the centre of the layer with the most reached cells (where
    a slice of fig. 6.9 shows most of the workspace)."""
    counts = np.moveaxis(res.occupied, axis, 0).reshape(res.grid.cells[axis], -1).sum(axis=1)
    k = int(np.argmax(counts))
    return float(res.grid.lo[axis] + (k + 0.5) * res.grid.cell_size[axis])
