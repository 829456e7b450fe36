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

The result keeps the branch workspaces (:class:`BranchBarrierResult`: WS_i as per-branch
masks), so that the robot can be moved on one branch (:func:`walk_branch`, fig. 7.18): foot B
walks the grid towards a target and stops at the last node of WS_i, posed at a point of R_f
there, with the reason the next node is out of WS_i (the legs would interfere, or no posture
is within the joint limits).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import hyrecro as K
from kinematics.barriers.follow import grid_line
from kinematics.barriers.grid import (
    BarrierPoints,
    BarrierResult,
    CancelFn,
    ProgressFn,
    TaskGrid,
    pair_offsets,
)
from kinematics.hyrecro import collision as C
from kinematics.hyrecro.feasible import CASE1_BRANCHES, CASE2_BRANCHES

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


@dataclass(frozen=True)
class BranchBarrierResult(BarrierResult):
    """7.4.1 over a grid: the :class:`BarrierResult` (``counts``: how many branches attain
    each node) and the branch workspaces themselves: ``masks (n_x, n_y, n_b)``, True where
    R_f of branch k is not empty (node in WS_k; False in rows not computed), ``sigma (n_b,
    2)`` the (sigma1, sigma2) of each branch (:meth:`HyReCRoSlice.branches`; sigma1 = 0 in
    Case 2)."""

    masks: np.ndarray
    sigma: np.ndarray

    def blocked(self) -> np.ndarray:
        """bool ``(len(barriers.point), n_b)``: the branches each barrier point stops, i.e.
        those whose WS_k holds the node before it (point - direction / 2) and not the node
        beyond (point + direction / 2)."""
        b = self.barriers
        lo, step = np.array(self.grid.lower), self.grid.step
        src = np.rint((b.point - 0.5 * b.direction - lo) / step).astype(np.int64)
        dst = np.rint((b.point + 0.5 * b.direction - lo) / step).astype(np.int64)
        m = self.masks
        return m[src[:, 0], src[:, 1]] & ~m[dst[:, 0], dst[:, 1]]


def default_sigma(n_b: int) -> np.ndarray:
    """(sigma1, sigma2) ``(n_b, 2)`` of ``n_b`` branches in the order of
    :func:`kinematics.hyrecro.branches` (2: Case 2, 4: Case 1)."""
    if n_b not in (2, 4):
        raise ValueError(f"masks: the HyReCRo IK has 2 or 4 branches, not {n_b}")
    return np.array(CASE2_BRANCHES if n_b == 2 else CASE1_BRANCHES, dtype=np.int64)


def barriers_from_masks(
    grid: TaskGrid, masks: np.ndarray, done: np.ndarray | None = None, sigma: np.ndarray | None = None
) -> BranchBarrierResult:
    """Barriers of the branch workspaces ``masks (n_x, n_y, branches)``: for every pair of
    8-neighbours g, h and branch i with g in WS_i and h not, a point (g + h) / 2 forbidding
    g -> h (interior when h is in another WS_k, a boundary otherwise). ``counts`` is the
    number of branches attaining each node; the masks are kept with the branches' ``sigma``
    (default: :func:`default_sigma`)."""
    masks = np.asarray(masks, dtype=bool)
    sig = default_sigma(masks.shape[-1]) if sigma is None else np.asarray(sigma, dtype=np.int64)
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
    done_rows = np.ones(nx, dtype=bool) if done is None else done
    return BranchBarrierResult(grid, counts, barriers, done_rows, masks, sig)


def hyrecro_barriers(
    s: HyReCRoSlice, grid: TaskGrid, progress: ProgressFn | None = None, cancel: CancelFn | None = None
) -> tuple[BranchBarrierResult, np.ndarray]:
    """7.4.1 over ``grid`` in this process: the result and the branch masks."""
    masks = branch_masks_strip(s, grid, 0, grid.counts[0], progress, cancel)
    return barriers_from_masks(grid, masks, sigma=np.array(s.branches())), masks


# ------------------------------------------------------------------ a walk on one branch (fig. 7.18)

#: free postures of R_f whose leg clearance is measured at a node (the widest is kept)
CLEARANCE_SAMPLES = 64
#: rounds of ``n_a`` draws tried for a posture at a node of WS_i before giving the node up
POSTURE_TRIES = 4


class NoPosture(ValueError):
    """No point of R_f of the branch was found at the node (``POSTURE_TRIES`` rounds of n_a
    draws of Algorithm 1)."""


@dataclass(frozen=True)
class BranchPosture:
    """A posture of branch ``branch`` (index into :meth:`HyReCRoSlice.branches`) with foot B
    at ``p (2,)``: the R_f point ``rf`` ((phi1B, yB) in Case 1, (phi1B, phi2B, yB) in Case
    2), the robot's ``joints (10,)`` (:data:`kinematics.hyrecro.JOINTS`) and
    ``intermediate (10,)``, and ``clearance``, the least distance between a cuboid of leg A
    and one of leg B (units of the geometry), between the cuboids ``pair``
    (:data:`kinematics.hyrecro.collision.SELF_PAIRS`). Of up to ``CLEARANCE_SAMPLES`` free
    postures found, the one with the widest clearance."""

    p: np.ndarray
    branch: int
    rf: np.ndarray
    joints: np.ndarray
    intermediate: np.ndarray
    clearance: float
    pair: tuple[str, str]


def branch_index(s: HyReCRoSlice, sigma2: int, sigma1: int = 0) -> int:
    """The index of branch (sigma1, sigma2) in :meth:`HyReCRoSlice.branches` (sigma1 is
    ignored in Case 2, where it is 0)."""
    brs = s.branches()
    want = (0, int(sigma2)) if brs[0][0] == 0 else (int(sigma1), int(sigma2))
    if want not in brs:
        raise ValueError(f"branch: (sigma1, sigma2) = {want} is not one of {brs}")
    return brs.index(want)


def _branch_postures(
    s: HyReCRoSlice, p: np.ndarray, branch: int, rng: np.random.Generator
) -> tuple[np.ndarray, K.Inverse, np.ndarray]:
    """Algorithm 1 (5.4.5) for one branch at foot-B position ``p``: the R_f points within the
    joint limits ``(k, 2|3)``, their postures (y_1A, y_1B at the least values, 5.5.2) and
    which of them make the legs interfere ``(k,)`` (all False without collisions)."""
    T = s.pose(p)
    reg = K.feasible_region(s.g, T, s.n_a, rng)[branch]
    full = K.posture_at(s.g, T, reg.points, float(reg.sigma1), float(reg.sigma2))
    hit = (
        C.postures_collide(s.g, full.intermediate, full.joints[:, 8:])
        if s.collisions and len(reg.points)
        else np.zeros(len(reg.points), dtype=bool)
    )
    return reg.points, full, hit


def branch_posture(s: HyReCRoSlice, p: np.ndarray, branch: int, rng: np.random.Generator) -> BranchPosture:
    """A point of R_f of ``branch`` at foot-B position ``p (2,)`` (pose (7.20)/(7.21) of
    the slice) and its posture by the IK of 5.4.3 (eqs. 5.41-5.72, y_1j by 5.73-5.77): the
    free posture with the widest leg clearance of up to ``CLEARANCE_SAMPLES``. Raises
    :class:`NoPosture` when ``POSTURE_TRIES`` rounds of n_a draws find none (R_f empty, or
    too small for the draws)."""
    p = np.asarray(p, dtype=float)
    for _ in range(POSTURE_TRIES):
        pts, full, hit = _branch_postures(s, p, branch, rng)
        free = np.flatnonzero(~hit)[:CLEARANCE_SAMPLES]
        if not len(free):
            continue
        inter = np.real(full.intermediate[free])
        joints = np.real(full.joints[free])
        clearance, pair = C.leg_clearance(s.g, inter, joints[:, 8:])
        k = int(np.argmax(clearance))
        return BranchPosture(
            p, branch, pts[free[k]], joints[k], inter[k], float(clearance[k]), C.SELF_PAIRS[int(pair[k])]
        )
    raise NoPosture(f"no posture of branch {s.branches()[branch]} found at p = {p.tolist()}")


@dataclass(frozen=True)
class BeyondTheBarrier:
    """Why the node beyond the last one reached is out of WS_i: of the n_a draws of Algorithm
    1 there, ``within_limits`` gave postures within the joint limits, ``colliding`` of them
    make the legs interfere, most often the cuboids ``pair`` (``("", "")`` when none).
    ``legs_collide``: the joint limits allow the node but every posture found collides (the
    boundary comes from the legs' interference, fig. 7.18b)."""

    within_limits: int
    colliding: int
    pair: tuple[str, str]

    @property
    def legs_collide(self) -> bool:
        return self.within_limits > 0 and self.colliding == self.within_limits


def beyond_the_barrier(
    s: HyReCRoSlice, p: np.ndarray, branch: int, rng: np.random.Generator
) -> BeyondTheBarrier:
    """The joint limits and the leg interference of ``branch`` at foot-B position ``p``
    (a node just out of WS_i): Algorithm 1 without the collision test, then the SAT test of
    7.4.2.1 on its postures."""
    pts, full, _ = _branch_postures(s, np.asarray(p, dtype=float), branch, rng)
    if not len(pts):
        return BeyondTheBarrier(0, 0, ("", ""))
    pairs = C.self_pair_overlaps(s.g, full.intermediate, full.joints[:, 8:])
    hit = pairs.any(axis=-1)
    top = C.SELF_PAIRS[int(np.argmax(pairs.sum(axis=0)))] if hit.any() else ("", "")
    return BeyondTheBarrier(len(pts), int(hit.sum()), top)


@dataclass(frozen=True)
class BranchWalk:
    """Foot B moved on branch ``branch`` (index into ``sigma``-ordered
    :meth:`HyReCRoSlice.branches`, ``sigma`` its (sigma1, sigma2)) along the grid from the
    start node towards a target (fig. 7.18): the nodes reached ``index (K, 2)`` and
    ``points (K, 2)`` (the first is the start, all in WS_i), whether the walk was
    ``blocked`` before the target, the ``blocked_index (2,)`` and ``blocked_point (2,)`` of
    the first node out of WS_i (the last node reached when not blocked), ``stop (2,)`` the
    midpoint of the step into it (the barrier point of 7.4.1; the last node when not
    blocked), the
    robot's ``posture`` at the last node reached, and ``beyond``: why the blocked node is
    out of WS_i (None when not blocked). ``given_up``: nodes of WS_i at the end of the path
    where no posture was found again (Monte Carlo near the boundary), dropped from it."""

    branch: int
    sigma: tuple[int, int]
    index: np.ndarray
    points: np.ndarray
    blocked: bool
    blocked_index: np.ndarray
    blocked_point: np.ndarray
    stop: np.ndarray
    posture: BranchPosture
    beyond: BeyondTheBarrier | None
    given_up: int


def walk_branch(
    s: HyReCRoSlice,
    grid: TaskGrid,
    start: np.ndarray,
    branch: int,
    target: np.ndarray,
    masks: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
) -> BranchWalk:
    """Move foot B from the node nearest ``start (2,)`` towards the node nearest ``target``
    (8-neighbour steps, :func:`kinematics.barriers.follow.grid_line`, as the 3RRR's walk on
    a manifold) keeping the IK branch ``branch`` and the slice's orientation (7.20)/(7.21):
    it goes on while the next node is in WS_i (``masks (n_x, n_y, n_b)`` of a
    :class:`BranchBarrierResult`, or :func:`attainable` node by node when None) and stops at
    the last node whose R_f is not empty on that branch (7.4.1). The robot is posed there at
    a point of R_f (:func:`branch_posture`); the blocked node is examined by
    :func:`beyond_the_barrier`. Raises ValueError when the start node is not in WS_i."""
    rng = np.random.default_rng(s.seed) if rng is None else rng
    sigma = s.branches()[branch]
    line = grid_line(grid, np.asarray(start, dtype=float), np.asarray(target, dtype=float))

    def inside(idx: tuple[int, ...]) -> bool:
        if masks is not None:
            return bool(masks[idx][branch])
        return bool(attainable(s, grid.node(idx), rng)[branch])

    if not inside(line[0]):
        raise ValueError(
            f"start: the node {grid.node(line[0]).tolist()} is not in the workspace of branch {sigma}"
        )
    k = 1
    while k < len(line) and inside(line[k]):
        k += 1
    blocked = k < len(line)
    reached = line[:k]
    given_up = 0
    while True:
        try:
            posture = branch_posture(s, grid.node(reached[-1]), branch, rng)
            break
        except NoPosture:
            if len(reached) == 1:
                raise
            reached = reached[:-1]
            given_up += 1
    last = np.array(reached[-1])
    nxt = np.array(line[k]) if blocked else last
    stop = 0.5 * (grid.node(line[k - 1]) + grid.node(line[k])) if blocked else grid.node(tuple(last))
    beyond = beyond_the_barrier(s, grid.node(tuple(nxt)), branch, rng) if blocked else None
    return BranchWalk(
        branch,
        (int(sigma[0]), int(sigma[1])),
        np.array(reached),
        np.array([grid.node(i) for i in reached]),
        blocked,
        nxt,
        grid.node(tuple(nxt)),
        stop,
        posture,
        beyond,
        given_up,
    )
