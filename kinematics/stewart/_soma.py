"""Study (soma) coordinates z = (e, g) of Stewart poses and the leg quadrics in them (Wampler 1996)."""

from __future__ import annotations

import numpy as np

from kinematics.stewart._euler import euler_from_matrix, euler_matrix


def _qmat_left(v: np.ndarray) -> np.ndarray:
    """Matrix of ``q -> (0, v) q`` for vectors ``v (..., 3)``: ``(..., 4, 4)``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    m = [o, -x, -y, -z, x, o, -z, y, y, z, o, -x, z, -y, x, o]
    return np.stack(m, axis=-1).reshape(*v.shape[:-1], 4, 4)


def _qmat_right(v: np.ndarray) -> np.ndarray:
    """Matrix of ``q -> q (0, v)`` for vectors ``v (..., 3)``: ``(..., 4, 4)``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    m = [o, -x, -y, -z, x, o, z, -y, y, -z, o, x, z, y, -x, o]
    return np.stack(m, axis=-1).reshape(*v.shape[:-1], 4, 4)


def _leg_quadrics(
    a0: np.ndarray, b0: np.ndarray, c0: np.ndarray, a1: np.ndarray, b1: np.ndarray, c1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients Q0, Q1, Q2 ``(*batch, 7, 8, 8)`` of the leg quadrics along the straight
    parameter path (a, b, c)(s) = (1 - s)(a0, b0, c0) + s (a1, b1, c1), plus the Study
    quadric (constant, in Q0). Shapes: a, b ``(*batch, 6, 3)``, c ``(*batch, 6)``."""
    da, db, dc = a1 - a0, b1 - b0, c1 - c0
    La0, Lda = _qmat_left(a0), _qmat_left(da)
    Rb0, Rdb = _qmat_right(b0), _qmat_right(db)
    batch = np.broadcast_shapes(a0.shape[:-2], b0.shape[:-2], c0.shape[:-1], c1.shape[:-1])
    Q = [np.zeros((*batch, 7, 8, 8), dtype=complex) for _ in range(3)]
    eye = np.eye(4)

    def sym(m: np.ndarray) -> np.ndarray:
        return m + np.swapaxes(m, -1, -2)

    ee = [
        c0[..., None, None] * eye - sym(np.swapaxes(La0, -1, -2) @ Rb0),
        dc[..., None, None] * eye - sym(np.swapaxes(Lda, -1, -2) @ Rb0 + np.swapaxes(La0, -1, -2) @ Rdb),
        -sym(np.swapaxes(Lda, -1, -2) @ Rdb),
    ]
    ge = [2 * (Rb0 - La0), 2 * (Rdb - Lda), None]
    for k in range(3):
        Q[k][..., :6, :4, :4] = ee[k]
        if ge[k] is not None:
            Q[k][..., :6, 4:, :4] = ge[k]
            Q[k][..., :6, :4, 4:] = np.swapaxes(ge[k], -1, -2)
    Q[0][..., :6, 4:, 4:] = 4 * eye
    Q[0][..., 6, :4, 4:] = 0.5 * eye
    Q[0][..., 6, 4:, :4] = 0.5 * eye
    return Q[0], Q[1], Q[2]


def soma_from_pose(pose: np.ndarray) -> np.ndarray:
    """Study (soma) coordinates ``z = (e, g) (*batch, 8)`` of poses ``(*batch, 6)``: unit
    quaternion e of R (w, x, y, z) and ``g = p e / 2``."""
    R = euler_matrix(np.asarray(pose[..., 3:], dtype=complex))
    # Quaternion from a (possibly complex) rotation matrix via the largest-diagonal branch.
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    e = np.stack(
        [
            1 + tr,
            R[..., 2, 1] - R[..., 1, 2],
            R[..., 0, 2] - R[..., 2, 0],
            R[..., 1, 0] - R[..., 0, 1],
        ],
        axis=-1,
    )
    alt = np.stack(
        [
            R[..., 2, 1] - R[..., 1, 2],
            1 + R[..., 0, 0] - R[..., 1, 1] - R[..., 2, 2],
            R[..., 0, 1] + R[..., 1, 0],
            R[..., 0, 2] + R[..., 2, 0],
        ],
        axis=-1,
    )
    e = np.where((np.abs(1 + tr) < 0.5)[..., None], alt, e)
    e = e / np.sqrt(np.sum(e * e, axis=-1, keepdims=True))
    p = np.concatenate([np.zeros((*pose.shape[:-1], 1)), pose[..., :3]], axis=-1).astype(complex)
    g = 0.5 * _qmul(p, e)
    return np.concatenate([e, g], axis=-1)


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    p0, p1, p2, p3 = (p[..., i] for i in range(4))
    q0, q1, q2, q3 = (q[..., i] for i in range(4))
    return np.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ],
        axis=-1,
    )


def pose_from_soma(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Complex poses ``(*batch, 6)``, rotation matrices ``(*batch, 3, 3)`` and the finiteness
    flag ``(*batch,)`` (False when e.e = 0: a solution at infinity) of soma coordinates."""
    e, g = z[..., :4], z[..., 4:]
    ee = np.sum(e * e, axis=-1)
    finite = np.abs(ee) > 1e-10 * np.sum(np.abs(e) ** 2, axis=-1)
    ee = np.where(finite, ee, 1.0)
    e0, e1, e2, e3 = (e[..., i] for i in range(4))
    R = (
        np.stack(
            [
                e0**2 + e1**2 - e2**2 - e3**2,
                2 * (e1 * e2 - e0 * e3),
                2 * (e1 * e3 + e0 * e2),
                2 * (e1 * e2 + e0 * e3),
                e0**2 - e1**2 + e2**2 - e3**2,
                2 * (e2 * e3 - e0 * e1),
                2 * (e1 * e3 - e0 * e2),
                2 * (e2 * e3 + e0 * e1),
                e0**2 - e1**2 - e2**2 + e3**2,
            ],
            axis=-1,
        ).reshape(*z.shape[:-1], 3, 3)
        / ee[..., None, None]
    )
    econj = e * np.array([1, -1, -1, -1])
    p = 2 * _qmul(g, econj)[..., 1:] / ee[..., None]
    pose = np.concatenate([p, euler_from_matrix(R)], axis=-1)
    return pose, R, finite
