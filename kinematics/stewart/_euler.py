"""XYZ Euler angles of the Stewart pose, R = Rx(alpha) Ry(beta) Rz(gamma) (eq. 7.9), complex-safe."""

from __future__ import annotations

import numpy as np


def euler_matrix(euler: np.ndarray) -> np.ndarray:
    """R = Rx(alpha) Ry(beta) Rz(gamma) (eq. 7.9) for ``euler (*batch, 3)``, complex-safe.

    Returns ``(*batch, 3, 3)``."""
    a, b, g = euler[..., 0], euler[..., 1], euler[..., 2]
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    R = np.stack(
        [
            cb * cg,
            -cb * sg,
            sb,
            sa * sb * cg + ca * sg,
            -sa * sb * sg + ca * cg,
            -sa * cb,
            -ca * sb * cg + sa * sg,
            ca * sb * sg + sa * cg,
            ca * cb,
        ],
        axis=-1,
    )
    return R.reshape(*euler.shape[:-1], 3, 3)


def euler_from_matrix(R: np.ndarray) -> np.ndarray:
    """XYZ Euler angles ``(*batch, 3)`` of (possibly complex) rotation matrices ``(*batch, 3, 3)``.

    beta = asin(R[0, 2]) in [-pi/2, pi/2] (principal branch), alpha from
    cos(beta) e^{i alpha} = R[2, 2] - i R[1, 2] and gamma from cos(beta) e^{i gamma} =
    R[0, 0] - i R[0, 1]; real matrices give real angles in (-pi, pi].
    """
    if not np.iscomplexobj(R):
        beta = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
        alpha = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
        gamma = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
        return np.stack([alpha, beta, gamma], axis=-1)
    beta = np.arcsin(R[..., 0, 2])
    cb = np.cos(beta)
    cb = np.where(np.abs(cb) < 1e-300, 1e-300, cb)
    alpha = -1j * np.log((R[..., 2, 2] - 1j * R[..., 1, 2]) / cb)
    gamma = -1j * np.log((R[..., 0, 0] - 1j * R[..., 0, 1]) / cb)
    return np.stack([alpha, beta, gamma], axis=-1)


def wrap_angles(pose: np.ndarray) -> np.ndarray:
    """A copy of real poses ``(*batch, 6)`` with the angles wrapped to (-pi, pi]."""
    out = np.array(pose, dtype=float)
    out[..., 3:] = np.pi - np.mod(np.pi - out[..., 3:], 2 * np.pi)
    return out
