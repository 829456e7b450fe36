"""Rotation helpers. Quaternions are (w, x, y, z), viser's order; angles in radians.

Thin wrappers over :class:`viser.transforms.SO3` (batched numpy), kept for their names and
their conventions: ``rot_*`` take any array of angles, and :func:`matrix_to_wxyz` returns
the quaternion sign it always has (w > 0 when the trace is positive, else the component of
the largest diagonal entry positive). The complex-valued rotation maths of the Study
coordinates (the Stewart's soma coordinates) has no library equivalent and stays with it.
"""

from __future__ import annotations

import numpy as np
from viser.transforms import SO3


def rot_x(a: np.ndarray | float) -> np.ndarray:
    """Rx(a), shape ``(*a.shape, 3, 3)``."""
    return SO3.from_x_radians(np.asarray(a, dtype=float)).as_matrix()


def rot_y(a: np.ndarray | float) -> np.ndarray:
    """Ry(a), shape ``(*a.shape, 3, 3)``."""
    return SO3.from_y_radians(np.asarray(a, dtype=float)).as_matrix()


def rot_z(a: np.ndarray | float) -> np.ndarray:
    """Rz(a), shape ``(*a.shape, 3, 3)``."""
    return SO3.from_z_radians(np.asarray(a, dtype=float)).as_matrix()


def wxyz_from_yaw(yaw: float) -> np.ndarray:
    """Quaternion of a rotation by ``yaw`` about +z."""
    return SO3.from_z_radians(np.asarray(yaw, dtype=float)).wxyz


def yaw_from_wxyz(wxyz: np.ndarray) -> float:
    """Rotation angle about +z of a quaternion (its yaw in the ZYX convention)."""
    return float(SO3(np.asarray(wxyz, dtype=float)).compute_yaw_radians())


def matrix_to_wxyz(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix ``(3, 3)``."""
    R = np.asarray(R, dtype=float)
    q = SO3.from_matrix(R).wxyz
    q = q / np.linalg.norm(q)
    lead = 0 if np.trace(R) > 0 else 1 + int(np.argmax(np.diag(R)))
    return -q if q[lead] < 0 else q


def wxyz_to_matrix(wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` of a quaternion (w, x, y, z), normalised first."""
    return SO3(np.asarray(wxyz, dtype=float)).as_matrix()
