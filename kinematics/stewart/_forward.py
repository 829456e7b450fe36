"""Complete Stewart FK: parameter homotopy from a generic start system (every assembly mode)."""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass

import numpy as np

from kinematics.stewart._euler import wrap_angles
from kinematics.stewart._legs import inverse
from kinematics.stewart._paths import SHORT_STEPS, Endpoints, design_planes, missing_images, solve_paths
from kinematics.stewart._soma import pose_from_soma
from kinematics.stewart._start import GENERIC_COUNT, START_SEED, StartSystem, start_system
from kinematics.stewart._tracking import _newton

#: Imaginary parts (relative) below this count as a real assembly mode.
REAL_TOL = 1e-6
#: Two solutions closer than this (pose features) are one multiple solution.
MERGE_TOL = 1e-6


@dataclass(frozen=True)
class StewartForward:
    """All 40 FK solutions (assembly modes) of a batch, complex ones included.

    ``pose`` complex ``(*batch, 40, 6)``; ``real``, ``success`` bool ``(*batch, 40)``;
    ``multiplicity`` int ``(*batch, 40)``; ``iterations`` int ``(*batch, 40)`` (accepted
    continuation steps plus Newton iterations); ``residual`` float ``(*batch, 40)``: for
    real solutions max |rho(pose) - rho| after polishing, else the homotopy residual;
    ``condition`` float ``(*batch, 40)``: condition number of the soma system's Jacobian at
    the solution (inf where none); ``at_infinity`` bool ``(*batch, 40)``: the path went to a
    pose at infinity (projective end game), as non-generic designs (e.g. the 6-3) do.
    Successful real solutions come first (highest z first), then complex ones, then the
    paths at infinity or failed (non-generic designs such as 6-3 platforms have fewer than
    40 finite solutions); those entries have ``pose`` 0 and ``success`` False.
    ``soma`` complex ``(*batch, 40, 8)``: the homotopy end points (same order), for a
    :class:`WarmStart`; ``repaired`` int ``batch``: solutions restored by the conjugate or
    mirror symmetry.
    """

    soma: np.ndarray
    pose: np.ndarray
    real: np.ndarray
    success: np.ndarray
    multiplicity: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    condition: np.ndarray
    at_infinity: np.ndarray
    repaired: np.ndarray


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


@functools.cache
def _detour_direction() -> np.ndarray:
    rng = np.random.default_rng(START_SEED)
    return rng.normal(size=6) + 1j * rng.normal(size=6)


def _warm_paths(
    a: np.ndarray, b: np.ndarray, rho: np.ndarray, warm: WarmStart, st: StartSystem
) -> Endpoints | None:
    """Continue every solution of ``warm`` to leg lengths ``rho (6,)``: parameter homotopy in
    c with a complex detour, c(s) = (1 - s) c_prev + s c + s (1 - s) delta (a random complex
    delta keeps the path off the real discriminant, so no two solutions meet on the way).
    None (use the full solve) unless every continued path arrives at a finite end point,
    none coincide and the set is closed under the design's symmetries (conjugation, mirror)."""
    idx = np.flatnonzero(warm.success)
    m = len(st.z)
    if len(idx) == 0 or warm.soma.shape != (m, 8):
        return None
    c0, c1 = _leg_c(a, b, np.asarray(warm.rho, dtype=float)), _leg_c(a, b, rho)
    delta = _detour_direction() * (np.max(np.abs(c1 - c0)) + 1e-3)
    planes = design_planes(a, b)
    e = solve_paths(
        a, b, c0, st.h, warm.soma[idx], a, b, c1[None], planes=planes, detour=delta, first=SHORT_STEPS
    )
    if not e.finite.all() or e.repaired[0] or missing_images(e.z[0], st.h, planes):
        return None

    def spread(x: np.ndarray, fill: object) -> np.ndarray:
        out = np.full((1, m, *x.shape[2:]), fill, dtype=x.dtype)
        out[0, idx] = x[0]
        return out

    z = spread(e.z, 0j)
    z[0, ~warm.success] = warm.soma[~warm.success]
    return Endpoints(
        z=z,
        finite=spread(e.finite, False),
        at_infinity=spread(np.ones_like(e.finite), True),
        steps=spread(e.steps, 0),
        residual=spread(e.residual, np.inf),
        condition=spread(e.condition, np.inf),
        repaired=e.repaired,
    )


def forward(a: np.ndarray, b: np.ndarray, rho: np.ndarray, warm: WarmStart | None = None) -> StewartForward:
    """FK by parameter homotopy from :func:`start_system`: every assembly mode of leg lengths
    ``rho (*batch, 6)`` for the real design ``a, b (6, 3)``; no starting guess.

    ``warm`` (single ``rho (6,)`` only): a complete solution set of the same design at
    nearby leg lengths; its solutions are continued (a short homotopy) and the full solve
    runs instead whenever that continuation is not clean (:func:`_warm_paths`).
    """
    st = start_system()
    rho = np.asarray(rho, dtype=float)
    batch = rho.shape[:-1]
    B = int(np.prod(batch, dtype=int))
    rho2 = rho.reshape(B, 6)
    a1 = np.asarray(a, dtype=float)
    b1 = np.asarray(b, dtype=float)
    m = len(st.z)
    e = _warm_paths(a1, b1, rho, warm, st) if warm is not None and rho.shape == (6,) else None
    if e is None:
        e = solve_paths(st.a, st.b, st.c[None, :], st.h, st.z, a1, b1, _leg_c(a1, b1, rho2))
    ok = e.finite
    with np.errstate(all="ignore"):
        pose, _, _ = pose_from_soma(e.z)
    pose = np.where(ok[..., None] & np.all(np.isfinite(pose), axis=-1, keepdims=True), pose, 0.0)
    iters = e.steps.copy()
    scale = 1.0 + np.max(np.abs(a1)) + np.max(np.abs(b1))
    imag = np.max(np.abs(pose.imag) / np.array([scale] * 3 + [1.0] * 3), axis=-1)
    real = ok & (imag <= REAL_TOL)
    # Polish the real solutions in pose space (real Newton on rho(pose) = rho).
    residual = e.residual.copy()
    if real.any():
        rows, cols = np.nonzero(real)
        xr = wrap_angles(pose[rows, cols].real)
        polished, n_it, resid, _ = _newton(a1, b1, rho2[rows], xr, max_iter=8)
        good = resid <= 1e-9 * scale
        pose[rows, cols] = np.where(good[:, None], polished, xr) + 0j
        residual[rows, cols] = resid
        iters[rows, cols] += n_it
    # Order: real (highest z first), complex (by Re z, then Im z), then at infinity or failed
    # -- independent of the path order, so warm and full solves list the same solutions the
    # same way.
    cls = np.where(real, 0, np.where(ok, 1, 2))
    zr = np.round(pose.real[..., 2], 9)
    zi = np.round(pose.imag[..., 2], 9)
    order = np.lexsort((zi, np.where(real, -zr, zr), cls), axis=-1)
    take = functools.partial(np.take_along_axis, indices=order, axis=-1)
    pose = np.take_along_axis(pose, order[..., None], axis=-2)
    soma = np.take_along_axis(e.z, order[..., None], axis=-2)
    real, ok, iters, residual = take(real), take(ok), take(iters), take(residual)
    cond, at_inf = take(e.condition), take(e.at_infinity & ~e.finite)
    mult = _multiplicity(pose, ok, scale)
    return StewartForward(
        soma=soma.reshape(*batch, m, 8),
        pose=pose.reshape(*batch, m, 6),
        real=real.reshape(*batch, m),
        success=ok.reshape(*batch, m),
        multiplicity=mult.reshape(*batch, m),
        iterations=iters.reshape(*batch, m),
        residual=residual.reshape(*batch, m),
        condition=cond.reshape(*batch, m),
        at_infinity=at_inf.reshape(*batch, m),
        repaired=e.repaired.reshape(batch),
    )


def warm_up() -> float:
    """Compile (or load from numba's on-disk cache) the tracker's kernels and compute the
    start system, by one complete FK of a small seeded design, so that the first real solve
    does not wait for them (~9 s with the compiler on a quiet machine, ~0.5 s from the
    cache). Returns the seconds it took."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(START_SEED)
    a = rng.uniform(-1, 1, (6, 3))
    b = rng.uniform(-1, 1, (6, 3))
    forward(a, b, inverse(a, b, np.array([0.1, -0.1, 1.5, 0.2, -0.1, 0.3])))
    return time.perf_counter() - t0


def _multiplicity(pose: np.ndarray, ok: np.ndarray, scale: float) -> np.ndarray:
    f = np.concatenate([pose[..., :3] / scale, np.exp(1j * pose[..., 3:])], axis=-1)
    d = np.linalg.norm(f[..., :, None, :] - f[..., None, :, :], axis=-1)
    close = (d <= MERGE_TOL) & ok[..., :, None] & ok[..., None, :]
    return np.where(ok, close.sum(axis=-1), 0)


__all__ = [
    "GENERIC_COUNT",
    "StartSystem",
    "StewartForward",
    "WarmStart",
    "forward",
    "start_system",
    "warm_up",
]
