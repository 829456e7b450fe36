"""Collision model of HyReCRo (thesis 6.5 and 7.4.2.1) checked with python-fcl.

As in the thesis, each leg is the union of two cuboids: one encloses the foot, the other the
central body of the leg (core link and the four linear actuators); 7.4.2.2 adds the hip and
the beams of the structure. The thesis gives no dimensions, so they are derived from the
geometry ``g = (b, p, rho0, drho, t, h)`` (same units, cm for the thesis designs):

foot j (frame j, origin on the sole, +Y_j along the leg)
    x in [-1.25 p, 1.25 p] (the platform joints sit at x = +-p), y in [gap, 0.5 p],
    z in [-p, p]. ``gap = 0.01 p``: a foot resting on a beam face touches it without
    counting as a collision; any deeper penetration does.
leg body j (frame F_j of the core link)
    x in [-w, w] with w = max(b, p) + 0.25 p (the actuator joints are at +-b on the core
    link and +-p on the platforms), z in [-0.75 p, 0.75 p] (actuators on both sides of
    Pi_j), y from -y_1j + c (just above the foot) to y_2j - h (the platform G_j), where
    c = (0.5 p + w sin phi_max) / cos phi_max keeps the box above the foot's top face and
    above the plane of the sole for every |phi_1j| <= phi_max (WS_pm, eq. 5.39).
hip (frame H_A; H_B is at (t, 0, 0))
    x in [-0.5 p, t + 0.5 p], y in [0, 0.5 p], z in [-p, p].

Self-collisions are the four pairs between a cuboid of leg A and one of leg B (6.5,
7.4.2.1); structure collisions pair every robot cuboid (feet, leg bodies, hip) with every
beam (7.4.2.2). A cuboid is a centre frame ``T`` (4, 4) and full side lengths ``size`` (3,).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from kinematics import hyrecro as K


@dataclass(frozen=True)
class Cuboid:
    """A box: ``T`` (4, 4) is its centre frame in the reference frame, ``size`` (3,) its
    full side lengths along the frame's axes."""

    name: str
    T: np.ndarray
    size: np.ndarray


@dataclass(frozen=True)
class BoxDimensions:
    """The derived dimensions documented in the module docstring (units of the geometry)."""

    foot_half_x: float
    foot_half_z: float
    foot_height: float
    gap: float
    body_half_x: float
    body_half_z: float
    body_clearance: float
    hip_margin: float
    hip_height: float
    hip_half_z: float


def box_dimensions(g: K.Geometry) -> BoxDimensions:
    b, p = g[0], g[1]
    pm = K.phi_limit(g)
    w = max(b, p) + 0.25 * p
    return BoxDimensions(
        foot_half_x=1.25 * p,
        foot_half_z=p,
        foot_height=0.5 * p,
        gap=0.01 * p,
        body_half_x=w,
        body_half_z=0.75 * p,
        body_clearance=(0.5 * p + w * np.sin(pm)) / np.cos(pm),
        hip_margin=0.5 * p,
        hip_height=0.5 * p,
        hip_half_z=p,
    )


def _offset(T: np.ndarray, centre: Sequence[float] | np.ndarray) -> np.ndarray:
    out = T.copy()
    out[..., :3, 3] = T[..., :3, 3] + np.einsum("...ij,...j->...i", T[..., :3, :3], np.asarray(centre))
    return out


def robot_cuboids(g: K.Geometry, frames: dict[str, np.ndarray], intermediate: np.ndarray) -> list[Cuboid]:
    """Cuboids of real postures in the frame of ``frames`` (from
    :func:`kinematics.hyrecro.leg_frames`, ``(*batch, 4, 4)``): foot_A, body_A, foot_B,
    body_B, hip, each with ``T`` ``(*batch, 4, 4)`` and ``size`` ``(*batch, 3)``."""
    d = box_dimensions(g)
    h, t = g[5], g[4]
    v = np.real(np.asarray(intermediate, dtype=complex))
    one = np.ones(v.shape[:-1])
    out = []
    for j, (y1, y2) in (("A", (v[..., 1], v[..., 3])), ("B", (v[..., 5], v[..., 7]))):
        fy = 0.5 * (d.gap + d.foot_height)
        foot_size = np.array([2 * d.foot_half_x, d.foot_height - d.gap, 2 * d.foot_half_z])
        out.append(Cuboid(f"foot_{j}", _offset(frames[j], (0.0, fy, 0.0)), one[..., None] * foot_size))
        lo, hi = -y1 + d.body_clearance, y2 - h
        centre = np.stack([0 * lo, 0.5 * (lo + hi), 0 * lo], axis=-1)
        size = np.stack(
            [2 * d.body_half_x * one, np.maximum(hi - lo, 1e-9), 2 * d.body_half_z * one], axis=-1
        )
        out.append(Cuboid(f"body_{j}", _offset(frames[f"F_{j}"], centre), size))
    hip_size = np.array([t + 2 * d.hip_margin, d.hip_height, 2 * d.hip_half_z])
    out.append(
        Cuboid("hip", _offset(frames["H_A"], (0.5 * t, 0.5 * d.hip_height, 0.0)), one[..., None] * hip_size)
    )
    return out


def obb_overlap(Ta: np.ndarray, size_a: np.ndarray, Tb: np.ndarray, size_b: np.ndarray) -> np.ndarray:
    """bool ``(*batch,)``: boxes (centre frames ``(*batch, 4, 4)``, full sizes ``(*batch, 3)``)
    intersect, by the Separating Axis Theorem over the 15 candidate axes (the test the
    thesis uses, 6.5 and 7.4.2.1; touching counts as intersecting, as in fcl)."""
    ea, eb = 0.5 * np.asarray(size_a), 0.5 * np.asarray(size_b)
    Ra, Rb = Ta[..., :3, :3], Tb[..., :3, :3]
    R = np.swapaxes(Ra, -1, -2) @ Rb
    t = np.einsum("...ji,...j->...i", Ra, Tb[..., :3, 3] - Ta[..., :3, 3])
    A = np.abs(R) + 1e-12
    sep = np.zeros(R.shape[:-2], dtype=bool)
    for i in range(3):
        sep |= np.abs(t[..., i]) > ea[..., i] + np.einsum("...j,...j->...", eb, A[..., i, :])
        tb = np.einsum("...k,...k->...", t, R[..., :, i])
        sep |= np.abs(tb) > np.einsum("...k,...k->...", ea, A[..., :, i]) + eb[..., i]
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = ea[..., i1] * A[..., i2, j] + ea[..., i2] * A[..., i1, j]
            rb = eb[..., j1] * A[..., i, j2] + eb[..., j2] * A[..., i, j1]
            dist = np.abs(t[..., i2] * R[..., i1, j] - t[..., i1] * R[..., i2, j])
            sep |= dist > ra + rb
    return ~sep


def transformed(T: np.ndarray, cuboids: Sequence[Cuboid]) -> list[Cuboid]:
    """The cuboids re-expressed through ``T`` (4, 4): T @ c.T for each."""
    return [Cuboid(c.name, T @ c.T, c.size) for c in cuboids]


def _fcl(c: Cuboid) -> fcl.CollisionObject:
    T = np.asarray(c.T, dtype=float)
    return fcl.CollisionObject(fcl.Box(*map(float, c.size)), fcl.Transform(T[:3, :3], T[:3, 3]))


def _collide(a: fcl.CollisionObject, b: fcl.CollisionObject) -> bool:
    return fcl.collide(a, b, fcl.CollisionRequest(), fcl.CollisionResult()) > 0


SELF_PAIRS = (("foot_A", "foot_B"), ("foot_A", "body_B"), ("body_A", "foot_B"), ("body_A", "body_B"))


def self_collisions(cuboids: Sequence[Cuboid]) -> list[tuple[str, str]]:
    """The pairs of ``SELF_PAIRS`` whose cuboids intersect (legs interfering, 7.4.2.1)."""
    objs = {c.name: _fcl(c) for c in cuboids}
    return [(a, b) for a, b in SELF_PAIRS if _collide(objs[a], objs[b])]


def structure_collisions(cuboids: Sequence[Cuboid], beams: Sequence[Cuboid]) -> list[tuple[str, str]]:
    """(robot part, beam) pairs that intersect (7.4.2.2); both in the same frame."""
    parts = [(c.name, _fcl(c)) for c in cuboids]
    out = []
    for beam in beams:
        ob = _fcl(beam)
        out += [(n, beam.name) for n, o in parts if _collide(o, ob)]
    return out


def _posture_cuboids(g: K.Geometry, intermediate: np.ndarray, theta: np.ndarray) -> dict[str, Cuboid]:
    inter = np.real(np.asarray(intermediate, dtype=complex))
    th = np.real(np.asarray(theta, dtype=complex))
    return {c.name: c for c in robot_cuboids(g, K.leg_frames(g, inter, th), inter)}


def self_pair_overlaps(g: K.Geometry, intermediate: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """bool ``(N, len(SELF_PAIRS))``: which pairs of leg cuboids of the real postures
    ``intermediate (N, 10)``, ``theta (N, 2)`` intersect (SAT, :func:`obb_overlap`)."""
    return _pair_overlaps(_posture_cuboids(g, intermediate, theta))


def _pair_overlaps(cub: dict[str, Cuboid]) -> np.ndarray:
    return np.stack(
        [obb_overlap(cub[a].T, cub[a].size, cub[b].T, cub[b].size) for a, b in SELF_PAIRS], axis=-1
    )


def leg_clearance(
    g: K.Geometry, intermediate: np.ndarray, theta: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """How close the legs of the real postures ``intermediate (N, 10)``, ``theta (N, 2)``
    come: the least python-fcl distance ``(N,)`` between a cuboid of leg A and one of leg B
    (units of the geometry; 0 where they touch or intersect) and the index ``(N,)`` into
    :data:`SELF_PAIRS` of the closest pair. One fcl query per pair and posture: for a few
    postures (fig. 7.18b: foot B almost touching the central body of leg A)."""
    cub = _posture_cuboids(g, intermediate, theta)
    n = np.asarray(intermediate).shape[0]
    dist = np.empty((n, len(SELF_PAIRS)))
    for k in range(n):
        objs = {name: _fcl(Cuboid(name, c.T[k], c.size[k])) for name, c in cub.items()}
        for j, (a, b) in enumerate(SELF_PAIRS):
            dist[k, j] = max(0.0, float(fcl.distance(objs[a], objs[b])))
    dist = np.where(_pair_overlaps(cub), 0.0, dist)
    pair = np.argmin(dist, axis=-1) if n else np.zeros(0, dtype=np.int64)
    return (dist[np.arange(n), pair] if n else np.zeros(0)), pair


def postures_collide(
    g: K.Geometry,
    intermediate: np.ndarray,
    theta: np.ndarray,
    beams: Sequence[Cuboid] = (),
    T_world_A: np.ndarray | None = None,
) -> np.ndarray:
    """bool ``(N,)``: real postures ``intermediate (N, 10)``, ``theta (N, 2)`` with legs
    interfering or, when ``beams`` (in the world frame, foot A at ``T_world_A``) are given,
    any part inside a beam. Vectorized: frames, cuboids and the SAT test
    (:func:`obb_overlap`) run on the whole batch; the tests check it against python-fcl."""
    cub = _posture_cuboids(g, intermediate, theta)
    out = np.asarray(_pair_overlaps(cub).any(axis=-1))
    if beams:
        TW = np.eye(4) if T_world_A is None else np.asarray(T_world_A, dtype=float)
        for c in cub.values():
            Tw = TW @ c.T
            for beam in beams:
                Tb = np.broadcast_to(beam.T, Tw.shape)
                sb = np.broadcast_to(np.asarray(beam.size, dtype=float), c.size.shape)
                out |= obb_overlap(Tw, c.size, Tb, sb)
    return out


def support_face(
    beams: Sequence[Cuboid], T_world_foot: np.ndarray, tol: float, angle_tol: float = 0.05
) -> str | None:
    """``"<beam>:<face>"`` when the sole (origin of the foot frame) lies within ``tol`` of
    a face of an axis-aligned or rotated beam, inside the face's rectangle (within ``tol``),
    and the foot's +Y is within ``angle_tol`` rad of that face's outward normal; else None.
    A foot may be attached to the structure only there (fixing the "walk on the air" of the
    original simulator, 5.5.1)."""
    o = np.asarray(T_world_foot, dtype=float)[:3, 3]
    n_foot = np.asarray(T_world_foot, dtype=float)[:3, 1]
    for beam in beams:
        R, c, half = beam.T[:3, :3], beam.T[:3, 3], 0.5 * np.asarray(beam.size, dtype=float)
        local = R.T @ (o - c)
        for axis in range(3):
            for sign in (-1.0, 1.0):
                dist = sign * local[axis] - half[axis]
                others = [k for k in range(3) if k != axis]
                inside = all(abs(local[k]) <= half[k] + tol for k in others)
                normal = sign * R[:, axis]
                aligned = float(np.dot(normal, n_foot)) >= np.cos(angle_tol)
                if abs(dist) <= tol and inside and aligned:
                    return f"{beam.name}:{'-+'[sign > 0]}{'xyz'[axis]}"
    return None
