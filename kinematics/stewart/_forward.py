"""Complete Stewart FK: parameter homotopy from a generic start system (every assembly mode)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from kinematics import homotopy
from kinematics.stewart._euler import wrap_angles
from kinematics.stewart._soma import _leg_quadrics, pose_from_soma
from kinematics.stewart._tracking import _newton

#: Imaginary parts (relative) below this count as a real assembly mode.
REAL_TOL = 1e-6
#: Two solutions closer than this (pose features) are one multiple solution.
MERGE_TOL = 1e-6
#: Seed of the generic start system (reproducible results).
START_SEED = 20180705
#: |det_jpose| below this on a whole slice: the plane is singular everywhere (no curves).
IDENTICALLY_SINGULAR = 1e-10
#: Number of complex solutions of the general Stewart platform (Raghavan 1993).
GENERIC_COUNT = 40


@dataclass(frozen=True)
class StartSystem:
    """A generic complex Stewart platform and its 40 solutions (the homotopy start).

    ``a, b (6, 3)``, ``c (6,)`` complex parameters; ``h (8,)`` the affine patch;
    ``z (40, 8)`` the solutions on the patch; ``total_degree_paths``: paths tracked to get them.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    h: np.ndarray
    z: np.ndarray
    total_degree_paths: int


def _dedupe(z: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    keep: list[int] = []
    for i in range(len(z)):
        if all(np.linalg.norm(z[i] - z[j]) > tol * (1 + np.linalg.norm(z[i])) for j in keep):
            keep.append(i)
    return z[keep]


def _at_infinity(z: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Paths heading, near the end, to e = 0 (s > 0.9; the excess component of the soma
    formulation, where the 88 non-solution paths of the total-degree homotopy end) or to
    e.e = 0 (s > 0.99; poses at infinity, where the missing solutions of non-generic designs
    such as the 6-3 go). The e.e threshold, 1e-9 of |z|^2, is a platform ~3e4 times the
    design away: general designs do have complex solutions with |p| in the thousands
    (measured), which a looser threshold would drop. Returns bool (P,)."""
    nz2 = np.sum(np.abs(z) ** 2, axis=-1)
    ne2 = np.sum(np.abs(z[:, :4]) ** 2, axis=-1)
    ee = np.abs(np.sum(z[:, :4] ** 2, axis=-1))
    return ((s > 0.9) & (ne2 < 1e-8 * nz2)) | ((s > 0.99) & (ee < 1e-9 * nz2))


@functools.cache
def start_system(seed: int = START_SEED) -> StartSystem:
    """All 40 solutions of a random complex Stewart platform, computed on first use (~1 s).

    Total-degree homotopy in P^7: start system ``z_k^2 - z_7^2 = 0`` (k = 0..6, 2^7 = 128
    paths) times a random gamma, to the seven quadrics of the random platform. 40 paths end
    at finite nonsingular solutions; the other 88 go to the excess component e = 0,
    g.g = 0 and are discarded. Retries with new random data if a count other than 40 comes
    out (never observed), so the result is certified by the known Bezout-like count.
    """
    rng = np.random.default_rng(seed)
    for _ in range(8):
        a = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        b = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        c = rng.normal(size=6) + 1j * rng.normal(size=6)
        h = rng.normal(size=8) + 1j * rng.normal(size=8)
        gamma = np.exp(2j * np.pi * rng.uniform())
        Qt, _, _ = _leg_quadrics(a, b, c, a, b, c)
        D = np.zeros((7, 8, 8), dtype=complex)
        for k in range(7):
            D[k, k, k] = 1.0
            D[k, 7, 7] = -1.0
        signs = np.array(np.meshgrid(*([[1.0, -1.0]] * 7), indexing="ij")).reshape(7, -1).T
        v = np.concatenate([signs, np.ones((len(signs), 1))], axis=-1).astype(complex)
        z0 = v / (v @ h)[:, None]
        P = len(z0)
        # Groups of 16 paths keep each matrix product below OpenBLAS's threading threshold
        # (threaded small GEMMs are ~30x slower on a loaded 2-core machine).
        G = P // 16
        system = homotopy.QuadricHomotopy(
            Q0=np.repeat((gamma * D)[None], G, axis=0),
            Q1=np.repeat((Qt - gamma * D)[None], G, axis=0),
            Q2=np.zeros((G, 7, 8, 8)),
            h=h,
            paths_per_group=16,
        )
        res = homotopy.track(system, z0, step_min=1e-6, max_steps=1500, diverging=_at_infinity)
        ok = res.success & (res.cond < 1e8)
        _, _, finite = pose_from_soma(res.z)
        sols = _dedupe(res.z[ok & finite])
        if len(sols) == GENERIC_COUNT:
            return StartSystem(a=a, b=b, c=c, h=h, z=sols, total_degree_paths=P)
    raise RuntimeError("total-degree homotopy did not give 40 solutions")  # pragma: no cover


@dataclass(frozen=True)
class StewartForward:
    """All 40 FK solutions (assembly modes) of a batch, complex ones included.

    ``pose`` complex ``(*batch, 40, 6)``; ``real``, ``success`` bool ``(*batch, 40)``;
    ``multiplicity`` int ``(*batch, 40)``; ``iterations`` int ``(*batch, 40)`` (accepted
    continuation steps plus Newton iterations); ``residual`` float ``(*batch, 40)``: for
    real solutions max |rho(pose) - rho| after polishing, else the homotopy residual.
    Successful real solutions come first (highest z first), then complex ones, then the
    paths that failed or went to infinity (non-generic designs such as 6-3 platforms have
    fewer than 40 finite solutions); failed entries have ``pose`` 0 and ``success`` False.
    ``soma`` complex ``(*batch, 40, 8)``: the homotopy end points (same order), for a
    :class:`WarmStart`.
    """

    soma: np.ndarray
    pose: np.ndarray
    real: np.ndarray
    success: np.ndarray
    multiplicity: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray


@dataclass(frozen=True)
class WarmStart:
    """A complete FK solution set to continue from (same design): leg lengths ``rho (6,)``,
    the soma end points ``soma (40, 8)`` on the start patch and ``success (40,)``, as
    returned in :class:`StewartForward` by a previous :func:`forward`."""

    rho: np.ndarray
    soma: np.ndarray
    success: np.ndarray


def _leg_c(a: np.ndarray, b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    return np.sum(a * a, axis=-1) + np.sum(b * b, axis=-1) - rho**2


def _warm_paths(
    a1: np.ndarray, b1: np.ndarray, rho: np.ndarray, warm: WarmStart
) -> homotopy.PathResult | None:
    """Continue every solution of ``warm`` to leg lengths ``rho (6,)``: parameter homotopy in
    c with a complex detour, c(s) = (1 - s) c_prev + s c + gamma s (1 - s) delta (a random
    complex delta keeps the path off the real discriminant, so no two solutions meet on
    the way). None (use the full solve) unless every continued path arrives, none of them
    coincide and the number of solutions is unchanged."""
    st = start_system()
    idx = np.flatnonzero(warm.success)
    if len(idx) == 0 or warm.soma.shape != (len(st.z), 8):
        return None
    c0, c1 = _leg_c(a1, b1, np.asarray(warm.rho, dtype=float)), _leg_c(a1, b1, rho)
    Q0, Q1, Q2 = _leg_quadrics(a1, b1, c0[None], a1, b1, c1[None])
    rng = np.random.default_rng(START_SEED)
    delta = (rng.normal(size=6) + 1j * rng.normal(size=6)) * (np.max(np.abs(c1 - c0)) + 1e-3)
    bump = np.zeros((1, 7, 8, 8), dtype=complex)
    bump[0, :6, :4, :4] = delta[:, None, None] * np.eye(4)
    Q1, Q2 = Q1 + bump, Q2 - bump
    system = homotopy.QuadricHomotopy(Q0=Q0, Q1=Q1, Q2=Q2, h=st.h, paths_per_group=len(idx))
    res = homotopy.track(
        system, warm.soma[idx], max_steps=400, step_min=1e-6, step0=0.1, diverging=_at_infinity
    )
    _, _, finite = pose_from_soma(res.z)
    if not np.all(res.success & finite & (res.cond < 1e10)) or len(_dedupe(res.z)) != len(idx):
        return None
    m = len(st.z)
    z = np.array(warm.soma, dtype=complex)
    z[idx] = res.z
    success = np.zeros(m, dtype=bool)
    success[idx] = True
    steps = np.zeros(m, dtype=int)
    steps[idx] = res.steps
    residual = np.full(m, np.finfo(float).max)
    residual[idx] = res.residual
    cond = np.full(m, np.inf)
    cond[idx] = res.cond
    reason = np.full(m, homotopy.DIVERGING)
    reason[idx] = 0
    return homotopy.PathResult(
        z=z, s=np.ones(m), success=success, steps=steps, residual=residual, cond=cond, reason=reason
    )


def forward(a: np.ndarray, b: np.ndarray, rho: np.ndarray, warm: WarmStart | None = None) -> StewartForward:
    """FK by parameter homotopy from :func:`start_system`: every assembly mode of leg lengths
    ``rho (*batch, 6)`` for the real design ``a, b (6, 3)``; no starting guess.

    ``warm`` (single ``rho (6,)`` only): a complete solution set of the same design at
    nearby leg lengths; its solutions are continued (a short homotopy, ~5x faster) and the
    full solve runs instead whenever that continuation is not clean (:func:`_warm_paths`).
    """
    st = start_system()
    rho = np.asarray(rho, dtype=float)
    batch = rho.shape[:-1]
    B = int(np.prod(batch, dtype=int))
    rho2 = rho.reshape(B, 6)
    a1 = np.asarray(a, dtype=float)
    b1 = np.asarray(b, dtype=float)
    m = len(st.z)
    res = _warm_paths(a1, b1, rho, warm) if warm is not None and rho.shape == (6,) else None
    if res is None:
        c1 = _leg_c(a1, b1, rho2)  # (B, 6)
        Q0, Q1, Q2 = _leg_quadrics(st.a, st.b, st.c[None, :], a1, b1, c1)  # (B, 7, 8, 8)
        system = homotopy.QuadricHomotopy(Q0=Q0, Q1=Q1, Q2=Q2, h=st.h, paths_per_group=m)
        z0 = np.tile(st.z, (B, 1))
        res = homotopy.track(system, z0, max_steps=1000, step_min=1e-6, diverging=_at_infinity)
        res = _retry_stalled(res, z0, Q0, Q1, Q2, st.h, m)
    pose, _, finite = pose_from_soma(res.z)
    ok = res.success & finite & (res.cond < 1e10)
    pose = pose.reshape(B, m, 6)
    ok = ok.reshape(B, m)
    iters = res.steps.reshape(B, m)
    hres = res.residual.reshape(B, m)
    scale = 1.0 + np.max(np.abs(a1)) + np.max(np.abs(b1))
    imag = np.max(np.abs(pose.imag) / np.array([scale] * 3 + [1.0] * 3), axis=-1)
    real = ok & (imag <= REAL_TOL)
    # Polish the real solutions in pose space (real Newton on rho(pose) = rho).
    xr = np.where(real[..., None], pose.real, 0.0)
    target = np.broadcast_to(rho2[:, None, :], xr.shape)
    polished, n_it, resid, _ = _newton(a1, b1, target, wrap_angles(xr), max_iter=8)
    good = real & (resid <= 1e-9 * scale)
    pose = np.where(real[..., None], np.where(good[..., None], polished, xr) + 0j, pose)
    residual = np.where(real, resid, hres)
    iters = iters + np.where(real, n_it, 0)
    pose = np.where(ok[..., None], pose, 0.0)
    # Order: real (highest z first), complex (by Re z, then Im z), failed -- independent of
    # the path order, so warm and full solves list the same solutions the same way.
    cls = np.where(real, 0, np.where(ok, 1, 2))
    zr = np.round(pose.real[..., 2], 9)
    zi = np.round(pose.imag[..., 2], 9)
    order = np.lexsort((zi, np.where(real, -zr, zr), cls), axis=-1)
    take = functools.partial(np.take_along_axis, indices=order, axis=-1)
    pose = np.take_along_axis(pose, order[..., None], axis=-2)
    soma = np.take_along_axis(res.z.reshape(B, m, 8), order[..., None], axis=-2)
    real, ok, iters, residual = take(real), take(ok), take(iters), take(residual)
    mult = _multiplicity(pose, ok, scale)
    return StewartForward(
        soma=soma.reshape(*batch, m, 8),
        pose=pose.reshape(*batch, m, 6),
        real=real.reshape(*batch, m),
        success=ok.reshape(*batch, m),
        multiplicity=mult.reshape(*batch, m),
        iterations=iters.reshape(*batch, m),
        residual=residual.reshape(*batch, m),
    )


def _retry_stalled(
    res: homotopy.PathResult,
    z0: np.ndarray,
    Q0: np.ndarray,
    Q1: np.ndarray,
    Q2: np.ndarray,
    h: np.ndarray,
    m: int,
) -> homotopy.PathResult:
    """Track again, with 3x smaller steps and a 10x stricter predictor test, the paths that
    stalled or ran out of steps (not those that went to infinity, which non-generic designs
    such as the 6-3 legitimately have); keep the new end points that arrived."""
    bad = np.flatnonzero(np.isin(res.reason, (homotopy.STALLED, homotopy.MAX_STEPS)))
    if len(bad) == 0:
        return res
    grp = bad // m
    system = homotopy.QuadricHomotopy(Q0=Q0[grp], Q1=Q1[grp], Q2=Q2[grp], h=h, paths_per_group=1)
    again = homotopy.track(
        system,
        z0[bad],
        step0=0.005,
        step_max=0.03,
        predictor_tol=1e-4,
        max_steps=3000,
        step_min=1e-8,
        diverging=_at_infinity,
    )
    fields = {
        k: np.array(getattr(res, k)) for k in ("z", "s", "success", "steps", "residual", "cond", "reason")
    }
    fixed = again.success
    steps = fields["steps"][bad] + again.steps
    for k in fields:
        fields[k][bad[fixed]] = getattr(again, k)[fixed]
    fields["steps"][bad] = steps
    return homotopy.PathResult(**fields)


def _multiplicity(pose: np.ndarray, ok: np.ndarray, scale: float) -> np.ndarray:
    f = np.concatenate([pose[..., :3] / scale, np.exp(1j * pose[..., 3:])], axis=-1)
    d = np.linalg.norm(f[..., :, None, :] - f[..., None, :, :], axis=-1)
    close = (d <= MERGE_TOL) & ok[..., :, None] & ok[..., None, :]
    return np.where(ok, close.sum(axis=-1), 0)
