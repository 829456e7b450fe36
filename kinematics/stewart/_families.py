"""Random Stewart designs by family, with the number of finite complex FK solutions each
family has (for completeness studies of :func:`kinematics.stewart.forward`).

Attachment points uniform in [-2, 2]^3 with the first of each set at the origin, then the
family's constraint; leg lengths from a random pose (a rotation uniform on SO(3), a normal
translation), so every sample has at least one real assembly mode: that pose.
"""

from __future__ import annotations

import numpy as np

from kinematics.stewart._euler import euler_from_matrix
from kinematics.stewart._legs import inverse

#: Finite complex solutions of a generic member of each family.
FAMILY_COUNTS = {"general": 40, "6-5": 40, "6-4": 32, "planar": 40, "base-planar": 40}


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_design(
    rng: np.random.Generator, family: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(a (6, 3), b (6, 3), rho (6,), pose (6,))`` of a random design of ``family`` (a key
    of :data:`FAMILY_COUNTS`): "6-5" has two coincident platform joints, "6-4" two coincident
    pairs (B1 = B2, B3 = B4), "planar" base and platform joints each in a plane (z = 0),
    "base-planar" only the base joints."""
    if family not in FAMILY_COUNTS:
        raise ValueError(f"family must be one of {sorted(FAMILY_COUNTS)}, got {family!r}")
    a = rng.uniform(-2, 2, (6, 3))
    b = rng.uniform(-2, 2, (6, 3))
    a[0] = 0.0
    b[0] = 0.0
    if family in ("6-5", "6-4"):
        b[1] = b[0]
    if family == "6-4":
        b[3] = b[2]
    if family in ("planar", "base-planar"):
        a[:, 2] = 0.0
    if family == "planar":
        b[:, 2] = 0.0
    pose = np.concatenate([rng.normal(size=3), euler_from_matrix(_rotation(rng))])
    return a, b, inverse(a, b, pose), pose
