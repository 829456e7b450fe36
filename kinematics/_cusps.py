"""Cusps of planar slices of a joint-space singularity surface (3RPR, 3RRR), shared.

A slice fixes one joint; its configurations are a surface parameterised by ``tp`` =
(theta, phi). On the singular curve det J_pose = 0, a cusp of the joint-space image is where
the curve's tangent t (in pose space) lies along the kernel k of J_pose: the joints stop
moving along the curve and three FK solutions meet. With n the slice normal (row ``fixed``
of J_pose), sigma = det[n, t, k] vanishes there; Newton on (det J_pose, sigma) finds it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: ``config(tp (2,)) -> (pose (3,), J_pose (3, 3))`` for one slice parameter pair
Config = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def _adjugate(m: np.ndarray) -> np.ndarray:
    """Adjugate of a 3x3 matrix; for rank 2 its columns span the kernel (smoothly, unlike a
    unit kernel vector from an SVD, whose sign is arbitrary)."""
    c = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            minor = np.delete(np.delete(m, i, axis=0), j, axis=1)
            c[i, j] = (-1) ** (i + j) * (minor[0, 0] * minor[1, 1] - minor[0, 1] * minor[1, 0])
    return c.T


def cusp_equations(config: Config, fixed: int, tp: np.ndarray, col: int) -> np.ndarray:
    """(det J_pose, sigma) at ``tp``, the kernel taken as column ``col`` of adj(J_pose) and
    the tangent by finite differences."""

    def det(x: np.ndarray) -> float:
        return float(np.linalg.det(config(x)[1]))

    h = 1e-7
    gt = (det(tp + [h, 0.0]) - det(tp - [h, 0.0])) / (2 * h)
    gp = (det(tp + [0.0, h]) - det(tp - [0.0, h])) / (2 * h)
    tpar = np.array([-gp, gt]) / max(np.hypot(gt, gp), 1e-300)
    t = (config(tp + h * tpar)[0] - config(tp - h * tpar)[0]) / (2 * h)
    _, jac = config(tp)
    k = _adjugate(jac)[:, col]
    n = jac[fixed] / np.linalg.norm(jac[fixed])
    return np.array([np.linalg.det(jac), np.linalg.det(np.stack([n, t / np.linalg.norm(t), k]))])


def newton_cusp(config: Config, fixed: int, tp: np.ndarray, iterations: int = 12) -> np.ndarray | None:
    """Newton on :func:`cusp_equations` from ``tp``; None if it jumps away (> 0.2 rad per
    step) or the Jacobian is singular. Returns the refined ``tp (2,)``."""
    tp = np.array(tp, dtype=float)
    col = int(np.argmax(np.linalg.norm(_adjugate(config(tp)[1]), axis=0)))
    h = 1e-5
    for _ in range(iterations):
        f = cusp_equations(config, fixed, tp, col)
        cols = [
            (cusp_equations(config, fixed, tp + e, col) - cusp_equations(config, fixed, tp - e, col))
            / (2 * h)
            for e in (np.array([h, 0.0]), np.array([0.0, h]))
        ]
        jac = np.column_stack(cols)
        if abs(np.linalg.det(jac)) < 1e-300:
            return None
        step = np.linalg.solve(jac, f)
        if np.linalg.norm(step) > 0.2:
            return None
        tp = tp - step
        if np.linalg.norm(step) < 1e-11:
            break
    return tp


def reversals(curves: list[tuple[np.ndarray, np.ndarray]], free: list[int]) -> list[tuple]:
    """Vertices where a joint-plane polyline ``(joints (k, 3), pose (k, 3))`` reverses
    direction (consecutive chords at more than 150 degrees): cusp candidates."""
    found = []
    for joints, pose in curves:
        if len(joints) < 5:
            continue
        d = np.diff(joints[:, free], axis=0)
        n = np.linalg.norm(d, axis=-1)
        u = d / np.where(n > 0, n, 1.0)[:, None]
        cosang = np.sum(u[:-1] * u[1:], axis=-1)
        found += [(joints[i + 1], pose[i + 1]) for i in np.nonzero(cosang < np.cos(np.deg2rad(150)))[0]]
    return found


def is_triple(solutions: np.ndarray, pose: np.ndarray, tol: float = 1e-3) -> bool:
    """Three of the FK ``solutions (m, 3)`` lie within ``tol`` of ``pose``."""
    d = np.sort(np.abs(solutions - pose).max(axis=-1))
    return bool(d[2] <= tol)
