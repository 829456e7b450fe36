"""Collision model of the Stewart platform (thesis 7.3.1) checked with python-fcl.

Eight links, all cylinders as in the thesis: legs L1..L6 of radius ``LEG_RADIUS`` = 0.025
whose axis runs from A_j to B_j (the centres of its end sections); the base L0, centred at
the origin of W with axis +z, radius ``BASE_RADIUS`` = 0.65 and height ``DISC_HEIGHT`` =
0.025; the platform L7, centred at the origin of Sigma with axis z_Sigma, radius
``PLATFORM_RADIUS`` = 0.4 and the same height. Every pair of links is checked except the
pairs that touch by construction: two legs sharing a joint centre (e.g. the platform joints
of a 6-3 design), and a leg whose joint centre lies inside the disc it is attached to
(distance from the joint to the disc below the leg radius).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinematics import stewart as K

LEG_RADIUS = 0.025
BASE_RADIUS = 0.65
PLATFORM_RADIUS = 0.4
DISC_HEIGHT = 0.025
#: Link names, index = link number (L0 base, L1..L6 legs, L7 platform).
LINKS = ("base", "leg1", "leg2", "leg3", "leg4", "leg5", "leg6", "platform")


@dataclass(frozen=True)
class CollisionModel:
    """Sizes of the links (defaults of thesis 7.3.1) and the pairs that are checked."""

    leg_radius: float = LEG_RADIUS
    base_radius: float = BASE_RADIUS
    platform_radius: float = PLATFORM_RADIUS
    disc_height: float = DISC_HEIGHT


def _disc_distance(point: np.ndarray, radius: float, height: float) -> float:
    """Distance from ``point`` (in the disc frame, axis z, centred) to the solid disc."""
    rad = max(float(np.hypot(point[0], point[1])) - radius, 0.0)
    ax = max(abs(float(point[2])) - 0.5 * height, 0.0)
    return float(np.hypot(rad, ax))


def checked_pairs(
    a: np.ndarray, b: np.ndarray, model: CollisionModel = CollisionModel()
) -> list[tuple[int, int]]:
    """The link pairs (i < k, link numbers as in :data:`LINKS`) that are checked for design
    ``a, b (6, 3)`` (kept per design: a slider move checks the same design's pairs again)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    key = (a.tobytes(), b.tobytes(), model)
    with _CHECKED_LOCK:  # every tab's thread shares the cache
        pairs = _CHECKED.get(key)
        if pairs is not None:
            _CHECKED.move_to_end(key)  # used again: the newest
            return list(pairs)
    pairs = _checked_pairs(a, b, model)  # outside the lock (pure: a race computes it twice)
    with _CHECKED_LOCK:
        _CHECKED[key] = pairs
        _CHECKED.move_to_end(key)
        while len(_CHECKED) > _CHECKED_MAX:  # a class's designs: drop the least recently used
            _CHECKED.popitem(last=False)
    return list(pairs)


#: checked pairs per design (a, b, model), least recently used first; at most
#: :data:`_CHECKED_MAX` designs, read and written under :data:`_CHECKED_LOCK`
_CHECKED: OrderedDict[tuple[bytes, bytes, CollisionModel], list[tuple[int, int]]] = OrderedDict()
_CHECKED_MAX = 256
_CHECKED_LOCK = threading.Lock()


def _checked_pairs(a: np.ndarray, b: np.ndarray, model: CollisionModel) -> list[tuple[int, int]]:
    pairs = []
    for i in range(8):
        for k in range(i + 1, 8):
            if 1 <= i <= 6 and 1 <= k <= 6:
                j, m = i - 1, k - 1
                if np.linalg.norm(a[j] - a[m]) < 1e-9 or np.linalg.norm(b[j] - b[m]) < 1e-9:
                    continue
            if i == 0 and 1 <= k <= 6:
                if _disc_distance(a[k - 1], model.base_radius, model.disc_height) < model.leg_radius:
                    continue
            if k == 7 and 1 <= i <= 6:
                if _disc_distance(b[i - 1], model.platform_radius, model.disc_height) < model.leg_radius:
                    continue
            pairs.append((i, k))
    return pairs


def _frame_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix whose z axis is the unit vector ``direction``."""
    z = direction / np.linalg.norm(direction)
    helper = (1.0, 0.0, 0.0) if abs(z[0]) < 0.9 else (0.0, 1.0, 0.0)
    x = _cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, _cross(z, x), z], axis=-1)


def _cross(u: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, term for term the same products (``np.cross`` spends
    ~20 us of argument handling on each pair: a third of the collision check of a pose)."""
    u0, u1, u2 = float(u[0]), float(u[1]), float(u[2])
    v0, v1, v2 = float(v[0]), float(v[1]), float(v[2])
    return np.array([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0])


def link_shapes(
    a: np.ndarray, b: np.ndarray, pose: np.ndarray, model: CollisionModel = CollisionModel()
) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
    """``(radius, length, R, centre)`` of the eight cylinders at one real pose ``(6,)``."""
    R = K.euler_matrix(np.asarray(pose[3:], dtype=float))
    p = np.asarray(pose[:3], dtype=float)
    B = b @ R.T + p
    shapes = [(model.base_radius, model.disc_height, np.eye(3), np.zeros(3))]
    for j in range(6):
        d = B[j] - a[j]
        length = float(np.linalg.norm(d))
        Rj = _frame_z_to(d) if length > 0 else np.eye(3)
        shapes.append((model.leg_radius, max(length, 1e-9), Rj, 0.5 * (a[j] + B[j])))
    shapes.append((model.platform_radius, model.disc_height, R, p))
    return shapes


def colliding_pairs(
    a: np.ndarray, b: np.ndarray, pose: np.ndarray, model: CollisionModel = CollisionModel()
) -> list[tuple[int, int]]:
    """Pairs of links (see :data:`LINKS`) that intersect at the real pose ``(6,)``.

    One vectorised pre-test clears the pairs whose bounding capsules (a leg's axis swept by
    its radius; a disc as the ball of radius hypot(r, h/2) around its centre) are farther
    apart than the sum of their radii, which cannot intersect; fcl decides the others."""
    import fcl

    shapes = link_shapes(a, b, pose, model)
    pairs = checked_pairs(a, b, model)
    if not pairs:
        return []
    P, Q, r = _capsules(shapes)
    i, k = np.array(pairs).T
    near = _segment_distances(P[i], Q[i], P[k], Q[k]) <= r[i] + r[k] + 1e-9
    objs: dict[int, fcl.CollisionObject] = {}

    def obj(j: int) -> fcl.CollisionObject:
        if j not in objs:
            radius, length, Rm, c = shapes[j]
            objs[j] = fcl.CollisionObject(fcl.Cylinder(radius, length), fcl.Transform(Rm, c))
        return objs[j]

    req = fcl.CollisionRequest()
    return [
        pairs[n]
        for n in np.flatnonzero(near)
        if fcl.collide(obj(pairs[n][0]), obj(pairs[n][1]), req, fcl.CollisionResult()) > 0
    ]


def _capsules(shapes: Sequence[tuple[float, float, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, ...]:
    """Bounding capsules ``P, Q (8, 3)`` (axis ends) and ``r (8,)`` of :func:`link_shapes`:
    each leg's axis and radius; each disc (links 0 and 7) a point, radius hypot(r, h/2)."""
    P, Q, r = np.empty((8, 3)), np.empty((8, 3)), np.empty(8)
    for j, (radius, length, Rm, c) in enumerate(shapes):
        if j in (0, 7):
            P[j] = Q[j] = c
            r[j] = np.hypot(radius, 0.5 * length)
        else:
            P[j], Q[j] = c - 0.5 * length * Rm[:, 2], c + 0.5 * length * Rm[:, 2]
            r[j] = radius
    return P, Q, r


def collides(
    a: np.ndarray, b: np.ndarray, pose: np.ndarray, model: CollisionModel = CollisionModel()
) -> np.ndarray:
    """bool ``(*batch,)``: any checked pair intersects at real poses ``(*batch, 6)``.

    A vectorised bounding-capsule test (legs as capsules, discs as balls) clears most
    pose/pair combinations at numpy speed; fcl decides only the remaining candidates."""
    pose = np.asarray(pose, dtype=float)
    flat = pose.reshape(-1, 6)
    N = len(flat)
    out = np.zeros(N, dtype=bool)
    if N == 0:
        return out.reshape(pose.shape[:-1])
    R = K.euler_matrix(flat[:, 3:])
    p = flat[:, :3]
    B = np.einsum("nij,kj->nki", R, b) + p[:, None, :]  # (N, 6, 3)
    A = np.broadcast_to(a, B.shape)
    rb = float(np.hypot(model.base_radius, 0.5 * model.disc_height))
    rp = float(np.hypot(model.platform_radius, 0.5 * model.disc_height))
    rl = model.leg_radius
    zero = np.zeros((N, 3))
    candidates = np.zeros((N, 0), dtype=bool)
    pairs = checked_pairs(a, b, model)
    cols = []
    for i, k in pairs:
        if i == 0 and k == 7:
            near = np.linalg.norm(p, axis=-1) <= rb + rp
            # world-z extent of the platform cylinder (its support along z) against the
            # slab of the base disc
            cz = np.abs(R[:, 2, 2])
            reach = (
                model.platform_radius * np.sqrt(np.maximum(1.0 - cz**2, 0.0)) + 0.5 * model.disc_height * cz
            )
            near &= np.abs(p[:, 2]) - reach <= 0.5 * model.disc_height
        elif i == 0:
            near = _segment_distances(A[:, k - 1], B[:, k - 1], zero, zero) <= rb + rl
            near &= _crosses_slab(A[:, k - 1, 2], B[:, k - 1, 2], 0.5 * model.disc_height + rl)
        elif k == 7:
            near = _segment_distances(A[:, i - 1], B[:, i - 1], p, p) <= rp + rl
            # heights of the leg's ends along the platform axis z_Sigma
            zs = R[:, :, 2]
            za = np.sum((A[:, i - 1] - p) * zs, axis=-1)
            zb = np.sum((B[:, i - 1] - p) * zs, axis=-1)
            near &= _crosses_slab(za, zb, 0.5 * model.disc_height + rl)
        else:
            d, s, t = _segment_closest(A[:, i - 1], B[:, i - 1], A[:, k - 1], B[:, k - 1])
            near = d <= 2 * rl
            # axes closer than 2 r at points inside both segments: the cylinders overlap
            # (along the common perpendicular), no need for fcl
            out |= (d < 2 * rl) & (s > 0.0) & (s < 1.0) & (t > 0.0) & (t < 1.0)
        cols.append(near)
    if cols:
        candidates = np.stack(cols, axis=-1)
    fcl_decide(a, b, flat, model, pairs, candidates, out)
    return out.reshape(pose.shape[:-1])


def fcl_decide(
    a: np.ndarray,
    b: np.ndarray,
    flat: np.ndarray,
    model: CollisionModel,
    pairs: list[tuple[int, int]],
    candidates: np.ndarray,
    out: np.ndarray,
) -> None:
    """Set ``out[n]`` where fcl finds one of the pairs ``candidates[n] (P,)`` of ``pairs``
    colliding at pose ``flat[n]``, for the poses not already colliding."""
    import fcl

    req = fcl.CollisionRequest()
    for n in np.flatnonzero(candidates.any(axis=-1) & ~out):
        shapes = link_shapes(a, b, flat[n], model)
        objs: dict[int, fcl.CollisionObject] = {}
        for col in np.flatnonzero(candidates[n]):
            i, k = pairs[col]
            for j in (i, k):
                if j not in objs:
                    radius, length, Rm, c = shapes[j]
                    objs[j] = fcl.CollisionObject(fcl.Cylinder(radius, length), fcl.Transform(Rm, c))
            if fcl.collide(objs[i], objs[k], req, fcl.CollisionResult()) > 0:
                out[n] = True
                break


def _crosses_slab(z1: np.ndarray, z2: np.ndarray, half: float) -> np.ndarray:
    """bool ``(N,)``: the segment with end heights ``z1, z2`` along a disc's axis reaches the
    slab |z| <= ``half`` (the disc's half-height plus the leg radius); a leg capsule wholly
    above or below that slab cannot touch the disc."""
    return (np.minimum(z1, z2) <= half) & (np.maximum(z1, z2) >= -half)


def _segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances ``(N,)`` between segments [p1, q1] and [p2, q2] (each ``(N, 3)``; Ericson,
    Real-Time Collision Detection, 5.1.9, vectorised; degenerate segments are points)."""
    return _segment_closest(p1, q1, p2, q2)[0]


def _segment_closest(
    p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_segment_distances` and the parameters ``s, t`` in [0, 1] of the closest
    points p1 + s (q1 - p1) and p2 + t (q2 - p2)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.sum(d1 * d1, -1)
    e = np.sum(d2 * d2, -1)
    f = np.sum(d2 * r, -1)
    c = np.sum(d1 * r, -1)
    bb = np.sum(d1 * d2, -1)
    den = a * e - bb * bb
    tiny = 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > tiny, np.clip((bb * f - c * e) / np.where(den > tiny, den, 1.0), 0.0, 1.0), 0.0)
        t = np.where(e > tiny, (bb * s + f) / np.where(e > tiny, e, 1.0), 0.0)
        s_lo = np.where(a > tiny, np.clip(-c / np.where(a > tiny, a, 1.0), 0.0, 1.0), 0.0)
        s_hi = np.where(a > tiny, np.clip((bb - c) / np.where(a > tiny, a, 1.0), 0.0, 1.0), 0.0)
    s = np.where(t < 0.0, s_lo, np.where(t > 1.0, s_hi, s))
    t = np.clip(t, 0.0, 1.0)
    # Point-segment cases (a zero-length segment).
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a <= tiny, np.clip(f / np.where(e > tiny, e, 1.0), 0.0, 1.0), t)
    s = np.where(a <= tiny, 0.0, s)
    t = np.where(e <= tiny, 0.0, t)
    s = np.where((e <= tiny) & (a > tiny), s_lo, s)
    return np.linalg.norm(p1 + d1 * s[:, None] - (p2 + d2 * t[:, None]), axis=-1), s, t
