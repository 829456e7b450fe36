"""One assembly mode continued to new leg lengths, with a verdict on whether it is the same mode.

The lab moves the displayed solution by this short continuation instead of the complete
40-path homotopy. From a real pose ``x0`` (its leg lengths ``rho0 = rho(x0)``, eq. 7.10)
the legs go along the segment ``rho(s) = rho0 + s (rho1 - rho0)``; each step is Newton on
``rho(x) = rho(s)`` from the previous point, whose first step is the Euler predictor. A step
is accepted only when

* every Newton step is at most :data:`CONTRACTION` times the previous one (the linear model
  is good from the first step on: the iterates stay in the quadratic basin of one root,
  instead of wandering to another mode's basin),
* the first step is at most :data:`MAX_STEP` (pose units: lengths over the design scale,
  angles in radians), and
* ``det J_pose`` keeps its sign (the path did not cross a parallel singularity, where two
  modes meet).

A rejected step is halved; more than :data:`MAX_STEPS` steps, or a step below
:data:`MIN_STEP`, is a failed track (near a singularity the modes are close and the
continuation would be ambiguous): the caller then runs the complete FK.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.stewart._euler import wrap_angles
from kinematics.tracking import ModeTrack

#: Each Newton step at most this fraction of the one before (else the step is halved).
CONTRACTION = 0.25
#: Largest first Newton step of one continuation step (scaled pose units).
MAX_STEP = 0.1
#: Continuation steps allowed before the track is given up.
MAX_STEPS = 12
#: Smallest step in s (after halvings) before the track is given up.
MIN_STEP = 1.0 / 64
#: Newton iterations per continuation step.
MAX_ITER = 8
#: Converged: max |rho(x) - rho| at most this times the design scale.
TOL = 1e-13


def _rho_and_jacobian(a: np.ndarray, b: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg lengths ``(6,)`` and d rho / d pose ``(6, 6)`` at one real pose ``x (6,)``: the
    single-pose form of :func:`kinematics.stewart._legs._rho_and_jacobian` (scalar
    trigonometry, no batch axes: a few times faster on the lab's event path)."""
    ca, sa = math.cos(x[3]), math.sin(x[3])
    cb, sb = math.cos(x[4]), math.sin(x[4])
    cg, sg = math.cos(x[5]), math.sin(x[5])
    R = np.array(
        [
            [cb * cg, -cb * sg, sb],
            [sa * sb * cg + ca * sg, -sa * sb * sg + ca * cg, -sa * cb],
            [-ca * sb * cg + sa * sg, ca * sb * sg + sa * cg, ca * cb],
        ]
    )
    Rb = b @ R.T
    l = Rb + x[:3] - a
    rho = np.sqrt(np.einsum("ij,ij->i", l, l))
    n = l / rho[:, None]
    W = np.array([[1.0, 0.0, R[0, 2]], [0.0, ca, R[1, 2]], [0.0, sa, R[2, 2]]])
    J = np.empty((6, 6))
    J[:, :3] = n
    J[:, 3:] = np.cross(Rb, n) @ W
    return rho, J


def _signed_det(J: np.ndarray, x: np.ndarray) -> float:
    """det J_pose / |cos(beta)| sign-wise: the sign of det_jpose (free of the Euler chart)."""
    return float(np.linalg.det(J) * np.sign(np.cos(x[4])))


def _newton_step(
    a: np.ndarray, b: np.ndarray, x: np.ndarray, rho: np.ndarray, weights: np.ndarray, tol: float
) -> tuple[np.ndarray | None, np.ndarray, int, str]:
    """Newton on rho(x) = rho from ``x`` with the contraction test; returns (x or None,
    its Jacobian, iterations, reason)."""
    r, J = _rho_and_jacobian(a, b, x)
    previous = np.inf
    for it in range(MAX_ITER):
        F = r - rho
        if np.max(np.abs(F)) <= tol:
            return x, J, it, ""
        try:
            dx = np.linalg.solve(J, F)
        except np.linalg.LinAlgError:
            return None, J, it, "singular Jacobian"
        n = float(np.max(np.abs(dx) * weights))
        if not np.isfinite(n):
            return None, J, it, "singular Jacobian"
        if it == 0 and n > MAX_STEP:
            return None, J, it, "step too large"
        if n > CONTRACTION * previous and n > 1e-14:
            return None, J, it, "Newton does not contract"
        x = x - dx
        r, J = _rho_and_jacobian(a, b, x)
        previous = n
        if n <= 1e-15:
            return x, J, it + 1, ""
    F = r - rho
    if np.max(np.abs(F)) <= tol:
        return x, J, MAX_ITER, ""
    return None, J, MAX_ITER, "Newton did not converge"


def track_mode(a: np.ndarray, b: np.ndarray, x0: np.ndarray, rho1: np.ndarray) -> ModeTrack:
    """Continue the real assembly mode ``x0 (6,)`` (pose; its legs are ``rho(x0)``) to leg
    lengths ``rho1 (6,)`` for the design ``a, b (6, 3)``; see the module docstring for the
    acceptance tests. Never raises on a numeric failure: ``success`` False with a reason."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    rho1 = np.asarray(rho1, dtype=float)
    if x0.shape != (6,) or rho1.shape != (6,) or a.shape != (6, 3) or b.shape != (6, 3):
        raise ValueError("track_mode takes one pose (6,), leg lengths (6,) and a, b (6, 3)")
    scale = 1.0 + float(np.max(np.abs(a)) + np.max(np.abs(b)))
    weights = np.array([1.0 / scale] * 3 + [1.0] * 3)
    tol = TOL * scale
    rho0, J = _rho_and_jacobian(a, b, x0)
    sign0 = np.sign(_signed_det(J, x0))
    x, s, h = x0, 0.0, 1.0
    steps = iters = 0
    reason = ""
    with np.errstate(all="ignore"):
        while s < 1.0:
            if steps + 1 > MAX_STEPS or h < MIN_STEP or sign0 == 0:
                if sign0 == 0:
                    reason = "singular start"
                elif h >= MIN_STEP:
                    reason = f"more than {MAX_STEPS} steps"
                resid = float(np.max(np.abs(_rho_and_jacobian(a, b, x)[0] - rho1)))
                return ModeTrack(wrap_angles(x), False, steps, iters, resid, f"gave up: {reason}")
            s1 = min(1.0, s + h)
            xn, Jn, it, why = _newton_step(a, b, x, rho0 + s1 * (rho1 - rho0), weights, tol)
            iters += it
            if xn is not None and np.sign(_signed_det(Jn, xn)) != sign0:
                xn, why = None, "det J_pose changed sign (a singularity between)"
            if xn is None:
                reason, h = why, 0.5 * h
                continue
            x, s, steps = xn, s1, steps + 1
            h = min(2.0 * h, 1.0)
        resid = float(np.max(np.abs(_rho_and_jacobian(a, b, x)[0] - rho1)))
    return ModeTrack(
        wrap_angles(x), bool(resid <= tol), steps, iters, resid, "" if resid <= tol else "residual"
    )
