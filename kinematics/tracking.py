"""Solution tracking along a joint trajectory and the complex-plane pictures (thesis 3.2.1).

Out of singularities, a small joint step moves every FK solution a little, so each new
solution inherits the label of the closest previous one (Euclidean distance on
xi = (u, v, Re y, Im y) for the 2RPR-PR, generalised here to any pose). Labels are assigned as
a bijection (Hungarian assignment on the distance matrix) so two solutions never share one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

#: rho0 of the modified polar representation (3.27); the thesis uses 4 (3.2.1).
RHO0 = 4.0


@dataclass(frozen=True)
class ModeTrack:
    """One real assembly mode continued to new joints: ``pose (k,)`` real, ``success``,
    ``steps`` (accepted continuation steps), ``iterations`` (Newton iterations over all
    tries), ``residual`` (max joint error at ``pose``) and ``reason`` (why the track was
    given up, "" on success: the caller then runs the complete FK)."""

    pose: np.ndarray
    success: bool
    steps: int
    iterations: int
    residual: float
    reason: str


def modified_polar(phi: np.ndarray, rho0: float = RHO0) -> np.ndarray:
    """(u, v) of eq. (3.27): rho = rho0 + Im(phi), angle Re(phi). Shape ``(*phi.shape, 2)``."""
    rho = rho0 + np.imag(phi)
    return np.stack([rho * np.cos(np.real(phi)), rho * np.sin(np.real(phi))], axis=-1)


def cylindrical(phi: np.ndarray, radius: float = 1.0) -> np.ndarray:
    """Points on the cylinder of fig. 3.6c: angle Re(phi), height Im(phi); ``(*, 3)``."""
    re, im = np.real(phi), np.imag(phi)
    return np.stack([radius * np.cos(re), radius * np.sin(re), im], axis=-1)


def features(pose: np.ndarray, angular: np.ndarray) -> np.ndarray:
    """Tracking features of complex poses ``(*batch, m, k)``: for angular coordinates
    (u, v) of (3.27); for the others (Re, Im). ``angular`` is a bool mask of length k."""
    parts = []
    for j, is_angle in enumerate(angular):
        c = pose[..., j]
        if is_angle:
            parts.append(modified_polar(c))
        else:
            parts.append(np.stack([np.real(c), np.imag(c)], axis=-1))
    return np.concatenate(parts, axis=-1)


def match(previous: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Permutation ``perm`` such that ``current[perm]`` continues ``previous`` label by label.

    ``previous`` and ``current`` are feature arrays ``(m, f)``; returns int ``(m,)``.
    """
    d = np.linalg.norm(previous[:, None, :] - current[None, :, :], axis=-1)
    rows, cols = linear_sum_assignment(d)
    perm = np.empty(len(previous), dtype=int)
    perm[rows] = cols
    return perm


def track(feature_path: np.ndarray) -> np.ndarray:
    """Label solutions along a path of feature arrays ``(steps, m, f)``.

    Returns int ``(steps, m)``: ``order[k, i]`` is the index, at step k, of the solution that
    carries label i (labels are the solution order at step 0).
    """
    steps, m, _ = feature_path.shape
    order = np.empty((steps, m), dtype=int)
    order[0] = np.arange(m)
    for k in range(1, steps):
        perm = match(feature_path[k - 1, order[k - 1]], feature_path[k])
        order[k] = perm
    return order
