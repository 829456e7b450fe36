"""Stewart IK (eq. 7.10), leg vectors and the pose and twist Jacobians."""

from __future__ import annotations

import numpy as np

from kinematics.stewart._euler import euler_matrix


def leg_vectors(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``l_j = R b_j + p - a_j`` for poses ``(*batch, 6)``: ``(*batch, 6, 3)`` (eq. 7.9)."""
    R = euler_matrix(pose[..., 3:])
    Rb = np.einsum("...ij,kj->...ki", R, b)
    return Rb + pose[..., None, :3] - a


def inverse(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """IK, eq. (7.10): ``rho (*batch, 6)`` with rho_j = |R b_j + p - a_j| (one working mode)."""
    return np.linalg.norm(leg_vectors(a, b, pose), axis=-1)


def _rho_and_jacobian(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leg lengths ``(*batch, 6)`` and d rho / d pose ``(*batch, 6, 6)`` from one rotation.

    dR/dalpha b = e_x x (R b), dR/dbeta b = (Rx e_y) x (R b), dR/dgamma b = (R e_z) x (R b),
    so column k of the angular block is ``(R b_j x n_j) . w_k`` with the Euler axes
    w = (e_x, Rx e_y, R e_z) in W."""
    R = euler_matrix(pose[..., 3:])
    Rb = np.einsum("...ij,kj->...ki", R, b)
    l = Rb + pose[..., None, :3] - a
    rho = np.sqrt(np.sum(l * l, axis=-1))
    n = l / rho[..., None]
    al = pose[..., 3]
    zero, one = np.zeros_like(al), np.ones_like(al)
    W = np.stack(
        [np.stack([one, zero, zero], -1), np.stack([zero, np.cos(al), np.sin(al)], -1), R[..., :, 2]], axis=-1
    )  # (*batch, 3, 3): columns w_k
    return rho, np.concatenate([n, np.cross(Rb, n) @ W], axis=-1)


def pose_jacobian(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """d rho / d pose ``(*batch, 6, 6)`` (columns x, y, z, alpha, beta, gamma)."""
    return _rho_and_jacobian(a, b, pose)[1]


def twist_jacobian(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """d rho / d(v, omega) ``(*batch, 6, 6)``: row j is the unit Plücker line of leg j,
    ``[n_j, (R b_j) x n_j]`` (v: velocity of P, omega: angular velocity, both in W)."""
    l = leg_vectors(a, b, pose)
    n = l / np.linalg.norm(l, axis=-1, keepdims=True)
    Rb = np.einsum("...ij,kj->...ki", euler_matrix(pose[..., 3:]), b)
    return np.concatenate([n, np.cross(Rb, n)], axis=-1)


def det_jpose(a: np.ndarray, b: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """det of the pose Jacobian in twist coordinates (:func:`twist_jacobian`), ``(*batch,)``.

    Zero exactly at parallel (type II) singularities; free of the Euler-angle
    representation singularity: ``det(pose_jacobian) = det_jpose * cos(beta)``.
    """
    return np.linalg.det(twist_jacobian(a, b, pose))
