"""Shared by the HyReCRo modules: the geometry tuple, the joint and intermediate orderings,
the tolerances and the complex-safe elementary functions."""

from __future__ import annotations

import numpy as np

Geometry = tuple[float, float, float, float, float, float]

JOINTS = ("l1A", "r1A", "l2A", "r2A", "l1B", "r1B", "l2B", "r2B", "thetaA", "thetaB")
INTERMEDIATE = ("phi1A", "y1A", "phi2A", "y2A", "phi1B", "y1B", "phi2B", "y2B", "yA", "yB")

#: Imaginary parts below this (relative to the length scale) count as real.
REAL_TOL = 1e-9
#: (R31, R32) with a norm below this is Case 2 of the IK (R33^2 = 1, thesis 5.4.3.2): feet
#: parallel to 1e-6 rad (poses typed with a few decimals stay in Case 2).
CASE2_TOL = 1e-6
#: Slack on the joint limits and the WS_pm bounds (absorbs rounding at the boundary).
LIMIT_TOL = 1e-9
#: Samples processed together by :func:`feasible_region`: small enough for the temporaries to
#: stay in cache and below malloc's mmap threshold (big temporaries cost page faults).
RF_CHUNK = 4096


def _is_complex(*xs: np.ndarray) -> bool:
    return any(np.iscomplexobj(x) for x in xs)


def _atan2(s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """atan2(s, c); for complex input the analytic continuation -i log((c + i s) / |.|)."""
    if _is_complex(s, c):
        s = np.asarray(s, dtype=complex)
        c = np.asarray(c, dtype=complex)
        return -1j * np.log((c + 1j * s) / np.sqrt(c * c + s * s))
    return np.arctan2(s, c)


def _sqrt(x: np.ndarray) -> np.ndarray:
    return np.sqrt(x.astype(complex)) if np.iscomplexobj(x) else np.sqrt(x)


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi] (real part only for complex input)."""
    if np.iscomplexobj(a):
        return wrap(a.real) + 1j * a.imag
    return np.pi - np.mod(np.pi - a, 2 * np.pi)
