"""A first approach to the interior barriers of the HyReCRo (thesis 7.4): empty feasible
regions R_f over a constant-orientation workspace.

The HyReCRo has 4D self-motion manifolds in a 10D joint space, too many for Algorithm 5;
7.4.1 uses instead their projections, the feasible regions R_f of the inverse kinematics
(Algorithm 1, :func:`kinematics.hyrecro.feasible_region`), one per branch of the IK. Foot B
at the grid node (p_x, p_y) with the relative orientation R (z = 0) is attainable by branch i
when R_f of branch i is not empty: some of ``n_a`` random draws (7.4.2: n_a = 5000) satisfies
the joint limits and, with collisions, gives a posture whose legs do not interfere (the
cuboids and separating-axis test of :func:`kinematics.hyrecro.collision.postures_collide`).
WS_i is the set of nodes attainable by branch i; the boundaries of WS_i are barriers for the
robot moving in branch i (fig. 7.18: the robot cannot cross them without leaving its branch),
interior where the node beyond is still in the workspace of another branch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import hyrecro as K
from kinematics.barriers.grid import (
    BarrierPoints,
    BarrierResult,
    CancelFn,
    ProgressFn,
    TaskGrid,
    pair_offsets,
)
from kinematics.hyrecro import collision as C

#: R_f points whose postures are checked for interference at a time (one free is enough)
CHECK_CHUNK = 64


@dataclass(frozen=True)
class HyReCRoSlice:
    """Geometry ``g`` (:data:`kinematics.hyrecro.Geometry`), the relative orientation R of
    foot B in foot A ``(3, 3)`` (7.20: identity; 7.21: Rz(90 deg)), ``n_a`` draws per R_f,
    the seed of the draws and the collision flag."""

    g: K.Geometry
    R: np.ndarray
    n_a: int = 5000
    seed: int = 0
    collisions: bool = True

    def pose(self, p: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:2, 3] = p
        return T

    def branches(self) -> list[tuple[int, int]]:
        return K.branches(self.pose(np.zeros(2)))


def attainable(s: HyReCRoSlice, p: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """bool per branch (:meth:`HyReCRoSlice.branches`): R_f of that branch is not empty at
    foot-B position ``p (2,)``."""
    T = s.pose(p)
    out = []
    for reg in K.feasible_region(s.g, T, s.n_a, rng):
        pts = reg.points
        ok = len(pts) > 0
        if ok and s.collisions:
            ok = False
            for start in range(0, len(pts), CHECK_CHUNK):
                full = K.posture_at(
                    s.g, T, pts[start : start + CHECK_CHUNK], float(reg.sigma1), float(reg.sigma2)
                )
                if not C.postures_collide(s.g, full.intermediate, full.joints[:, 8:]).all():
                    ok = True
                    break
        out.append(ok)
    return np.array(out, dtype=bool)


def branch_masks_strip(
    s: HyReCRoSlice,
    grid: TaskGrid,
    start: int,
    stop: int,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> np.ndarray:
    """WS_i on rows ``start .. stop - 1`` of a planar grid: bool ``(stop - start, n_y, branches)``.
    The draws of row i use the seed (seed, i), so strips give the same result as one run."""
    if grid.m != 2:
        raise ValueError("grid: the HyReCRo slice has two task axes (p_x, p_y)")
    nb = len(s.branches())
    out = np.zeros((stop - start, grid.counts[1], nb), dtype=bool)
    for i in range(start, stop):
        if cancel is not None and cancel():
            break
        rng = np.random.default_rng((s.seed, i))
        for j in range(grid.counts[1]):
            out[i - start, j] = attainable(s, grid.node((i, j)), rng)
        if progress is not None:
            progress((i + 1 - start) / (stop - start))
    return out


def barriers_from_masks(grid: TaskGrid, masks: np.ndarray, done: np.ndarray | None = None) -> BarrierResult:
    """Barriers of the branch workspaces ``masks (n_x, n_y, branches)``: for every pair of
    8-neighbours g, h and branch i with g in WS_i and h not, a point (g + h) / 2 forbidding
    g -> h (interior when h is in another WS_k, a boundary otherwise). ``counts`` is the
    number of branches attaining each node."""
    counts = masks.sum(axis=-1).astype(np.int64)
    inside = counts > 0
    nx, ny = grid.counts
    pts, dirs, inner = [], [], []
    for o in pair_offsets(2):
        di, dj = o
        i0, i1 = max(0, -di), nx - max(0, di)
        j0, j1 = max(0, -dj), ny - max(0, dj)
        a = masks[i0:i1, j0:j1]
        b = masks[i0 + di : i1 + di, j0 + dj : j1 + dj]
        ia, ja = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
        step = grid.step * np.array(o, dtype=float)
        for sign, src, dst, inside_dst in (
            (1, a, b, inside[i0 + di : i1 + di, j0 + dj : j1 + dj]),
            (-1, b, a, inside[i0:i1, j0:j1]),
        ):
            hit = (src & ~dst).any(axis=-1)
            idx = np.nonzero(hit)
            if not len(idx[0]):
                continue
            g_nodes = np.stack([ia[idx], ja[idx]], axis=-1).astype(float)
            mid = np.array(grid.lower) + grid.step * g_nodes + 0.5 * step
            pts.append(mid)
            dirs.append(np.broadcast_to(sign * step, mid.shape))
            inner.append(inside_dst[idx])
    barriers = BarrierPoints(
        np.concatenate(pts) if pts else np.zeros((0, 2)),
        np.concatenate(dirs) if dirs else np.zeros((0, 2)),
        np.concatenate(inner) if inner else np.zeros(0, dtype=bool),
    )
    return BarrierResult(grid, counts, barriers, np.ones(nx, dtype=bool) if done is None else done)


def hyrecro_barriers(
    s: HyReCRoSlice, grid: TaskGrid, progress: ProgressFn | None = None, cancel: CancelFn | None = None
) -> tuple[BarrierResult, np.ndarray]:
    """7.4.1 over ``grid`` in this process: the result and the branch masks."""
    masks = branch_masks_strip(s, grid, 0, grid.counts[0], progress, cancel)
    return barriers_from_masks(grid, masks), masks
