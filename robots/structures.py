"""The climbing structures of HyReCRo (thesis 5.3.1, 5.4.6, 7.4): the robot's environment.

A :class:`Structure` is a set of beams (axis-aligned boxes in the world frame, +Z up, cm)
and the pose where foot A starts on one of them; :func:`structure` builds the lab's three
(:data:`STRUCTURES`) and :func:`beam_cuboids` gives their beams as collision cuboids. The
robot (:mod:`robots.hyrecro`) takes a structure as an argument of its verbs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_positive
from robots._base import Box


@dataclass(frozen=True)
class Structure:
    """Beams (axis-aligned boxes in the world frame, +Z up) and where foot A starts:
    ``start`` is T_world_A (4x4 nested tuple), with the sole on a beam face."""

    name: str
    title: str
    beams: tuple[Box, ...]
    start: tuple[tuple[float, ...], ...]


def _foot_on_top(x: float, y: float, z: float, yaw: float = 0.0) -> tuple[tuple[float, ...], ...]:
    """T_world_foot for a sole on an upward face: Y_foot = +Z, X_foot = (cos yaw, sin yaw, 0)."""
    X = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    Y = np.array([0.0, 0.0, 1.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = X, Y, np.cross(X, Y), (x, y, z)
    return tuple(tuple(float(v) for v in row) for row in T)


def _beam(name: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> Box:
    c = tuple(0.5 * (a + b) for a, b in zip(lo, hi, strict=True))
    s = tuple(b - a for a, b in zip(lo, hi, strict=True))
    return Box(name, c, s, role="structure")  # type: ignore[arg-type]


STRUCTURES = ("fig-5.4", "fig-5.13", "fig-7.19")


def structure(name: str, width: float = 22.0, height: float = 22.0, reach: float = 27.4) -> Structure:
    """The beam structures of the lab (cross-section ``width`` x ``height``, cm).

    fig-5.4: beam b1 along X (top face z = 0) and the vertical beam b2 standing on it, whose
    face is ``reach`` (mu of 5.3.1.1) ahead of foot A: the concave transition of fig. 5.4a.
    fig-5.13: one beam along Y, foot A centred on the top face and oriented across the beam,
    so a convex transition (5.4.6.2, fig. 5.13) reaches the side face.
    fig-7.19: an L corner: beam 1 along X ends against the vertical beam 2 (figs. 7.19-7.20).
    """
    w = check_positive(width, "structure.width")
    hh = check_positive(height, "structure.height")
    L, top = 90.0, 70.0  # beams end close to the robot so the lab's boards stay clear
    if name == "fig-5.4":
        beams = (
            _beam("b1", (-L, -w / 2, -hh), (reach + hh, w / 2, 0.0)),
            _beam("b2", (reach, -w / 2, 0.0), (reach + hh, w / 2, top)),
        )
        return Structure(name, "Two perpendicular beams (fig. 5.4)", beams, _foot_on_top(0, 0, 0))
    if name == "fig-5.13":
        beams = (_beam("beam", (-w / 2, -L, -hh), (w / 2, L / 2, 0.0)),)
        start = _foot_on_top(0, 0, 0, np.pi)
        return Structure(name, "Convex transition on one beam (fig. 5.13)", beams, start)
    if name == "fig-7.19":
        beams = (
            _beam("beam1", (-L, -w / 2, -hh), (reach, w / 2, 0.0)),
            _beam("beam2", (reach, -w / 2, -hh), (reach + hh, w / 2, top)),
        )
        return Structure(name, "Beam corner (figs. 7.19-7.20)", beams, _foot_on_top(0, 0, 0))
    raise FieldError("structure", f"unknown structure {name!r}; expected one of {list(STRUCTURES)}")


def beam_cuboids(s: Structure | None) -> list[Any]:
    """The beams of ``s`` as collision cuboids (world frame)."""
    from kinematics.hyrecro import collision as C

    if s is None:
        return []
    out = []
    for bm in s.beams:
        T = np.eye(4)
        T[:3, 3] = bm.center
        out.append(C.Cuboid(bm.name, T, np.array(bm.size, dtype=float)))
    return out
