"""Compiled bounds of the Stewart collision test of 7.3.1 (numba).

:func:`stewart_candidates` is the pre-test of :func:`kinematics.stewart_collision.collides`
in one compiled loop over the poses and the checked link pairs: legs are capsules (axis
A_j B_j, radius r), the base and platform discs are balls of radius hypot(R, h / 2) around
their centres, and a leg reaches a disc only if it crosses the disc's slab |z| <= h / 2 + r
along the disc axis. A pair farther apart than these bounds cannot collide; two legs whose
axes come closer than 2 r at points inside both segments do collide. Only the pairs the
bounds leave undecided go to fcl (:func:`kinematics.stewart_collision.fcl_decide`), so the
result is the same as the numpy pre-test's.

:func:`stewart_decide` then tests the candidate pairs themselves in numba: a GJK on the two
solid cylinders gives either a separating slab wider than :data:`CONTACT_BAND` or an
intersection of the cylinders shrunk by it, both certificates; only the pairs with neither
(within the band of contact) are left to fcl.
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


#: Width of the band around contact that the compiled test leaves to fcl (m): a pair is
#: decided in numba only when its cylinders are farther apart than this, or still intersect
#: after both are shrunk by it (radius and half-height); fcl (libccd MPR, tolerance 1e-6)
#: decides the pairs in between.
CONTACT_BAND = 1e-5
#: GJK iterations before a pair is left to fcl
GJK_ITERATIONS = 48
SEPARATED = 0
INTERSECTING = 1
UNDECIDED = 2


@njit(cache=True)
def _support(cyl: np.ndarray, d: np.ndarray, sign: float, shrink: float) -> np.ndarray:
    """The point of the solid cylinder ``cyl`` (8,) = (centre, unit axis, radius,
    half-height), both sizes less ``shrink``, farthest along ``sign * d``."""
    dz = 0.0
    for i in range(3):
        dz += sign * d[i] * cyl[3 + i]
    out = np.empty(3)
    nr = 0.0
    for i in range(3):
        out[i] = sign * d[i] - dz * cyl[3 + i]
        nr += out[i] * out[i]
    nr = np.sqrt(nr)
    h = cyl[7] - shrink if dz >= 0.0 else shrink - cyl[7]
    scale = (cyl[6] - shrink) / nr if nr > 1e-300 else 0.0
    for i in range(3):
        out[i] = cyl[i] + h * cyl[3 + i] + scale * out[i]
    return out


@njit(cache=True)
def _det3(g: np.ndarray) -> float:
    return (
        g[0, 0] * (g[1, 1] * g[2, 2] - g[1, 2] * g[2, 1])
        - g[0, 1] * (g[1, 0] * g[2, 2] - g[1, 2] * g[2, 0])
        + g[0, 2] * (g[1, 0] * g[2, 1] - g[1, 1] * g[2, 0])
    )


@njit(cache=True)
def _affine_weights(w: np.ndarray, idx: np.ndarray, m: int, lam: np.ndarray) -> bool:
    """Barycentric weights ``lam[:m]`` of the point of the affine hull of the rows
    ``w[idx[:m]]`` closest to the origin (Cramer's rule on the Gram system of the edges
    e_i = x_i - x0: G mu = -E^T x0, padded to 3 x 3 with the identity); False when the rows
    are affinely dependent (relative determinant below 1e-12)."""
    g = np.eye(3)
    rhs = np.zeros(3)
    x0 = w[idx[0]]
    for i in range(m - 1):
        for j in range(m - 1):
            acc = 0.0
            for t in range(3):
                acc += (w[idx[i + 1], t] - x0[t]) * (w[idx[j + 1], t] - x0[t])
            g[i, j] = acc
        acc = 0.0
        for t in range(3):
            acc -= (w[idx[i + 1], t] - x0[t]) * x0[t]
        rhs[i] = acc
    det = _det3(g)
    scale = 1.0
    for i in range(m - 1):
        scale *= g[i, i]
    if not abs(det) > 1e-12 * scale:
        return False
    s = 0.0
    for i in range(m - 1):
        gi = g.copy()
        gi[:, i] = rhs
        lam[i + 1] = _det3(gi) / det
        s += lam[i + 1]
    lam[0] = 1.0 - s
    return True


@njit(cache=True)
def _closest_on_simplex(w: np.ndarray, k: int, v: np.ndarray) -> int:
    """The point ``v`` of the convex hull of the rows ``w[:k]`` (k <= 4) closest to the
    origin; the rows of its minimal face are moved to the front of ``w`` and their number
    returned (-1 if none is found). Every subset is tried: the minimal face is the subset
    whose affine projection of the origin has positive barycentric weights and the least
    norm."""
    best = np.inf
    best_mask = 0
    idx = np.empty(4, dtype=np.int64)
    lam = np.empty(4)
    for mask in range(1, 1 << k):
        m = 0
        for i in range(k):
            if mask & (1 << i):
                idx[m] = i
                m += 1
        if not _affine_weights(w, idx, m, lam):
            continue
        ok = True
        for i in range(m):
            ok = ok and lam[i] > 0.0
        if not ok:
            continue
        pt = np.zeros(3)
        for i in range(m):
            for t in range(3):
                pt[t] += lam[i] * w[idx[i], t]
        nn = pt[0] * pt[0] + pt[1] * pt[1] + pt[2] * pt[2]
        if nn < best:
            best = nn
            best_mask = mask
            v[:] = pt
    if best_mask == 0:
        return -1
    keep = np.empty((4, 3))
    m = 0
    for i in range(k):
        if best_mask & (1 << i):
            keep[m] = w[i]
            m += 1
    w[:m] = keep[:m]
    return m


@njit(cache=True)
def _gjk(cyl1: np.ndarray, cyl2: np.ndarray, margin: float, shrink: float) -> int:
    """GJK (van den Bergen) on the Minkowski difference of two solid cylinders (both sizes
    less ``shrink``): :data:`SEPARATED` when a direction u gives min over the difference of
    u . x above ``margin`` (a separating slab, a certificate), :data:`INTERSECTING` when the
    origin lies in the hull of support points of the difference (within 1e-12, a
    certificate), :data:`UNDECIDED` otherwise (touching within ``margin``, or no
    convergence)."""
    w = np.empty((4, 3))
    v = np.empty(3)
    for i in range(3):
        v[i] = cyl1[i] - cyl2[i]
    k = 0
    for _ in range(GJK_ITERATIONS):
        sa = _support(cyl1, v, -1.0, shrink)
        sb = _support(cyl2, v, 1.0, shrink)
        vv = 0.0
        vw = 0.0
        for i in range(3):
            wi = sa[i] - sb[i]
            vv += v[i] * v[i]
            vw += v[i] * wi
            w[k, i] = wi
        if vw > 0.0 and vw * vw > margin * margin * vv:
            return SEPARATED
        if vv - vw <= 1e-13 * vv:
            return UNDECIDED  # converged to a distance within the margin
        k = _closest_on_simplex(w, k + 1, v)
        if k < 0:
            return UNDECIDED
        if k == 4 or v[0] * v[0] + v[1] * v[1] + v[2] * v[2] < 1e-24:
            return INTERSECTING
    return UNDECIDED


@njit(cache=True)
def cylinder_pair(cyl1: np.ndarray, cyl2: np.ndarray, band: float) -> int:
    """Do two solid cylinders ``(8,)`` = (centre, unit axis, radius, half-height)
    intersect? :data:`SEPARATED` if they are farther apart than ``band``,
    :data:`INTERSECTING` if they still intersect once both are shrunk by ``band`` (radius and
    half-height: then the ball of radius ``band`` around a common point is in both), else
    :data:`UNDECIDED` (left to fcl)."""
    if _gjk(cyl1, cyl2, band, 0.0) == SEPARATED:
        return SEPARATED
    return INTERSECTING if _gjk(cyl1, cyl2, 0.0, band) == INTERSECTING else UNDECIDED


@njit(cache=True)
def stewart_decide(
    a: np.ndarray,
    b: np.ndarray,
    rot: np.ndarray,
    p: np.ndarray,
    pairs: np.ndarray,
    sizes: np.ndarray,
    band: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`stewart_candidates` for the link ``sizes`` = (leg radius, base radius,
    platform radius, disc height), then the exact cylinder test :func:`cylinder_pair` on
    each candidate pair of the poses not yet colliding: ``colliding (N,)`` and ``undecided
    (N, P)``, the pairs within ``band`` of contact, for fcl (only at poses not colliding)."""
    leg_radius, base_radius, platform_radius, disc_height = sizes[0], sizes[1], sizes[2], sizes[3]
    cand, out = stewart_candidates(a, b, rot, p, pairs, leg_radius, base_radius, platform_radius, disc_height)
    n_pairs = pairs.shape[0]
    undecided = np.zeros(cand.shape, dtype=np.bool_)
    # the eight cylinders of 7.3.1 (link numbers): base, legs A_j -> B_j, platform
    cyl = np.zeros((8, 8))
    cyl[0, 5], cyl[0, 6], cyl[0, 7] = 1.0, base_radius, 0.5 * disc_height
    cyl[7, 6], cyl[7, 7] = platform_radius, 0.5 * disc_height
    for s in range(rot.shape[0]):
        if out[s] or not cand[s].any():
            continue
        for i in range(3):
            cyl[7, i] = p[s, i]
            cyl[7, 3 + i] = rot[s, i, 2]
        for j in range(6):
            _leg_cylinder(a[j], b[j], rot[s], p[s], leg_radius, cyl[j + 1])
        for q in range(n_pairs):
            if not cand[s, q]:
                continue
            res = cylinder_pair(cyl[pairs[q, 0]], cyl[pairs[q, 1]], band)
            if res == INTERSECTING:
                out[s] = True
                undecided[s] = False
                break
            undecided[s, q] = res == UNDECIDED
    return out, undecided


@njit(cache=True)
def _leg_cylinder(
    a: np.ndarray, b: np.ndarray, rot: np.ndarray, p: np.ndarray, radius: float, out: np.ndarray
) -> None:
    """The leg from A_j = ``a`` to B_j = R ``b`` + p as ``out (8,)`` (centre, unit axis,
    radius, half-length), the fcl cylinder of :func:`kinematics.stewart_collision.link_shapes`."""
    ln = 0.0
    for i in range(3):
        bj = p[i]
        for t in range(3):
            bj += rot[i, t] * b[t]
        out[3 + i] = bj - a[i]
        out[i] = 0.5 * (bj + a[i])
        ln += out[3 + i] ** 2
    ln = np.sqrt(ln)
    for i in range(3):
        out[3 + i] = out[3 + i] / ln if ln > 0.0 else (1.0 if i == 2 else 0.0)
    out[6] = radius
    out[7] = 0.5 * max(ln, 1e-9)
