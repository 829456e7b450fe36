"""Compiled bounds of the Stewart collision test of 7.3.1 (numba).

:func:`stewart_candidates` is the pre-test of :func:`kinematics.stewart_collision.collides`
in one compiled loop over the poses and the checked link pairs: legs are capsules (axis
A_j B_j, radius r), the base and platform discs are balls of radius hypot(R, h / 2) around
their centres, and a leg reaches a disc only if it crosses the disc's slab |z| <= h / 2 + r
along the disc axis. A pair farther apart than these bounds cannot collide; two legs whose
axes come closer than 2 r at points inside both segments do collide. Only the pairs the
bounds leave undecided go to fcl (:func:`kinematics.stewart_collision.fcl_decide`), so the
result is the same as the numpy pre-test's.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_TINY = 1e-300


@njit(cache=True)
def _closest(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> tuple[float, float, float]:
    """Distance between segments [p1, q1] and [p2, q2] and the parameters s, t in [0, 1] of
    the closest points (Ericson, Real-Time Collision Detection, 5.1.9; a zero-length
    segment is a point)."""
    a = 0.0
    e = 0.0
    f = 0.0
    c = 0.0
    bb = 0.0
    for k in range(3):
        d1 = q1[k] - p1[k]
        d2 = q2[k] - p2[k]
        r = p1[k] - p2[k]
        a += d1 * d1
        e += d2 * d2
        f += d2 * r
        c += d1 * r
        bb += d1 * d2
    den = a * e - bb * bb
    s_lo = min(max(-c / a, 0.0), 1.0) if a > _TINY else 0.0
    s_hi = min(max((bb - c) / a, 0.0), 1.0) if a > _TINY else 0.0
    s = min(max((bb * f - c * e) / den, 0.0), 1.0) if den > _TINY else 0.0
    t = (bb * s + f) / e if e > _TINY else 0.0
    if t < 0.0:
        s = s_lo
    elif t > 1.0:
        s = s_hi
    t = min(max(t, 0.0), 1.0)
    if a <= _TINY:
        t = min(max(f / e, 0.0), 1.0) if e > _TINY else 0.0
        s = 0.0
    if e <= _TINY:
        t = 0.0
        if a > _TINY:
            s = s_lo
    dist = 0.0
    for k in range(3):
        w = p1[k] + (q1[k] - p1[k]) * s - (p2[k] + (q2[k] - p2[k]) * t)
        dist += w * w
    return np.sqrt(dist), s, t


@njit(cache=True)
def _crosses_slab(z1: float, z2: float, half: float) -> bool:
    return min(z1, z2) <= half and max(z1, z2) >= -half


@njit(cache=True)
def stewart_candidates(
    a: np.ndarray,
    b: np.ndarray,
    rot: np.ndarray,
    p: np.ndarray,
    pairs: np.ndarray,
    leg_radius: float,
    base_radius: float,
    platform_radius: float,
    disc_height: float,
) -> tuple[np.ndarray, np.ndarray]:
    """For poses of rotations ``rot (N, 3, 3)`` and positions ``p (N, 3)`` of the design
    ``a, b (6, 3)``: ``candidates (N, P)``, pair ``pairs[k]`` (link numbers, 0 base, 1..6
    legs, 7 platform) within the bounds, and ``colliding (N,)``, decided by two legs."""
    n = rot.shape[0]
    n_pairs = pairs.shape[0]
    cand = np.zeros((n, n_pairs), dtype=np.bool_)
    out = np.zeros(n, dtype=np.bool_)
    rb = np.hypot(base_radius, 0.5 * disc_height)
    rp = np.hypot(platform_radius, 0.5 * disc_height)
    rl = leg_radius
    half = 0.5 * disc_height
    legs_b = np.empty((6, 3))
    zero = np.zeros(3)
    centre = np.empty(3)
    for s in range(n):
        for j in range(6):
            for i in range(3):
                acc = p[s, i]
                for k in range(3):
                    acc += rot[s, i, k] * b[j, k]
                legs_b[j, i] = acc
        for i in range(3):
            centre[i] = p[s, i]
        for q in range(n_pairs):
            i = pairs[q, 0]
            k = pairs[q, 1]
            if i == 0 and k == 7:
                norm = np.sqrt(p[s, 0] ** 2 + p[s, 1] ** 2 + p[s, 2] ** 2)
                cz = abs(rot[s, 2, 2])
                reach = platform_radius * np.sqrt(max(1.0 - cz * cz, 0.0)) + half * cz
                cand[s, q] = norm <= rb + rp and abs(p[s, 2]) - reach <= half
            elif i == 0:
                d, _, _ = _closest(a[k - 1], legs_b[k - 1], zero, zero)
                cand[s, q] = d <= rb + rl and _crosses_slab(a[k - 1, 2], legs_b[k - 1, 2], half + rl)
            elif k == 7:
                d, _, _ = _closest(a[i - 1], legs_b[i - 1], centre, centre)
                za = 0.0
                zb = 0.0
                for m in range(3):
                    za += (a[i - 1, m] - centre[m]) * rot[s, m, 2]
                    zb += (legs_b[i - 1, m] - centre[m]) * rot[s, m, 2]
                cand[s, q] = d <= rp + rl and _crosses_slab(za, zb, half + rl)
            else:
                d, u, v = _closest(a[i - 1], legs_b[i - 1], a[k - 1], legs_b[k - 1])
                cand[s, q] = d <= 2 * rl
                if d < 2 * rl and 0.0 < u < 1.0 and 0.0 < v < 1.0:
                    out[s] = True
    return cand, out
