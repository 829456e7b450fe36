"""Local Stewart FK: Newton continuation of one assembly mode from the previous pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.stewart._euler import wrap_angles
from kinematics.stewart._legs import _rho_and_jacobian


@dataclass(frozen=True)
class TrackedPose:
    """Result of the local solver: ``pose (*batch, 6)`` real; ``success``, ``iterations``,
    ``residual`` (max |rho(pose) - rho|) per batch element."""

    pose: np.ndarray
    success: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray


def _newton(
    a: np.ndarray,
    b: np.ndarray,
    rho: np.ndarray,
    x0: np.ndarray,
    max_iter: int = 20,
    tol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched Newton on rho(x) = rho from x0; returns (x, iterations, residual, J_pose)."""
    x = np.array(x0, dtype=float)
    it = np.zeros(x.shape[:-1], dtype=int)
    r, J = _rho_and_jacobian(a, b, x)
    F = r - rho
    resid = np.max(np.abs(F), axis=-1)
    for _ in range(max_iter):
        active = resid > tol
        if not active.any():
            break
        with np.errstate(all="ignore"):
            try:
                dx = np.linalg.solve(J, F[..., None])[..., 0]
            except np.linalg.LinAlgError:  # an exactly singular Jacobian somewhere
                dx = (np.linalg.pinv(J) @ F[..., None])[..., 0]
        dx = np.where(np.isfinite(dx), dx, 0.0)
        # Limit the step (no jumps to another assembly mode far away).
        nrm = np.linalg.norm(dx, axis=-1, keepdims=True)
        dx = np.where(nrm > 0.2, dx * (0.2 / np.maximum(nrm, 1e-300)), dx)
        x = np.where(active[..., None], x - dx, x)
        it = it + active
        r, J = _rho_and_jacobian(a, b, x)
        F = r - rho
        resid = np.max(np.abs(F), axis=-1)
    return x, it, resid, J


def forward_tracking(
    a: np.ndarray, b: np.ndarray, rho: np.ndarray, previous: np.ndarray, max_iter: int = 20
) -> TrackedPose:
    """Continue the assembly mode of ``previous`` poses ``(*batch, 6)`` to leg lengths
    ``rho (*batch, 6)`` (damped Newton, ~0.1 ms per iteration). ``success`` also requires
    that det_jpose kept its sign (the mode did not jump across a singularity)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    previous = np.asarray(previous, dtype=float)
    x, it, resid, J = _newton(a, b, rho, previous, max_iter=max_iter)
    scale = 1.0 + np.max(np.abs(a)) + np.max(np.abs(b))
    # det_jpose = det(J_pose) / cos(beta), from the Jacobians Newton already has.
    d_new = np.linalg.det(J) * np.sign(np.cos(x[..., 4]))
    d_old = np.linalg.det(_rho_and_jacobian(a, b, previous)[1]) * np.sign(np.cos(previous[..., 4]))
    same_side = np.sign(d_new) == np.sign(d_old)
    success = (resid <= 1e-10 * scale) & same_side
    return TrackedPose(pose=wrap_angles(x), success=success, iterations=it, residual=resid)


def track_trajectory(
    a: np.ndarray, b: np.ndarray, rho_path: np.ndarray, pose0: np.ndarray, max_halvings: int = 6
) -> TrackedPose:
    """Follow one assembly mode along joints ``rho_path (steps, 6)`` from ``pose0 (6,)``
    (the mode at ``rho_path[0]``); a failed step is subdivided up to ``max_halvings`` times.
    Returns poses ``(steps, 6)``; after the first failure the remaining steps fail too."""
    steps = len(rho_path)
    out = np.zeros((steps, 6))
    success = np.zeros(steps, dtype=bool)
    iters = np.zeros(steps, dtype=int)
    resid = np.full(steps, np.inf)
    first = forward_tracking(a, b, rho_path[0], pose0)
    out[0], success[0], iters[0], resid[0] = first.pose, first.success, first.iterations, first.residual
    x = first.pose
    prev_rho = rho_path[0]
    for k in range(1, steps):
        if not success[k - 1]:
            break
        r = _subdivided(a, b, prev_rho, rho_path[k], x, max_halvings)
        out[k], success[k], iters[k], resid[k] = r.pose, r.success, r.iterations, r.residual
        x, prev_rho = r.pose, rho_path[k]
    return TrackedPose(pose=out, success=success, iterations=iters, residual=resid)


def _subdivided(
    a: np.ndarray, b: np.ndarray, r0: np.ndarray, r1: np.ndarray, x: np.ndarray, depth: int
) -> TrackedPose:
    r = forward_tracking(a, b, r1, x)
    if r.success or depth == 0:
        return r
    mid = 0.5 * (r0 + r1)
    h = _subdivided(a, b, r0, mid, x, depth - 1)
    if not h.success:
        return h
    r2 = _subdivided(a, b, mid, r1, h.pose, depth - 1)
    return TrackedPose(r2.pose, r2.success, h.iterations + r2.iterations, r2.residual)
