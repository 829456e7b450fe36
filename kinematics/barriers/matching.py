"""Matching the manifolds of two neighbouring task points (thesis 7.2.3, Algorithm 7).

For every sample x of M(t_a), the samples of M(t_b) inside the box L_m centred at x are
found in the kd-tree T(t_b) (line 5), and the manifold B(x, t_a) is matched with the
manifolds B(y, t_b) of those samples (lines 6-8): ``omega[i, k]`` is "manifold k of t_b is in
Omega(i)".

Box size (7.5)-(7.7): the first-order expansion (7.5) of (7.2) at (x, t_a, psi_0), with
the passive rates eliminated by projecting onto the orthogonal complement of the columns of
df/dpsi (an "appropriate subset" of the equations, taken as their best combination), gives
(7.6) J_theta dtheta = J_t dt; its minimum-norm solution (7.7) is dtheta = J_theta^+ J_t dt
(J_theta^+ the pseudo-inverse, equal to J_theta^T (J_theta J_theta^T)^-1 where J_theta has
full row rank). The box half-size along theta_j is sigma_m |dtheta_j| (s_j^m = sigma_m 2
|dtheta_j|), with two guards the thesis leaves implicit: it is never smaller than the
clustering half-size sigma_c Delta theta_j (M(t_b) is only sampled every Delta theta_j, so a
zero-size box along an axis the manifold does not move along would miss it), and never
larger than ``cap`` times the range of the axis (near a singularity of the parametrisation
(7.7) grows without bound).

:func:`match` runs the box queries with the compiled sweep-and-prune of
:func:`kinematics.barriers._kernels.box_match`, and :func:`joint_rates` solves (7.5)-(7.7) by
compiled elimination; :func:`match_reference` (kd-tree ``query_ball_point``) and
:func:`joint_rates_reference` (projector and pseudo-inverse) are the plain versions the tests
compare them with.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from kinematics.barriers._kernels import box_match, min_norm_rates
from kinematics.barriers.clustering import Clustered
from kinematics.barriers.sampling import RedundantProblem

#: sigma_m of the 3RRR example of 7.3.3 (table 7.1); 15 for the Stewart examples
SIGMA_M = 2.0
#: largest matching half-size, as a fraction of the range of the axis
MATCH_CAP = 0.1


def joint_rates(problem: RedundantProblem, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """dtheta/dt of (7.7): ``(N, n, m)`` with dtheta = rates @ dt, the minimum-norm joint
    change that keeps (7.5) satisfied when the task point moves by dt."""
    return min_norm_rates(*problem.jacobians(theta, psi, t))


def joint_rates_reference(
    problem: RedundantProblem, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
) -> np.ndarray:
    """:func:`joint_rates` with numpy: (7.6) by the projector Q = I - df/dpsi (df/dpsi)^+,
    (7.7) by the pseudo-inverse."""
    f_theta, f_psi, f_t = problem.jacobians(theta, psi, t)
    n_eq = f_theta.shape[-2]
    if f_psi.shape[-1]:
        # Q: projector onto the orthogonal complement of range(df/dpsi)
        q, _ = np.linalg.qr(f_psi)
        proj = np.eye(n_eq) - q @ np.swapaxes(q, -1, -2)
    else:
        proj = np.broadcast_to(np.eye(n_eq), (*f_theta.shape[:-2], n_eq, n_eq))
    j_theta = proj @ f_theta
    j_t = -(proj @ f_t)
    return np.linalg.pinv(j_theta, rcond=1e-10) @ j_t


def match_boxes(
    a: Clustered,
    rates_a: np.ndarray,
    dt: np.ndarray,
    problem: RedundantProblem,
    sigma_m: float = SIGMA_M,
    cap: float = MATCH_CAP,
) -> np.ndarray:
    """Half-sizes of the boxes L_m ``(N_a, n)`` in the scaled coordinates of ``a``."""
    if not sigma_m >= 1.0:
        raise ValueError("sigma_m: the matching factor must be >= 1")
    dtheta = rates_a @ np.asarray(dt, dtype=float)
    half = np.maximum(sigma_m * np.abs(dtheta) / a.scale, 1.0)
    return np.minimum(half, np.maximum(cap * (problem.upper - problem.lower) / a.scale, 1.0))


def match(
    a: Clustered,
    b: Clustered,
    rates_a: np.ndarray,
    dt: np.ndarray,
    problem: RedundantProblem,
    sigma_m: float = SIGMA_M,
    cap: float = MATCH_CAP,
    full: bool = True,
) -> np.ndarray:
    """Algorithm 7: ``omega (N(t_a), N(t_b))`` bool for the move t_a -> t_a + ``dt``
    (``full=False``: partial Omega with the same empty rows and columns, see
    :func:`kinematics.barriers._kernels.box_match`)."""
    half = match_boxes(a, rates_a, dt, problem, sigma_m, cap)
    axes = getattr(problem, "bucket_axes", tuple(range(min(3, problem.n))))
    return box_match(a.scaled, half, a.labels, a.count, b.scaled, b.labels, b.count, axes, full)


def match_reference(
    a: Clustered,
    b: Clustered,
    rates_a: np.ndarray,
    dt: np.ndarray,
    problem: RedundantProblem,
    sigma_m: float = SIGMA_M,
    cap: float = MATCH_CAP,
) -> np.ndarray:
    """:func:`match` with the kd-tree T(t_b) (``cKDTree.query_ball_point``)."""
    omega = np.zeros((a.count, b.count), dtype=bool)
    if a.count == 0 or b.count == 0:
        return omega
    half = match_boxes(a, rates_a, dt, problem, sigma_m, cap)
    u_a = a.scaled
    hits = cKDTree(b.scaled).query_ball_point(u_a, r=half.max(axis=-1) + 1e-12, p=np.inf, return_sorted=False)
    lengths = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
    if lengths.sum() == 0:
        return omega
    src = np.repeat(np.arange(len(u_a)), lengths)
    dst = np.fromiter((k for h in hits for k in h), dtype=np.int64, count=int(lengths.sum()))
    inside = np.all(np.abs(b.scaled[dst] - u_a[src]) <= half[src] + 1e-12, axis=-1)
    omega[a.labels[src[inside]], b.labels[dst[inside]]] = True
    return omega


def vanished(omega: np.ndarray) -> bool:
    """Some manifold of t_a transforms into none of t_b (Omega(m_a) empty, eq. 7.3)."""
    return bool(omega.shape[0] and omega.shape[1] and not omega.any(axis=1).all())


def created(omega: np.ndarray) -> bool:
    """Some manifold of t_b comes from none of t_a (it is in no Omega(m_a), eq. 7.4)."""
    return bool(omega.shape[0] and omega.shape[1] and not omega.any(axis=0).all())
