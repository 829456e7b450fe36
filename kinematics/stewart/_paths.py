"""Every end point of the Stewart FK homotopy, checked and repaired.

The 40 paths from the start system (:mod:`kinematics.stewart._start`) to a target design are
tracked by the compiled tracker (:mod:`kinematics._homotopy_kernels`). Then:

1. **Finite or at infinity, by a projective test.** ``mu = |e.e| / |z|^2`` is the
   homogenising coordinate of a pose in soma coordinates (R and p divide by e.e), so a pose
   at infinity, or a point of the excess set e = 0, has mu = 0 exactly. An arrived path with
   mu >= :data:`MU_PLAIN` is finite beyond doubt. Every other path (small mu, stalled,
   singular end) is tracked again with the end game: checkpoints at 1 - t = 10^-k, where a
   path to infinity shows mu ~ (1 - t)^w (mu falling by :data:`INF_DECAY` or more per decade
   over the last decades) and a finite end point, however large, shows mu settling.
2. **Failed paths re-tracked by other routes:** two random complex "gamma trick" arcs
   (different intermediate systems, :data:`RETRY_GAMMAS`), then through a random complex
   intermediate design.
3. **Symmetry as check and repair.** A real design has a solution set closed under complex
   conjugation; a planar base with a planar platform also under the mirror map
   (:func:`kinematics.stewart._soma.mirror_soma`). A missing image is polished by Newton
   and put in a slot whose path gave no finite solution; two paths on one solution (a path
   jump) are tracked again by another arc.
4. **Singular end points.** A path that stalls just before t = 1 on a multiple solution (a
   real pose on a singularity: two or more solutions meet there) is finished by Newton at
   t = 1 (:func:`_accept_singular_ends`), before and after the other routes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kinematics import _homotopy_kernels as HK
from kinematics.stewart._soma import _leg_quadrics, leg_blocks, mirror_soma, on_patch, plane_of

#: Arrived end points with mu = |e.e| / |z|^2 at least this are finite without the end game
#: (a pose within ~1e3 design sizes).
MU_PLAIN = 1e-6
#: Beyond t = 0.9 a path whose mu falls below this is left to the end game.
MU_STOP = 1e-8
#: mu falling by at least this factor per decade of 1 - t, over the last two checkpoints of
#: the end game: the path goes to infinity (w >= log10(3) ~ 0.5; finite end points give ~1).
INF_DECAY = 3.0
#: Random gamma arcs tried on a failed path before the route through a random design.
RETRY_GAMMAS = 2
#: Two end points closer than this (relative, on the patch) are the same solution.
SAME_TOL = 1e-8
#: Tracker settings: first step, largest step, smallest step, predictor and corrector
#: tolerances (relative to |z|), step budget per path.
DT0, DT_MAX, DT_MIN, PRED_TOL, CORR_TOL, MAX_STEPS = 0.05, 0.3, 1e-7, 3e-3, 1e-9, 600
#: First and largest step of short (warm-start) paths.
SHORT_STEPS = (0.2, 0.5)
#: Singular end points (:func:`_accept_singular_ends`): Newton iterations, largest target
#: residual (relative to |z|^2) and largest Newton move (relative to |z|).
SINGULAR_NEWTON, SINGULAR_RESIDUAL, SINGULAR_MOVE = 60, 1e-12, 1e-3
#: Seed of the retry routes (reproducible results).
RETRY_SEED = 1993


#: A plane ``(n, d)``: unit normal n, ``n . x = d``; None where the points are not coplanar.
Plane = tuple[np.ndarray, float] | None
#: The planes of the base and of the platform joints.
Planes = tuple[Plane, Plane]


@dataclass(frozen=True)
class Endpoints:
    """End points of B x m paths: ``z (B, m, 8)`` on the patch; ``finite``, ``at_infinity``
    bool ``(B, m)`` (neither: the path failed by every route); ``steps`` int ``(B, m)``
    (accepted steps over all routes); ``residual`` ``(B, m)`` (max |H| at the end);
    ``condition`` ``(B, m)`` (1-norm condition number of H_z at finite end points, inf
    elsewhere); ``repaired`` int ``(B,)``: solutions added by the symmetry checks."""

    z: np.ndarray
    finite: np.ndarray
    at_infinity: np.ndarray
    steps: np.ndarray
    residual: np.ndarray
    condition: np.ndarray
    repaired: np.ndarray


def _track(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    group: np.ndarray,
    z0: np.ndarray,
    gamma: np.ndarray,
    endgame: bool,
    steps: tuple[float, float] = (DT0, DT_MAX),
    t0: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """The compiled tracker's outputs (``z_resume`` first) for paths from ``z0`` at ``t0``
    (default 0)."""
    t0 = np.zeros(len(z0)) if t0 is None else t0
    return HK.track_paths(
        E,
        G,
        h,
        group,
        z0,
        t0,
        gamma,
        steps[0],
        steps[1],
        DT_MIN,
        PRED_TOL,
        CORR_TOL,
        MAX_STEPS,
        endgame,
        MU_STOP,
    )


def _verdict(status: np.ndarray, mu: np.ndarray, endgame: bool) -> tuple[np.ndarray, np.ndarray]:
    """(finite, at_infinity) per path from the tracker's status and mu record."""
    arrived = status == HK.ARRIVED
    if not endgame:
        return arrived & (mu[:, -1] >= MU_PLAIN), np.zeros(len(status), dtype=bool)
    chk = mu[:, :-1]
    seen = np.isfinite(chk)
    count = seen.sum(axis=1)
    # The last three recorded checkpoints (the end game records them in order).
    last = np.clip(count - 1, 0, None)
    rows = np.arange(len(mu))
    m3 = chk[rows, last]
    m2 = chk[rows, np.clip(last - 1, 0, None)]
    m1 = chk[rows, np.clip(last - 2, 0, None)]
    with np.errstate(all="ignore"):
        decaying = (count >= 4) & (m2 >= INF_DECAY * m3) & (m1 >= INF_DECAY * m2)
    at_inf = decaying | (mu[:, -1] <= 1e-28)
    return arrived & ~at_inf, at_inf


def _random_gamma(rng: np.random.Generator, n: int) -> np.ndarray:
    """One random unit complex constant away from 1 (angle 0.6-2.5 rad, either sign), for
    all ``n`` paths of a route: paths on different arcs would be different homotopies, whose
    end points permute differently (two of them could meet on one solution)."""
    ang = rng.uniform(0.6, 2.5) * rng.choice([-1.0, 1.0])
    return np.full(n, np.exp(1j * ang))


def _route(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    group: np.ndarray,
    zs: np.ndarray,
    gamma: np.ndarray,
    first: tuple[float, float] = (DT0, DT_MAX),
) -> tuple[np.ndarray, ...]:
    """One route for the paths ``zs``: tracked without the end game (first and largest step
    ``first``), then the paths that did not plainly arrive tracked again along the same arc
    with it. Returns z, steps, residual, finite, at_infinity."""
    zres, z, t, steps, status, residual, mu = _track(E, G, h, group, zs, gamma, False, first)
    finite, at_inf = _verdict(status, mu, False)
    todo = np.flatnonzero(~finite)
    if len(todo):
        # The end game resumes at t = T_RESUME where the path got there, else from the start.
        resume = t[todo] >= HK.T_RESUME
        z0 = np.where(resume[:, None], zres[todo], zs[todo])
        t0 = np.where(resume, HK.T_RESUME, 0.0)
        _, zr, _, sr, str_, rr, mur = _track(E, G, h, group[todo], z0, gamma[todo], True, t0=t0)
        fr, ir = _verdict(str_, mur, True)
        steps[todo] += sr
        z[todo], residual[todo], finite[todo], at_inf[todo] = zr, rr, fr, ir
    return z, steps, residual, finite, at_inf


def solve_paths(
    a0: np.ndarray,
    b0: np.ndarray,
    c0: np.ndarray,
    h: np.ndarray,
    z0: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    planes: Planes | None = None,
    detour: np.ndarray | None = None,
    first: tuple[float, float] = (DT0, DT_MAX),
) -> Endpoints:
    """Track the solutions ``z0 (m, 8)`` of the design (a0, b0, c0) (complex, shared) to the
    real designs (a, b ``(6, 3)``, c ``(B, 6)``) and check and repair the end points.

    ``planes``: :func:`design_planes` of (a, b), when known. ``detour (6,)``: optional
    complex bump of c along the path (``c(s) + s (1 - s) detour``, for short warm-start
    paths between real designs). ``first``: first and largest step of the first route
    (longer for short paths)."""
    B, m = len(c), len(z0)
    Q0, Q1, Q2 = _leg_quadrics(a0, b0, c0, a, b, c)
    if detour is not None:
        Q1[..., :6, :4, :4] += detour[:, None, None] * np.eye(4)
        Q2[..., :6, :4, :4] -= detour[:, None, None] * np.eye(4)
    E, G = leg_blocks(Q0, Q1, Q2)
    h = np.asarray(h, dtype=complex)
    group = np.repeat(np.arange(B), m)
    zs = np.tile(z0, (B, 1))
    z, steps, residual, finite, at_inf = (
        x.reshape(B, m, *x.shape[1:]) for x in _route(E, G, h, group, zs, np.ones(B * m, complex), first)
    )
    # Singular end points first: re-routing cannot help them (every route stalls there).
    _accept_singular_ends(E, G, h, z, finite, at_inf, residual)
    repaired = np.zeros(B, dtype=int)
    planes = design_planes(a, b) if planes is None else planes
    rng = np.random.default_rng(RETRY_SEED)
    for k in range(B):
        _drop_duplicates(z[k], finite[k])
        repaired[k] = _repair_symmetry(E, G, h, k, z[k], finite[k], at_inf[k], residual[k], planes)
        for attempt in range(RETRY_GAMMAS + 1):
            if np.all(finite[k] | at_inf[k]):
                break
            # Another route for every path (the end points permute between routes): the
            # union of the finite end points of all routes.
            gk = np.full(m, k)
            if attempt < RETRY_GAMMAS:
                out = _route(E, G, h, gk, z0, _random_gamma(rng, m))
            else:
                out = _via_random_design(a0, b0, c0, h, z0, a, b, c, gk, rng)
            zr, sr, rr, fr, ir = out
            steps[k] += sr
            complete = np.all(fr | ir) and not _has_duplicates(zr[fr])
            for i in np.flatnonzero(fr):
                if not np.any(_same(zr[i : i + 1], z[k][finite[k]])):
                    _fill(zr[i], rr[i], z[k], residual[k], finite[k], at_inf[k])
            if complete:
                # This route accounts for every path: the others are at infinity.
                n_inf = int(ir.sum())
                rest = np.flatnonzero(~finite[k])
                at_inf[k][rest[:n_inf]] = True
            repaired[k] += _repair_symmetry(E, G, h, k, z[k], finite[k], at_inf[k], residual[k], planes)
    _accept_singular_ends(E, G, h, z, finite, at_inf, residual)
    zr, conv, res, cond = HK.refine(E, G, h, group, z.reshape(B * m, 8), 2)
    ok = finite.ravel() & conv
    z = np.where(ok[:, None], zr, z.reshape(B * m, 8)).reshape(B, m, 8)
    residual = np.where(finite, res.reshape(B, m), residual)
    cond = np.where(finite, cond.reshape(B, m), np.inf)
    at_inf &= ~finite
    return Endpoints(z, finite, at_inf, steps, residual, cond, repaired)


def _accept_singular_ends(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    z: np.ndarray,
    finite: np.ndarray,
    at_inf: np.ndarray,
    residual: np.ndarray,
) -> None:
    """Paths that failed every route because they end at a singular (multiple) solution: the
    tracker stalls just before t = 1 where two or more solutions meet (a real pose on a
    singularity of the design, e.g. the zero-orientation poses of the double-ring design).
    Newton at t = 1 (:data:`SINGULAR_NEWTON` iterations, linear convergence at a multiple
    root) from the stall point; the end point is accepted as finite when the target
    residual is below :data:`SINGULAR_RESIDUAL` |z|^2, it is a finite pose (mu >=
    :data:`MU_PLAIN`) and Newton moved it by at most :data:`SINGULAR_MOVE` |z| (the path
    stalled next to it, not part-way). Arrays ``(B, m, ...)`` changed in place; those
    solutions keep their multiplicity (several paths on one end point)."""
    rows, cols = np.nonzero(~finite & ~at_inf)
    if len(rows) == 0:
        return
    z0 = z[rows, cols]
    zr, _, res, _ = HK.refine(E, G, h, rows.astype(np.int64), z0, SINGULAR_NEWTON)
    nz = np.linalg.norm(zr, axis=-1)
    with np.errstate(all="ignore"):
        mu = np.abs(np.sum(zr[:, :4] ** 2, axis=-1)) / nz**2
        moved = np.linalg.norm(zr - z0, axis=-1) / nz
    ok = np.isfinite(nz) & (res <= SINGULAR_RESIDUAL * nz**2) & (mu >= MU_PLAIN) & (moved <= SINGULAR_MOVE)
    z[rows[ok], cols[ok]] = zr[ok]
    residual[rows[ok], cols[ok]] = res[ok]
    finite[rows[ok], cols[ok]] = True


def _has_duplicates(z: np.ndarray) -> bool:
    same = _same(z, z)
    np.fill_diagonal(same, False)
    return bool(same.any())


def _drop_duplicates(z: np.ndarray, finite: np.ndarray) -> None:
    """Two paths on one end point (a path jump): the later one no longer counts as finite."""
    idx = np.flatnonzero(finite)
    same = np.triu(_same(z[idx], z[idx]), 1)
    finite[idx[np.any(same, axis=0)]] = False


def _fill(
    zi: np.ndarray, ri: float, z: np.ndarray, residual: np.ndarray, finite: np.ndarray, at_inf: np.ndarray
) -> bool:
    """Put a new solution in a slot without one (a failed path first, else one judged at
    infinity); False when every slot holds a solution."""
    free = np.flatnonzero(~finite)
    if len(free) == 0:
        return False
    slot = free[np.argsort(at_inf[free], kind="stable")[0]]
    z[slot], residual[slot], finite[slot], at_inf[slot] = zi, ri, True, False
    return True


def _via_random_design(
    a0: np.ndarray,
    b0: np.ndarray,
    c0: np.ndarray,
    h: np.ndarray,
    zs: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    group: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, ...]:
    """A route through a random complex design: ``zs`` tracked to it, then to the targets
    ``group`` (:func:`_route`); returns what :func:`_route` does, with the steps of both legs."""
    ar = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
    br = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
    cr = rng.normal(size=6) + 1j * rng.normal(size=6)
    E1, G1 = (x.reshape(1, *x.shape[-4:]) for x in leg_blocks(*_leg_quadrics(a0, b0, c0, ar, br, cr)))
    P = len(zs)
    _, zm, _, sm, stm, _, _ = _track(E1, G1, h, np.zeros(P, dtype=np.int64), zs, np.ones(P, complex), False)
    E2, G2 = leg_blocks(*_leg_quadrics(ar, br, cr[None], a, b, c))
    z, steps, residual, finite, at_inf = _route(E2, G2, h, group, zm, np.ones(P, complex))
    arrived = stm == HK.ARRIVED
    return z, steps + sm, residual, finite & arrived, at_inf & arrived


def _same(z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Pairwise: ``z (p, 8)`` and ``w (q, 8)`` the same point (relative SAME_TOL); (p, q)."""
    d = np.linalg.norm(z[:, None] - w[None], axis=-1)
    return d <= SAME_TOL * (1 + np.linalg.norm(z, axis=-1))[:, None]


def _images(planes: Planes) -> list[Callable[[np.ndarray], np.ndarray]]:
    """The symmetries of a real design's solution set: conjugation, and the mirror map when
    base and platform are planar (``planes``: the two planes or None)."""
    images: list[Callable[[np.ndarray], np.ndarray]] = [np.conj]
    base, platform = planes
    if base is not None and platform is not None:
        images.append(lambda w: mirror_soma(w, base, platform))
    return images


def design_planes(a: np.ndarray, b: np.ndarray) -> Planes:
    """The planes of the base and platform joints (:func:`plane_of`; None where not planar)."""
    return plane_of(np.asarray(a, dtype=float)), plane_of(np.asarray(b, dtype=float))


def missing_images(z: np.ndarray, h: np.ndarray, planes: Planes) -> int:
    """How many images of the solutions ``z (k, 8)`` of a real design under its symmetries
    (``planes``: :func:`design_planes`) are not among them (0 for a complete set)."""
    n = 0
    for image in _images(planes):
        with np.errstate(all="ignore"):
            w = on_patch(image(z), h)
        n += int(np.sum(~np.any(_same(w, z), axis=1)))
    return n


def _repair_symmetry(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    k: int,
    z: np.ndarray,
    finite: np.ndarray,
    at_inf: np.ndarray,
    residual: np.ndarray,
    planes: Planes,
) -> int:
    """Missing conjugates (and, for a planar base and platform, mirror images) of the
    solutions of design ``k`` polished by Newton and added (arrays of that design, changed
    in place); returns the number of solutions added."""
    added = 0
    for _ in range(3):
        new = 0
        for image in _images(planes):
            idx = np.flatnonzero(finite)
            if len(idx) == 0 or len(idx) == len(z):
                break
            with np.errstate(all="ignore"):
                w = on_patch(image(z[idx]), h)
            w = w[np.all(np.isfinite(w), axis=-1)]
            missing = w[~np.any(_same(w, z[idx]), axis=1)]
            if len(missing) == 0:
                continue
            zr, conv, res, _ = HK.refine(E, G, h, np.full(len(missing), k), missing, 4)
            for zi, ci, ri in zip(zr, conv, res, strict=True):
                if (
                    ci
                    and not np.any(_same(zi[None], z[finite]))
                    and _fill(zi, ri, z, residual, finite, at_inf)
                ):
                    new += 1
        added += new
        if new == 0:
            break
    return added
