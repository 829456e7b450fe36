"""Vectorised path tracking for polynomial homotopies (predictor-corrector continuation).

Used by :mod:`kinematics.stewart` once per process, for the total-degree homotopy that solves
its generic start system (Sommese & Wampler, *The Numerical Solution of Systems of
Polynomials*, ch. 2 and 7: total-degree and parameter homotopies); every FK solve then runs
the compiled parameter-homotopy tracker of :mod:`kinematics._homotopy_kernels`.

The systems handled here are square systems of homogeneous quadrics on an affine patch:

    H_k(z, s) = z^T Q_k(s) z = 0   (k = 0..n-2),      h . z - 1 = 0,

with ``Q(s) = Q0 + s Q1 + s^2 Q2`` (complex, symmetric, one stack per path) and ``z`` in
``C^n``. The tracker moves ``s`` from 0 to 1 with a fourth-order Runge-Kutta predictor on the
Davidenko equation ``dz/ds = -H_z^{-1} H_s`` and a Newton corrector, adapting the step of
every path independently; all paths advance together as one batch of linear solves.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


class QuadricHomotopy:
    """``Q(s) = Q0 + s Q1 + s^2 Q2``, each ``(G, m, n, n)``: G groups of m quadrics, each
    group shared by ``paths_per_group`` consecutive paths (the solutions of one target
    system), plus the patch ``h (n,)``. The system is ``[z^T Q_k(s) z]_k`` and ``h . z - 1``.
    """

    def __init__(
        self, Q0: np.ndarray, Q1: np.ndarray, Q2: np.ndarray, h: np.ndarray, paths_per_group: int
    ) -> None:
        G, m, n, _ = np.shape(Q0)
        # (G, n, 3 m n): Q(s) z for all paths of a group is one matrix product z^T [Q0 Q1 Q2].
        Q = np.concatenate([Q0, Q1, Q2], axis=1).astype(complex)  # (G, 3m, n, n)
        self.Qt = np.ascontiguousarray(np.moveaxis(Q, -1, 1).reshape(G, n, 3 * m * n))
        self.G, self.m, self.n, self.K = G, m, n, paths_per_group
        self.h = np.asarray(h, dtype=complex)

    def evaluate(
        self, z: np.ndarray, s: np.ndarray, groups: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``H (P, n)``, ``H_z (P, n, n)``, ``H_s (P, n)`` at ``z (P, n)``, ``s (P,)``.

        The rows of ``z`` are ``len(groups)`` equal blocks, block i belonging to group
        ``groups[i]`` (default: every group, ``paths_per_group`` rows each); a single group
        may have any number of rows, and ``len(groups) == len(z)`` means one row per entry
        (repeats allowed)."""
        m, n = self.m, self.n
        P = len(z)
        if groups is not None and len(groups) == P and P > 1:
            # One row per listed group (a few straggling paths of many groups).
            W = (z[:, None, :] @ self.Qt[groups])[:, 0].reshape(P, 3 * m, n)
        else:
            Qt = self.Qt if groups is None else self.Qt[groups]
            W = (z.reshape(len(Qt), -1, n) @ Qt).reshape(P, 3 * m, n)  # rows: (Q z)^T
        s_ = s[:, None, None]
        Qz = W[:, :m] + s_ * (W[:, m : 2 * m] + s_ * W[:, 2 * m :])
        dQz = W[:, m : 2 * m] + 2 * s_ * W[:, 2 * m :]
        H = np.empty((P, n), dtype=complex)
        H[:, :-1] = np.einsum("pki,pi->pk", Qz, z)
        H[:, -1] = z @ self.h - 1.0
        J = np.empty((P, n, n), dtype=complex)
        J[:, :-1, :] = 2 * Qz
        J[:, -1, :] = self.h
        Hs = np.zeros((P, n), dtype=complex)
        Hs[:, :-1] = np.einsum("pki,pi->pk", dQz, z)
        return H, J, Hs


#: Failure reasons of :class:`PathResult`.
STALLED, BLOWUP, DIVERGING, MAX_STEPS, SINGULAR_END = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class PathResult:
    """End points of P tracked paths.

    ``z (P, n)``: last point; ``s (P,)``: where each path stopped (1 when it arrived);
    ``success (P,)``: arrived at s = 1 and the final Newton refinement converged;
    ``steps (P,)``: accepted predictor-corrector steps plus final Newton iterations;
    ``residual (P,)``: max |H(z, 1)| (finite; for failed paths at their last point);
    ``cond (P,)``: condition number of H_z at the end
    (large at singular end points); ``reason (P,)``: 0 arrived, :data:`STALLED` (step below
    the minimum before s = 1), :data:`BLOWUP`, :data:`DIVERGING`, :data:`MAX_STEPS`,
    :data:`SINGULAR_END` (reached s = 1 but Newton does not converge there: a singular or
    infinite end point).
    """

    z: np.ndarray
    s: np.ndarray
    success: np.ndarray
    steps: np.ndarray
    residual: np.ndarray
    cond: np.ndarray
    reason: np.ndarray


def _solve(J: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched ``J x = b`` that never raises: singular systems give ``ok = False``."""
    ok = np.ones(len(J), dtype=bool)
    try:
        with np.errstate(all="ignore"):
            x = np.linalg.solve(J, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        # Some matrix is exactly singular: least squares for all, flag the inconsistent ones.
        with np.errstate(all="ignore"):
            x = (np.linalg.pinv(J) @ b[..., None])[..., 0]
            r = np.linalg.norm((J @ x[..., None])[..., 0] - b, axis=-1)
        ok = r <= 1e-8 * (1 + np.linalg.norm(b, axis=-1))
    ok &= np.all(np.isfinite(x), axis=-1)
    return np.where(ok[:, None], x, 0.0), ok


def track(
    system: QuadricHomotopy,
    z0: np.ndarray,
    *,
    step0: float = 0.02,
    step_min: float = 1e-7,
    step_max: float = 0.1,
    max_steps: int = 2000,
    corrector_tol: float = 1e-9,
    predictor_tol: float = 1e-3,
    blowup: float = 1e8,
    diverging: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> PathResult:
    """Track every path of ``system`` from ``z0 (P, n)`` at s = 0 to s = 1.

    A step is accepted when the first Newton correction is below ``predictor_tol`` (relative
    to ``1 + |z|``, which keeps the predictor close to its own path and prevents jumps
    between paths) and three Newton iterations converge to ``corrector_tol``; the step then
    grows by 1.5x after two consecutive successes, and halves on a failure. A path fails when
    its step falls below ``step_min``, its norm exceeds ``blowup`` (a solution at infinity of
    a non-generic target), ``diverging(z, s)`` (bool per path, optional) flags it as heading to
    a known degenerate component, or it uses ``max_steps``.
    """
    z0 = np.array(z0, dtype=complex)
    z = z0.copy()
    P, n = z.shape
    s = np.zeros(P)
    ds = np.full(P, step0)
    streak = np.zeros(P, dtype=int)
    steps = np.zeros(P, dtype=int)
    failed = np.zeros(P, dtype=bool)
    done = np.zeros(P, dtype=bool)
    reason = np.zeros(P, dtype=int)
    parked = np.zeros(P, dtype=bool)
    z_fail = np.zeros_like(z)
    s_fail = np.zeros(P)
    K = system.K
    for _ in range(max_steps):
        active = ~(done | failed)
        if not active.any():
            break
        # Work only on the groups that still have active paths (and, when one group is
        # left or few paths remain, only on the active paths): finished paths cost nothing.
        act = np.flatnonzero(active)
        groups = np.unique(act // K)
        if len(groups) == 1:
            rows = act
        elif len(act) < 0.25 * len(groups) * K:
            rows, groups = act, act // K  # stragglers: one row each
        else:
            rows = (groups[:, None] * K + np.arange(K)).ravel()
        zi, si = z[rows], s[rows]
        acti = active[rows]
        h = np.where(acti, np.minimum(ds[rows], 1.0 - si), 0.0)

        def tangent(
            zz: np.ndarray, ss: np.ndarray, groups: np.ndarray = groups
        ) -> tuple[np.ndarray, np.ndarray]:
            _, J, Hs = system.evaluate(zz, ss, groups)
            return _solve(J, -Hs)

        k1, ok1 = tangent(zi, si)
        k2, ok2 = tangent(zi + 0.5 * h[:, None] * k1, si + 0.5 * h)
        k3, ok3 = tangent(zi + 0.5 * h[:, None] * k2, si + 0.5 * h)
        k4, ok4 = tangent(zi + h[:, None] * k3, si + h)
        zp = zi + (h[:, None] / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        sp = si + h
        ok = ok1 & ok2 & ok3 & ok4
        scale = 1.0 + np.linalg.norm(zp, axis=-1)
        first = last = np.zeros(len(rows))
        for it in range(3):
            H, J, _ = system.evaluate(zp, sp, groups)
            dz, okn = _solve(J, H)
            ok &= okn
            zp = zp - dz
            last = np.linalg.norm(dz, axis=-1)
            if it == 0:
                first = last
        good_i = (
            acti
            & ok
            & (first <= predictor_tol * scale)
            & (last <= corrector_tol * scale)
            & np.all(np.isfinite(zp), axis=-1)
        )
        good = np.zeros(P, dtype=bool)
        good[rows[good_i]] = True
        z[rows[good_i]] = zp[good_i]
        s[rows[good_i]] = np.where(1.0 - sp[good_i] <= 1e-14, 1.0, sp[good_i])
        steps[good] += 1
        streak[good] += 1
        grow = good & (streak >= 2)
        ds[grow] = np.minimum(ds[grow] * 1.5, step_max)
        streak[grow] = 0
        rej = active & ~good
        ds[rej] *= 0.5
        streak[rej] = 0
        done |= s >= 1.0
        norms = np.linalg.norm(z, axis=-1)
        live = ~(done | failed)
        for code, cond in (
            (STALLED, ds < step_min),
            (BLOWUP, norms > blowup),
            (DIVERGING, diverging(z, s) if diverging is not None else np.zeros(P, dtype=bool)),
        ):
            hit = live & cond
            reason[hit] = code
            failed |= hit
            live &= ~hit
        newly = failed & ~parked
        if newly.any():
            # Park failed paths at their (nonsingular) start point so that the batched linear
            # algebra stays well conditioned; their last point is kept for the result.
            z_fail[newly], s_fail[newly] = z[newly], s[newly]
            z[newly], s[newly] = z0[newly], 0.0
            parked |= newly
    # Final Newton refinement at s = 1 for the paths that arrived.
    ones = np.ones(P)
    for _ in range(3):
        H, J, _ = system.evaluate(z, ones)
        dz, okn = _solve(J, H)
        upd = done & okn
        z[upd] -= dz[upd]
        steps[upd] += 1
    H, J, _ = system.evaluate(z, ones)
    residual = np.max(np.abs(H), axis=-1)
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(J)
    cond = np.where(np.isfinite(cond), cond, np.inf)
    z[parked], s[parked] = z_fail[parked], s_fail[parked]
    if parked.any():
        # Failed paths: residual of the *target* system at the point where they stopped.
        Hf, _, _ = system.evaluate(z, ones)
        with np.errstate(all="ignore"):
            rf = np.max(np.abs(Hf), axis=-1)
        residual[parked] = np.where(np.isfinite(rf), rf, np.finfo(float).max)[parked]
    cond[parked] = np.inf
    success = done & np.all(np.isfinite(z), axis=-1) & (residual <= 1e-8 * (1 + np.linalg.norm(z, axis=-1)))
    reason[~(done | failed)] = MAX_STEPS
    reason[done & ~success] = SINGULAR_END
    return PathResult(z=z, s=s, success=success, steps=steps, residual=residual, cond=cond, reason=reason)
