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


def leg_blocks(Q0: np.ndarray, Q1: np.ndarray, Q2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The blocks of :func:`_leg_quadrics` that vary along the path, for the compiled tracker
    (:mod:`kinematics._homotopy_kernels`): ``E (B, 3, 6, 4, 4)`` (e-e block of the six legs,
    coefficients of 1, s, s^2) and ``G (B, 2, 6, 4, 4)`` (g-e block, coefficients of 1, s).
    The g-g block (4 I) and the Study quadric are the same for every design."""
    E = np.stack([Q0[..., :6, :4, :4], Q1[..., :6, :4, :4], Q2[..., :6, :4, :4]], axis=-4)
    G = np.stack([Q0[..., :6, 4:, :4], Q1[..., :6, 4:, :4]], axis=-4)
    return np.ascontiguousarray(E, dtype=complex), np.ascontiguousarray(G, dtype=complex)


def on_patch(z: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Soma points ``z (..., 8)`` scaled onto the affine patch ``h . z = 1``."""
    return z / (z @ h)[..., None]


def plane_of(points: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, float] | None:
    """``(n, d)`` with unit normal n and ``n . x = d`` for all ``points (k, 3)`` when they are
    coplanar (relative tolerance ``tol``), else None."""
    c = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - c)
    if s[-1] > tol * max(s[0], 1e-300):
        return None
    n = vt[-1]
    return n, float(n @ c)


def mirror_soma(
    z: np.ndarray, base_plane: tuple[np.ndarray, float], platform_plane: tuple[np.ndarray, float]
) -> np.ndarray:
    """Soma coordinates ``(..., 8)`` of the mirror assembly modes of a planar-base,
    planar-platform design: every platform joint reflected in the base plane ``n . x = d``
    (W). A reflected planar platform is the platform moved rigidly: R' = S R F, with S and F
    the reflections in the base plane and in the platform plane ``m . y = d'`` (Sigma), whose
    quaternion is ``e' = (0, n) e (0, m)``; ``p' = S p + 2 d n - 2 d' R' m``. Complex poses
    map to complex poses (polynomial maps); the result is projective (not on a patch)."""
    (n, d), (m, dm) = base_plane, platform_plane
    e, g = z[..., :4], z[..., 4:]
    ee = np.sum(e * e, axis=-1)[..., None]
    p = 2 * _qmul(g, e * np.array([1, -1, -1, -1]))[..., 1:] / ee
    nq = np.concatenate([[0.0], n]).astype(complex)
    mq = np.concatenate([[0.0], m]).astype(complex)
    e2 = _qmul(_qmul(np.broadcast_to(nq, e.shape), e), np.broadcast_to(mq, e.shape))
    R2m = _qmul(_qmul(e2, np.broadcast_to(mq, e.shape)), e2 * np.array([1, -1, -1, -1]))[..., 1:] / ee
    p2 = p - 2 * (p @ n)[..., None] * n + 2 * d * n - 2 * dm * R2m
    p2q = np.concatenate([np.zeros((*p2.shape[:-1], 1)), p2], axis=-1)
    return np.concatenate([e2, 0.5 * _qmul(p2q, e2)], axis=-1)
