"""Stewart-Gough platform (6-UPS) kinematics, thesis 4.3.1 and 7.3.1, eq. (7.9).

Frames and units: base frame W with +z up; ``a (6, 3)`` are the centres A_j of the universal
joints in W, ``b (6, 3)`` the centres B_j of the spherical joints in the platform frame
Sigma. Pose ``x = (x, y, z, alpha, beta, gamma)``: the origin P of Sigma in W and the XYZ
Euler angles, ``R = Rx(alpha) Ry(beta) Rz(gamma)`` (eq. 7.9). Joints: leg lengths
``rho_j = |R b_j + p - a_j|``. Lengths in metres, angles in radians.

Forward kinematics (:func:`forward`) finds *every* assembly mode, complex ones included,
without a starting guess: a parameter homotopy (Sommese & Wampler 2005, ch. 7) follows the
40 solutions of a generic complex Stewart platform (computed once per process with a
128-path total-degree homotopy, :func:`start_system`) to the target design and leg lengths.
The unknowns are Study's soma coordinates ``z = (e, g)`` in P^7 (Wampler 1996): rotation
quaternion ``e`` and ``g = p e / 2``, constrained by the Study quadric ``e . g = 0``; each leg
(7.9) multiplied by ``e . e`` is the homogeneous quadric

    c_j (e.e) + 4 g.g + 4 g.(e b_j) - 2 a_j.vec(e b_j e*) - 4 a_j.vec(g e*) = 0,
    c_j = a_j.a_j + b_j.b_j - rho_j^2,

so the system is seven quadrics on a random affine patch. :func:`forward_tracking` is the
fast local solver that continues one assembly mode from the previous pose (Newton).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from kinematics import homotopy

#: Imaginary parts (relative) below this count as a real assembly mode.
REAL_TOL = 1e-6
#: Two solutions closer than this (pose features) are one multiple solution.
MERGE_TOL = 1e-6
#: Seed of the generic start system (reproducible results).
START_SEED = 20180705
#: |det_jpose| below this on a whole slice: the plane is singular everywhere (no curves).
IDENTICALLY_SINGULAR = 1e-10
#: Number of complex solutions of the general Stewart platform (Raghavan 1993).
GENERIC_COUNT = 40


# ----------------------------------------------------------------------------- rotations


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


# ----------------------------------------------------------------------------- inverse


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


# ----------------------------------------------------------------------------- soma coordinates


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


# ----------------------------------------------------------------------------- forward


@dataclass(frozen=True)
class StartSystem:
    """A generic complex Stewart platform and its 40 solutions (the homotopy start).

    ``a, b (6, 3)``, ``c (6,)`` complex parameters; ``h (8,)`` the affine patch;
    ``z (40, 8)`` the solutions on the patch; ``total_degree_paths``: paths tracked to get them.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    h: np.ndarray
    z: np.ndarray
    total_degree_paths: int


def _dedupe(z: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """The rows of ``z`` (P, n) farther than ``tol (1 + |z_i|)`` from every earlier kept row
    (pairwise distances computed at once: this runs on every lab slider move)."""
    d = np.linalg.norm(z[:, None, :] - z[None, :, :], axis=-1)
    lim = tol * (1 + np.linalg.norm(z, axis=-1))
    keep: list[int] = []
    for i in range(len(z)):
        if not keep or bool(np.all(d[i, keep] > lim[i])):
            keep.append(i)
    return z[keep]


def _at_infinity(z: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Paths heading, near the end, to e = 0 (s > 0.9; the excess component of the soma
    formulation, where the 88 non-solution paths of the total-degree homotopy end) or to
    e.e = 0 (s > 0.99; poses at infinity, where the missing solutions of non-generic designs
    such as the 6-3 go). The e.e threshold, 1e-9 of |z|^2, is a platform ~3e4 times the
    design away: general designs do have complex solutions with |p| in the thousands
    (measured), which a looser threshold would drop. Returns bool (P,)."""
    nz2 = np.sum(np.abs(z) ** 2, axis=-1)
    ne2 = np.sum(np.abs(z[:, :4]) ** 2, axis=-1)
    ee = np.abs(np.sum(z[:, :4] ** 2, axis=-1))
    return ((s > 0.9) & (ne2 < 1e-8 * nz2)) | ((s > 0.99) & (ee < 1e-9 * nz2))


@functools.cache
def start_system(seed: int = START_SEED) -> StartSystem:
    """All 40 solutions of a random complex Stewart platform, computed on first use (~1 s).

    Total-degree homotopy in P^7: start system ``z_k^2 - z_7^2 = 0`` (k = 0..6, 2^7 = 128
    paths) times a random gamma, to the seven quadrics of the random platform. 40 paths end
    at finite nonsingular solutions; the other 88 go to the excess component e = 0,
    g.g = 0 and are discarded. Retries with new random data if a count other than 40 comes
    out (never observed), so the result is certified by the known Bezout-like count.
    """
    rng = np.random.default_rng(seed)
    for _ in range(8):
        a = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        b = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        c = rng.normal(size=6) + 1j * rng.normal(size=6)
        h = rng.normal(size=8) + 1j * rng.normal(size=8)
        gamma = np.exp(2j * np.pi * rng.uniform())
        Qt, _, _ = _leg_quadrics(a, b, c, a, b, c)
        D = np.zeros((7, 8, 8), dtype=complex)
        for k in range(7):
            D[k, k, k] = 1.0
            D[k, 7, 7] = -1.0
        signs = np.array(np.meshgrid(*([[1.0, -1.0]] * 7), indexing="ij")).reshape(7, -1).T
        v = np.concatenate([signs, np.ones((len(signs), 1))], axis=-1).astype(complex)
        z0 = v / (v @ h)[:, None]
        P = len(z0)
        # Groups of 16 paths keep each matrix product below OpenBLAS's threading threshold
        # (threaded small GEMMs are ~30x slower on a loaded 2-core machine).
        G = P // 16
        system = homotopy.QuadricHomotopy(
            Q0=np.repeat((gamma * D)[None], G, axis=0),
            Q1=np.repeat((Qt - gamma * D)[None], G, axis=0),
            Q2=np.zeros((G, 7, 8, 8)),
            h=h,
            paths_per_group=16,
        )
        res = homotopy.track(system, z0, step_min=1e-6, max_steps=1500, diverging=_at_infinity)
        ok = res.success & (res.cond < 1e8)
        _, _, finite = pose_from_soma(res.z)
        sols = _dedupe(res.z[ok & finite])
        if len(sols) == GENERIC_COUNT:
            return StartSystem(a=a, b=b, c=c, h=h, z=sols, total_degree_paths=P)
    raise RuntimeError("total-degree homotopy did not give 40 solutions")  # pragma: no cover


@dataclass(frozen=True)
class StewartForward:
    """All 40 FK solutions (assembly modes) of a batch, complex ones included.

    ``pose`` complex ``(*batch, 40, 6)``; ``real``, ``success`` bool ``(*batch, 40)``;
    ``multiplicity`` int ``(*batch, 40)``; ``iterations`` int ``(*batch, 40)`` (accepted
    continuation steps plus Newton iterations); ``residual`` float ``(*batch, 40)``: for
    real solutions max |rho(pose) - rho| after polishing, else the homotopy residual.
    Successful real solutions come first (highest z first), then complex ones, then the
    paths that failed or went to infinity (non-generic designs such as 6-3 platforms have
    fewer than 40 finite solutions); failed entries have ``pose`` 0 and ``success`` False.
    ``soma`` complex ``(*batch, 40, 8)``: the homotopy end points (same order), for a
    :class:`WarmStart`.
    """

    soma: np.ndarray
    pose: np.ndarray
    real: np.ndarray
    success: np.ndarray
    multiplicity: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray


@dataclass(frozen=True)
class WarmStart:
    """A complete FK solution set to continue from (same design): leg lengths ``rho (6,)``,
    the soma end points ``soma (40, 8)`` on the start patch and ``success (40,)``, as
    returned in :class:`StewartForward` by a previous :func:`forward`."""

    rho: np.ndarray
    soma: np.ndarray
    success: np.ndarray


def _leg_c(a: np.ndarray, b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    return np.sum(a * a, axis=-1) + np.sum(b * b, axis=-1) - rho**2


def _warm_paths(
    a1: np.ndarray, b1: np.ndarray, rho: np.ndarray, warm: WarmStart
) -> homotopy.PathResult | None:
    """Continue every solution of ``warm`` to leg lengths ``rho (6,)``: parameter homotopy in
    c with a complex detour, c(s) = (1 - s) c_prev + s c + gamma s (1 - s) delta (a random
    complex delta keeps the path off the real discriminant, so no two solutions meet on
    the way). None (use the full solve) unless every continued path arrives, none of them
    coincide and the number of solutions is unchanged."""
    st = start_system()
    idx = np.flatnonzero(warm.success)
    if len(idx) == 0 or warm.soma.shape != (len(st.z), 8):
        return None
    c0, c1 = _leg_c(a1, b1, np.asarray(warm.rho, dtype=float)), _leg_c(a1, b1, rho)
    Q0, Q1, Q2 = _leg_quadrics(a1, b1, c0[None], a1, b1, c1[None])
    rng = np.random.default_rng(START_SEED)
    delta = (rng.normal(size=6) + 1j * rng.normal(size=6)) * (np.max(np.abs(c1 - c0)) + 1e-3)
    bump = np.zeros((1, 7, 8, 8), dtype=complex)
    bump[0, :6, :4, :4] = delta[:, None, None] * np.eye(4)
    Q1, Q2 = Q1 + bump, Q2 - bump
    system = homotopy.QuadricHomotopy(Q0=Q0, Q1=Q1, Q2=Q2, h=st.h, paths_per_group=len(idx))
    res = homotopy.track(
        system, warm.soma[idx], max_steps=400, step_min=1e-6, step0=0.1, diverging=_at_infinity
    )
    _, _, finite = pose_from_soma(res.z)
    if not np.all(res.success & finite & (res.cond < 1e10)) or len(_dedupe(res.z)) != len(idx):
        return None
    m = len(st.z)
    z = np.array(warm.soma, dtype=complex)
    z[idx] = res.z
    success = np.zeros(m, dtype=bool)
    success[idx] = True
    steps = np.zeros(m, dtype=int)
    steps[idx] = res.steps
    residual = np.full(m, np.finfo(float).max)
    residual[idx] = res.residual
    cond = np.full(m, np.inf)
    cond[idx] = res.cond
    reason = np.full(m, homotopy.DIVERGING)
    reason[idx] = 0
    return homotopy.PathResult(
        z=z, s=np.ones(m), success=success, steps=steps, residual=residual, cond=cond, reason=reason
    )


def forward(a: np.ndarray, b: np.ndarray, rho: np.ndarray, warm: WarmStart | None = None) -> StewartForward:
    """FK by parameter homotopy from :func:`start_system`: every assembly mode of leg lengths
    ``rho (*batch, 6)`` for the real design ``a, b (6, 3)``; no starting guess.

    ``warm`` (single ``rho (6,)`` only): a complete solution set of the same design at
    nearby leg lengths; its solutions are continued (a short homotopy, ~5x faster) and the
    full solve runs instead whenever that continuation is not clean (:func:`_warm_paths`).
    """
    st = start_system()
    rho = np.asarray(rho, dtype=float)
    batch = rho.shape[:-1]
    B = int(np.prod(batch, dtype=int))
    rho2 = rho.reshape(B, 6)
    a1 = np.asarray(a, dtype=float)
    b1 = np.asarray(b, dtype=float)
    m = len(st.z)
    res = _warm_paths(a1, b1, rho, warm) if warm is not None and rho.shape == (6,) else None
    if res is None:
        c1 = _leg_c(a1, b1, rho2)  # (B, 6)
        Q0, Q1, Q2 = _leg_quadrics(st.a, st.b, st.c[None, :], a1, b1, c1)  # (B, 7, 8, 8)
        system = homotopy.QuadricHomotopy(Q0=Q0, Q1=Q1, Q2=Q2, h=st.h, paths_per_group=m)
        z0 = np.tile(st.z, (B, 1))
        res = homotopy.track(system, z0, max_steps=1000, step_min=1e-6, diverging=_at_infinity)
        res = _retry_stalled(res, z0, Q0, Q1, Q2, st.h, m)
    pose, _, finite = pose_from_soma(res.z)
    ok = res.success & finite & (res.cond < 1e10)
    pose = pose.reshape(B, m, 6)
    ok = ok.reshape(B, m)
    iters = res.steps.reshape(B, m)
    hres = res.residual.reshape(B, m)
    scale = 1.0 + np.max(np.abs(a1)) + np.max(np.abs(b1))
    imag = np.max(np.abs(pose.imag) / np.array([scale] * 3 + [1.0] * 3), axis=-1)
    real = ok & (imag <= REAL_TOL)
    # Polish the real solutions in pose space (real Newton on rho(pose) = rho).
    xr = np.where(real[..., None], pose.real, 0.0)
    target = np.broadcast_to(rho2[:, None, :], xr.shape)
    polished, n_it, resid, _ = _newton(a1, b1, target, wrap_angles(xr), max_iter=8)
    good = real & (resid <= 1e-9 * scale)
    pose = np.where(real[..., None], np.where(good[..., None], polished, xr) + 0j, pose)
    residual = np.where(real, resid, hres)
    iters = iters + np.where(real, n_it, 0)
    pose = np.where(ok[..., None], pose, 0.0)
    # Order: real (highest z first), complex (by Re z, then Im z), failed -- independent of
    # the path order, so warm and full solves list the same solutions the same way.
    cls = np.where(real, 0, np.where(ok, 1, 2))
    zr = np.round(pose.real[..., 2], 9)
    zi = np.round(pose.imag[..., 2], 9)
    order = np.lexsort((zi, np.where(real, -zr, zr), cls), axis=-1)
    take = functools.partial(np.take_along_axis, indices=order, axis=-1)
    pose = np.take_along_axis(pose, order[..., None], axis=-2)
    soma = np.take_along_axis(res.z.reshape(B, m, 8), order[..., None], axis=-2)
    real, ok, iters, residual = take(real), take(ok), take(iters), take(residual)
    mult = _multiplicity(pose, ok, scale)
    return StewartForward(
        soma=soma.reshape(*batch, m, 8),
        pose=pose.reshape(*batch, m, 6),
        real=real.reshape(*batch, m),
        success=ok.reshape(*batch, m),
        multiplicity=mult.reshape(*batch, m),
        iterations=iters.reshape(*batch, m),
        residual=residual.reshape(*batch, m),
    )


def _retry_stalled(
    res: homotopy.PathResult,
    z0: np.ndarray,
    Q0: np.ndarray,
    Q1: np.ndarray,
    Q2: np.ndarray,
    h: np.ndarray,
    m: int,
) -> homotopy.PathResult:
    """Track again, with 3x smaller steps and a 10x stricter predictor test, the paths that
    stalled or ran out of steps (not those that went to infinity, which non-generic designs
    such as the 6-3 legitimately have); keep the new end points that arrived."""
    bad = np.flatnonzero(np.isin(res.reason, (homotopy.STALLED, homotopy.MAX_STEPS)))
    if len(bad) == 0:
        return res
    grp = bad // m
    system = homotopy.QuadricHomotopy(Q0=Q0[grp], Q1=Q1[grp], Q2=Q2[grp], h=h, paths_per_group=1)
    again = homotopy.track(
        system,
        z0[bad],
        step0=0.005,
        step_max=0.03,
        predictor_tol=1e-4,
        max_steps=3000,
        step_min=1e-8,
        diverging=_at_infinity,
    )
    fields = {
        k: np.array(getattr(res, k)) for k in ("z", "s", "success", "steps", "residual", "cond", "reason")
    }
    fixed = again.success
    steps = fields["steps"][bad] + again.steps
    for k in fields:
        fields[k][bad[fixed]] = getattr(again, k)[fixed]
    fields["steps"][bad] = steps
    return homotopy.PathResult(**fields)


def _multiplicity(pose: np.ndarray, ok: np.ndarray, scale: float) -> np.ndarray:
    f = np.concatenate([pose[..., :3] / scale, np.exp(1j * pose[..., 3:])], axis=-1)
    d = np.linalg.norm(f[..., :, None, :] - f[..., None, :, :], axis=-1)
    close = (d <= MERGE_TOL) & ok[..., :, None] & ok[..., None, :]
    return np.where(ok, close.sum(axis=-1), 0)


# ----------------------------------------------------------------------------- tracking


@dataclass(frozen=True)
class TrackedPose:
    """Result of the local solver: ``pose (*batch, 6)`` real; ``success``, ``iterations``,
    ``residual`` (max |rho(pose) - rho|) per batch element."""

    pose: np.ndarray
    success: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray


def _newton(
    a: np.ndarray,
    b: np.ndarray,
    rho: np.ndarray,
    x0: np.ndarray,
    max_iter: int = 20,
    tol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched Newton on rho(x) = rho from x0; returns (x, iterations, residual, J_pose)."""
    x = np.array(x0, dtype=float)
    it = np.zeros(x.shape[:-1], dtype=int)
    r, J = _rho_and_jacobian(a, b, x)
    F = r - rho
    resid = np.max(np.abs(F), axis=-1)
    for _ in range(max_iter):
        active = resid > tol
        if not active.any():
            break
        with np.errstate(all="ignore"):
            try:
                dx = np.linalg.solve(J, F[..., None])[..., 0]
            except np.linalg.LinAlgError:  # an exactly singular Jacobian somewhere
                dx = (np.linalg.pinv(J) @ F[..., None])[..., 0]
        dx = np.where(np.isfinite(dx), dx, 0.0)
        # Limit the step (no jumps to another assembly mode far away).
        nrm = np.linalg.norm(dx, axis=-1, keepdims=True)
        dx = np.where(nrm > 0.2, dx * (0.2 / np.maximum(nrm, 1e-300)), dx)
        x = np.where(active[..., None], x - dx, x)
        it = it + active
        r, J = _rho_and_jacobian(a, b, x)
        F = r - rho
        resid = np.max(np.abs(F), axis=-1)
    return x, it, resid, J


def forward_tracking(
    a: np.ndarray, b: np.ndarray, rho: np.ndarray, previous: np.ndarray, max_iter: int = 20
) -> TrackedPose:
    """Continue the assembly mode of ``previous`` poses ``(*batch, 6)`` to leg lengths
    ``rho (*batch, 6)`` (damped Newton, ~0.1 ms per iteration). ``success`` also requires
    that det_jpose kept its sign (the mode did not jump across a singularity)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    previous = np.asarray(previous, dtype=float)
    x, it, resid, J = _newton(a, b, rho, previous, max_iter=max_iter)
    scale = 1.0 + np.max(np.abs(a)) + np.max(np.abs(b))
    # det_jpose = det(J_pose) / cos(beta), from the Jacobians Newton already has.
    d_new = np.linalg.det(J) * np.sign(np.cos(x[..., 4]))
    d_old = np.linalg.det(_rho_and_jacobian(a, b, previous)[1]) * np.sign(np.cos(previous[..., 4]))
    same_side = np.sign(d_new) == np.sign(d_old)
    success = (resid <= 1e-10 * scale) & same_side
    return TrackedPose(pose=wrap_angles(x), success=success, iterations=it, residual=resid)


def track_trajectory(
    a: np.ndarray, b: np.ndarray, rho_path: np.ndarray, pose0: np.ndarray, max_halvings: int = 6
) -> TrackedPose:
    """Follow one assembly mode along joints ``rho_path (steps, 6)`` from ``pose0 (6,)``
    (the mode at ``rho_path[0]``); a failed step is subdivided up to ``max_halvings`` times.
    Returns poses ``(steps, 6)``; after the first failure the remaining steps fail too."""
    steps = len(rho_path)
    out = np.zeros((steps, 6))
    success = np.zeros(steps, dtype=bool)
    iters = np.zeros(steps, dtype=int)
    resid = np.full(steps, np.inf)
    first = forward_tracking(a, b, rho_path[0], pose0)
    out[0], success[0], iters[0], resid[0] = first.pose, first.success, first.iterations, first.residual
    x = first.pose
    prev_rho = rho_path[0]
    for k in range(1, steps):
        if not success[k - 1]:
            break
        r = _subdivided(a, b, prev_rho, rho_path[k], x, max_halvings)
        out[k], success[k], iters[k], resid[k] = r.pose, r.success, r.iterations, r.residual
        x, prev_rho = r.pose, rho_path[k]
    return TrackedPose(pose=out, success=success, iterations=iters, residual=resid)


def _subdivided(
    a: np.ndarray, b: np.ndarray, r0: np.ndarray, r1: np.ndarray, x: np.ndarray, depth: int
) -> TrackedPose:
    r = forward_tracking(a, b, r1, x)
    if r.success or depth == 0:
        return r
    mid = 0.5 * (r0 + r1)
    h = _subdivided(a, b, r0, mid, x, depth - 1)
    if not h.success:
        return h
    r2 = _subdivided(a, b, mid, r1, h.pose, depth - 1)
    return TrackedPose(r2.pose, r2.success, h.iterations + r2.iterations, r2.residual)


# ----------------------------------------------------------------------------- singularities


def singularity_slice_pose(
    a: np.ndarray,
    b: np.ndarray,
    pose: np.ndarray,
    axes: tuple[int, int],
    lo: tuple[float, float],
    hi: tuple[float, float],
    samples: int = 120,
) -> list[np.ndarray]:
    """Planar slice of the parallel-singularity locus det_jpose = 0 in pose space: the two
    coordinates ``axes`` vary over ``[lo, hi]`` (a ``samples x samples`` grid, marching
    squares, then Newton refinement onto the curve), the others stay at ``pose (6,)``.
    Returns polylines ``(k, 6)`` of full poses; none when det_jpose vanishes identically on
    the plane (:data:`IDENTICALLY_SINGULAR`)."""
    from kinematics._contour import refine, zero_contours

    i, k = axes
    u = np.linspace(lo[0], hi[0], samples)
    v = np.linspace(lo[1], hi[1], samples)

    def fun(uv: np.ndarray) -> np.ndarray:
        x = np.broadcast_to(np.asarray(pose, dtype=float), (*uv.shape[:-1], 6)).copy()
        x[..., i] = uv[..., 0]
        x[..., k] = uv[..., 1]
        return det_jpose(a, b, x)

    U, V = np.meshgrid(u, v, indexing="ij")
    f = fun(np.stack([U, V], axis=-1))
    if np.max(np.abs(f)) < IDENTICALLY_SINGULAR:
        # det vanishes on the whole plane (e.g. the double ring with R = I): no curve to draw.
        return []
    step = min(u[1] - u[0], v[1] - v[0])
    out = []
    for line in zero_contours(f, u, v):
        pts = refine(line, fun, step)
        x = np.broadcast_to(np.asarray(pose, dtype=float), (len(pts), 6)).copy()
        x[:, i], x[:, k] = pts[:, 0], pts[:, 1]
        out.append(x)
    return out


def _slice_system(
    a: np.ndarray, b: np.ndarray, rho0: np.ndarray, fixed: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """G(x) = [rho_fixed(x) - rho0_fixed, det_jpose(x)] and its 5 x 6 Jacobian (the det row
    by central differences), for poses ``x (6,)``."""
    Jr = pose_jacobian(a, b, x)[fixed]
    h = 1e-6
    xs = np.concatenate([x + h * np.eye(6), x - h * np.eye(6), x[None]], axis=0)
    d = det_jpose(a, b, xs)
    grad = (d[:6] - d[6:12]) / (2 * h)
    G = np.concatenate([inverse(a, b, x)[fixed] - rho0[fixed], [d[12]]])
    return G, np.vstack([Jr, grad[None]])


def singularity_slice_joints(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    axes: tuple[int, int],
    seeds: np.ndarray,
    lo: float,
    hi: float,
    step: float = 0.01,
    max_points: int = 1500,
) -> list[np.ndarray]:
    """Slice of the singularity hypersurface in joint space: the curve of joints with
    rho_m = rho0_m for m not in ``axes`` where some assembly mode is singular.

    In pose space the curve is {x : rho_m(x) = rho0_m (4 legs), det_jpose(x) = 0}; from each
    seed pose ``seeds (s, 6)`` (e.g. the real assembly modes at rho0) a min-norm Newton walk
    reaches it and pseudo-arclength continuation (step ``step`` in pose space) traces it in
    both directions until it closes, leaves the joint box ``[lo, hi]^2`` (with a margin) or
    uses ``max_points``. Returns pose polylines ``(k, 6)`` (map them to joints with
    :func:`inverse`). Components not reachable from a seed are not found.
    """
    fixed = np.array([m for m in range(6) if m not in axes])
    curves: list[np.ndarray] = []
    margin = 0.25 * (hi - lo)
    for seed in np.asarray(seeds, dtype=float):
        x = seed.copy()
        ok = False
        for _ in range(60):
            G, J = _slice_system(a, b, rho0, fixed, x)
            if np.max(np.abs(G)) < 1e-11:
                ok = True
                break
            dx = np.linalg.lstsq(J, G, rcond=None)[0]
            n = np.linalg.norm(dx)
            if n > 0.05:
                dx *= 0.05 / n
            x = x - dx
        if not ok or not np.all(np.isfinite(x)):
            continue
        if any(np.min(np.linalg.norm(c - x, axis=-1)) < 3 * step for c in curves):
            continue
        curves.append(_trace(a, b, rho0, fixed, axes, x, lo - margin, hi + margin, step, max_points))
    return [c for c in curves if len(c) >= 2]


def _trace(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    fixed: np.ndarray,
    axes: tuple[int, int],
    x0: np.ndarray,
    lo: float,
    hi: float,
    step: float,
    max_points: int,
) -> np.ndarray:
    """Pseudo-arclength continuation of the 1-D solution set of :func:`_slice_system`."""
    branches = []
    for direction in (1.0, -1.0):
        pts = [x0]
        x = x0.copy()
        _, J = _slice_system(a, b, rho0, fixed, x)
        t = np.linalg.svd(J)[2][-1] * direction
        h = step
        closed = False
        while len(pts) < max_points // 2 and h > step * 1e-3:
            xp = x + h * t
            y = xp.copy()
            conv = False
            for _ in range(8):
                G, J = _slice_system(a, b, rho0, fixed, y)
                A = np.vstack([J, t[None]])
                rhs = np.concatenate([G, [t @ (y - xp)]])
                dy = np.linalg.solve(A, rhs) if abs(np.linalg.det(A)) > 1e-300 else np.full(6, np.nan)
                y = y - dy
                if not np.all(np.isfinite(y)):
                    break
                if np.linalg.norm(dy) < 1e-11:
                    conv = True
                    break
            if not conv or np.linalg.norm(y - x) > 2 * h:
                h *= 0.5
                continue
            tn = np.linalg.svd(J)[2][-1]
            t = tn if tn @ t > 0 else -tn
            x = y
            pts.append(x.copy())
            h = min(h * 1.3, step)
            r = inverse(a, b, x)[list(axes)]
            if np.any(r < lo) or np.any(r > hi):
                break
            if len(pts) > 10 and np.linalg.norm(x - x0) < 0.8 * step:
                pts.append(x0.copy())
                closed = True
                break
        branches.append(np.array(pts))
        if closed:
            return branches[0]
    return np.concatenate([branches[1][::-1], branches[0][1:]], axis=0)


__all__ = [
    "GENERIC_COUNT",
    "StartSystem",
    "StewartForward",
    "TrackedPose",
    "WarmStart",
    "det_jpose",
    "euler_from_matrix",
    "euler_matrix",
    "forward",
    "forward_tracking",
    "inverse",
    "leg_vectors",
    "pose_from_soma",
    "pose_jacobian",
    "singularity_slice_joints",
    "singularity_slice_pose",
    "soma_from_pose",
    "start_system",
    "track_trajectory",
    "twist_jacobian",
]
