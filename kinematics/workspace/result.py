"""A computed workspace (:class:`WorkspaceResult`) and its boundary cells (fig. 6.1b)."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

from kinematics.workspace.spaces import CellGrid, Status


@dataclass(frozen=True)
class WorkspaceResult:
    """A computed workspace: stored points ``(P, d)``, their joint vectors ``(P, n)`` and
    cells ``(P,)``; per-cell counts ``(cells,)``; ``samples`` joint vectors evaluated,
    ``generated`` valid task-space points produced (in or out of B, stored or not)."""

    grid: CellGrid
    points: np.ndarray
    joints: np.ndarray
    cell: np.ndarray
    counts: np.ndarray
    samples: int
    generated: int
    seconds: float
    method: str
    status: Status
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def occupied(self) -> np.ndarray:
        """bool grid shaped ``grid.cells``: reachable cells."""
        return (self.counts > 0).reshape(self.grid.cells)

    @property
    def boundary(self) -> np.ndarray:
        """bool grid: non-empty cells with an empty neighbour (6.2)."""
        return boundary_mask(self.occupied)

    @property
    def cells_reached(self) -> int:
        return int(np.count_nonzero(self.counts))

    @property
    def boundary_cells(self) -> int:
        return int(np.count_nonzero(self.boundary))

    def boundary_points(self) -> np.ndarray:
        """Centres ``(k, d)`` of the boundary cells (how fig. 6.8 draws the boundary)."""
        return self.grid.centers(np.flatnonzero(self.boundary.reshape(-1)))

    def slice(self, axis: int, value: float) -> np.ndarray:
        """Centres ``(k, d)`` of the boundary cells cut by the plane ``x_axis = value``
        (fig. 6.9): the boundary cells of the layer containing the plane."""
        k = self.grid.layer(axis, value)
        b = np.moveaxis(self.boundary, axis, 0)[k]
        ijk = np.argwhere(b)
        full = np.insert(ijk, axis, k, axis=1)
        return self.grid.lo + (full + 0.5) * self.grid.cell_size

    def sample_points(self, max_points: int, seed: int = 0) -> np.ndarray:
        """At most ``max_points`` of the stored points (a uniform random subset when there
        are more), e.g. to draw a capped cloud."""
        n = self.points.shape[0]
        if n <= max_points:
            return self.points
        idx = np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))
        return self.points[idx]

    def summary(self) -> dict[str, float | int | str]:
        return {
            "points": int(self.points.shape[0]),
            "generated": int(self.generated),
            "samples": int(self.samples),
            "cells_reached": self.cells_reached,
            "boundary_cells": self.boundary_cells,
            "seconds": float(self.seconds),
            "method": self.method,
            "stopped": self.status,
        }


def _neighbour_offsets(active: np.ndarray) -> list[tuple[int, ...]]:
    ranges = [(-1, 0, 1) if a else (0,) for a in active]
    return [o for o in product(*ranges) if any(o)]


def boundary_mask(occupied: np.ndarray) -> np.ndarray:
    """Non-empty cells with at least one empty neighbour (8 in 2D, 26 in 3D, over the axes
    with more than one cell; neighbours outside the grid count as empty). Shape kept."""
    occ = np.asarray(occupied, dtype=bool)
    active = np.array(occ.shape) > 1
    pad = [(1, 1) if a else (0, 0) for a in active]
    p = np.pad(occ, pad, constant_values=False)
    all_full = np.ones(occ.shape, dtype=bool)
    for off in _neighbour_offsets(active):
        sl = tuple(
            slice(1 + o, 1 + o + s) if a else slice(None)
            for o, s, a in zip(off, occ.shape, active, strict=True)
        )
        all_full &= p[sl]
    return occ & ~all_full
