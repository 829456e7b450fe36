"""Delta robot kinematics (thesis 4.3.1, fig. 4.3e; singularity slices of fig. 4.10c).

Frames and units: base frame with +z up and the origin at the base centre. Arm i (i = 1..3)
is hinged at radius ``R`` on the base at angle ``phi_i = 120 deg (i - 1)`` about +z, with the
radial unit vector ``u_i = (cos phi_i, sin phi_i, 0)``; it turns by ``theta_i`` in the
vertical plane through that radius (``theta_i = 0`` horizontal pointing outward, positive
downward), so the elbow is ``E_i = (R + la cos theta_i) u_i - la sin theta_i e_z``. The
forearm parallelogram of length ``lb`` ends at radius ``r`` on the platform at the same
angle: ``|P + r u_i - E_i| = lb`` for the platform centre ``P = (x, y, z)`` (z < 0 below the
base). Lengths in the units of the geometry, angles in radians.

Geometry is the 4-tuple ``g = (R, r, la, lb)`` of positive floats, validated by the caller
(``robots.delta``).

With the sphere centres ``C_i = E_i - r u_i`` the constraints are ``|P - C_i| = lb``: FK is
the intersection of three equal spheres (2 assembly modes, a complex pair when the spheres do
not meet); IK solves ``A cos theta + B sin theta + C = 0`` per arm (2 solutions each, 8
working modes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Geometry = tuple[float, float, float, float]

#: Arm angles phi_i about +z.
PHI = np.deg2rad([0.0, 120.0, 240.0])
#: Radial and tangential unit vectors of the arms, ``(3, 3)`` (rows i).
U = np.stack([np.cos(PHI), np.sin(PHI), np.zeros(3)], axis=-1)
V = np.stack([-np.sin(PHI), np.cos(PHI), np.zeros(3)], axis=-1)
EZ = np.array([0.0, 0.0, 1.0])
#: Imaginary parts below this (relative to the geometry scale) count as real.
REAL_TOL = 1e-9
#: h^2 below this (relative to lb^2) is a double solution (parallel singularity).
DOUBLE_TOL = 1e-10


def scale_of(g: Geometry) -> float:
    return float(max(g))


def elbows(g: Geometry, theta: np.ndarray) -> np.ndarray:
    """Elbow points ``E_i (*batch, 3, 3)`` for joints ``theta (*batch, 3)`` (complex-safe)."""
    R, _, la, _ = g
    c, s = np.cos(theta)[..., None], np.sin(theta)[..., None]
    return (R + la * c) * U - la * s * EZ


def sphere_centres(g: Geometry, theta: np.ndarray) -> np.ndarray:
    """``C_i = E_i - r u_i``, ``(*batch, 3, 3)``: the platform centre is at distance lb."""
    return elbows(g, theta) - g[1] * U


@dataclass(frozen=True)
class DeltaForward:
    """Both FK solutions of a batch: ``pose`` complex ``(*batch, 2, 3)``; ``real``
    ``(*batch, 2)``; ``multiplicity`` ``(*batch, 2)`` (2 at a parallel singularity, 0 where
    the three sphere centres are collinear and the solution set is a circle);
    ``h2 (*batch,)``: lb^2 minus the squared circumradius of the centres (> 0: two real
    modes, < 0: a complex pair, 0: singular). Solution 0 is the lower one (smaller z)."""

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    h2: np.ndarray


def _circumcentre(C: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Circumcentre ``(*batch, 3)``, unit normal ``(*batch, 3)`` (z <= 0) and |w|^2 of the
    triangles ``C (*batch, 3, 3)``; the normal of a degenerate triangle is -e_z."""
    A = C[..., 0, :]
    u = C[..., 1, :] - A
    v = C[..., 2, :] - A
    w = np.cross(u, v)
    w2 = np.sum(w * w, axis=-1)
    ok = w2 > 1e-24 * np.maximum(np.sum(u * u, axis=-1) * np.sum(v * v, axis=-1), 1e-300)
    w2s = np.where(ok, w2, 1.0)
    num = np.sum(u * u, axis=-1)[..., None] * np.cross(v, w) + np.sum(v * v, axis=-1)[..., None] * np.cross(
        w, u
    )
    cc = A + num / (2 * w2s[..., None])
    n = w / np.sqrt(w2s)[..., None]
    n = np.where((n[..., 2] > 0)[..., None], -n, n)
    n = np.where(ok[..., None], n, -EZ)
    cc = np.where(ok[..., None], cc, np.mean(C, axis=-2))
    return cc, n, np.where(ok, w2, 0.0)


def forward(g: Geometry, theta: np.ndarray) -> DeltaForward:
    """FK: both assembly modes for joints ``theta (*batch, 3)`` (three-sphere intersection).

    P = cc + t n with cc the circumcentre of C_1 C_2 C_3, n the unit normal of their plane
    (pointing down) and t = +-sqrt(h^2), h^2 = lb^2 - |cc - C_1|^2; complex when h^2 < 0.
    """
    theta = np.asarray(theta, dtype=float)
    lb = g[3]
    C = sphere_centres(g, theta)
    cc, n, w2 = _circumcentre(C)
    h2 = lb**2 - np.sum((cc - C[..., 0, :]) ** 2, axis=-1)
    double = np.abs(h2) <= DOUBLE_TOL * lb**2
    h2c = np.where(double, 0.0, h2)
    t = np.sqrt(h2c.astype(complex))
    pose = np.stack([cc + t[..., None] * n, cc - t[..., None] * n], axis=-2)
    real = np.broadcast_to((h2c >= 0)[..., None], pose.shape[:-1]).copy()
    degenerate = w2 == 0
    real &= ~degenerate[..., None]
    pose = np.where(real[..., None], pose.real + 0j, pose)
    mult = np.where(double, 2, 1)[..., None] * np.ones(2, dtype=int)
    mult = np.where(degenerate[..., None], 0, mult)
    return DeltaForward(pose=pose, real=real, multiplicity=mult, h2=h2)


def _arm_coefficients(g: Geometry, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of ``A cos theta_i + B sin theta_i + C = 0`` per arm, each ``(*batch, 3)``."""
    R, r, la, lb = g
    pu = pose @ U.T + r - R
    pv = pose @ V.T
    pz = pose[..., 2:3]
    A = -2 * la * pu
    B = 2 * la * pz
    C = pu**2 + pv**2 + pz**2 + la**2 - lb**2
    return A, B, C


def inverse(g: Geometry, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """IK: the two solutions of every arm, ``theta (*batch, 3, 2)`` complex and ``real
    (*batch, 3, 2)``. theta = psi +- acos(-C / sqrt(A^2 + B^2)), psi = atan2(B, A); the
    ``+`` branch (index 0) is the elbow-out one of the usual working posture."""
    A, B, C = _arm_coefficients(g, np.asarray(pose, dtype=float))
    rho = np.hypot(A, B)
    psi = np.arctan2(B, A)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(rho > 0, -C / np.where(rho > 0, rho, 1.0), np.inf)
    real = np.abs(c) <= 1.0 + 1e-12
    acos = np.where(real, np.arccos(np.clip(c, -1.0, 1.0)) + 0j, np.arccos(c.astype(complex)))
    acos = np.where(np.isfinite(acos), acos, 0.0)  # rho = 0: the arm is not constrained
    theta = np.stack([psi + acos, psi - acos], axis=-1)
    re = theta.real
    re = np.pi - np.mod(np.pi - re, 2 * np.pi)
    theta = re + 1j * theta.imag
    real2 = np.stack([real, real], axis=-1)
    theta = np.where(real2, theta.real + 0j, theta)
    return theta, real2


#: Working mode k uses branch ``(k >> i) & 1`` on arm i: ``MODES[k] = (b1, b2, b3)``.
MODES = np.array([[(k >> i) & 1 for i in range(3)] for k in range(8)])


def inverse_modes(g: Geometry, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All 8 working modes: joints ``(*batch, 8, 3)`` complex and ``real (*batch, 8)``."""
    theta, real = inverse(g, pose)
    arms = np.arange(3)
    q = theta[..., arms, MODES]  # (*batch, 8, 3)
    r = np.all(real[..., arms, MODES], axis=-1)
    return q, r


def constraint_residuals(g: Geometry, theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``|P - C_i|^2 - lb^2`` per arm, complex-safe, ``(*batch, 3)``."""
    C = sphere_centres(g, theta)
    d = pose[..., None, :] - C
    return np.sum(d * d, axis=-1) - g[3] ** 2


def jacobians(g: Geometry, theta: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J_pose ``(*batch, 3, 3)`` and J_joints ``(*batch, 3, 3)`` (diagonal) of the constraints
    f_i = |P - C_i(theta_i)|^2 - lb^2: ``J_pose dP + J_joints dtheta = 0``."""
    _, _, la, _ = g
    C = sphere_centres(g, theta)
    d = pose[..., None, :] - C  # (*batch, 3, 3)
    Jx = 2 * d
    dC = la * (-np.sin(theta)[..., None] * U - np.cos(theta)[..., None] * EZ)
    Jq = -2 * np.sum(d * dC, axis=-1)
    return Jx, Jq[..., None] * np.eye(3)


def det_jpose(g: Geometry, theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """det J_pose = 8 det[P - C_i], ``(*batch,)``: zero at parallel singularities (the
    two assembly modes merge, h^2 = 0)."""
    return np.linalg.det(jacobians(g, theta, pose)[0])


def det_jjoints(g: Geometry, theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """det J_joints, ``(*batch,)``: zero at serial singularities (workspace boundary, where
    two working modes of an arm merge)."""
    Jq = jacobians(g, theta, pose)[1]
    return Jq[..., 0, 0] * Jq[..., 1, 1] * Jq[..., 2, 2]


def parallel_function(g: Geometry, theta: np.ndarray) -> np.ndarray:
    """h^2 (thesis fig. 4.10c): lb^2 minus the squared circumradius of C_1 C_2 C_3, for joints
    ``(*batch, 3)``. Its zero set is the parallel-singularity surface in joint space (there
    the two assembly modes coincide and det J_pose = 0); > 0 inside the assemblable region."""
    return forward(g, theta).h2


def joint_slice(
    g: Geometry, fixed: int, value: float, lo: float, hi: float, samples: int = 181
) -> list[np.ndarray]:
    """Planar slice of the parallel-singularity surface with ``theta[fixed] = value``
    (fig. 4.10c): polylines ``(k, 3)`` of joints where h^2 = 0, with the two free joints on
    a ``samples x samples`` grid over ``[lo, hi]`` (marching squares + Newton refinement)."""
    from kinematics._contour import refine, zero_contours

    free = [i for i in range(3) if i != fixed]
    u = np.linspace(lo, hi, samples)

    def full(uv: np.ndarray) -> np.ndarray:
        q = np.empty((*uv.shape[:-1], 3))
        q[..., free[0]], q[..., free[1]], q[..., fixed] = uv[..., 0], uv[..., 1], value
        return q

    s4 = scale_of(g) ** 4

    def fun(uv: np.ndarray) -> np.ndarray:
        # h^2 |w|^4 = lb^2 |w|^4 - |num|^2 / 4 (w = normal of the centres' triangle): the same
        # sign as h^2 but smooth where the centres become collinear (h^2 -> -infinity).
        C = sphere_centres(g, full(uv))
        A = C[..., 0, :]
        u_, v_ = C[..., 1, :] - A, C[..., 2, :] - A
        w = np.cross(u_, v_)
        w2 = np.sum(w * w, axis=-1)
        num = np.sum(u_ * u_, axis=-1)[..., None] * np.cross(v_, w) + np.sum(v_ * v_, axis=-1)[
            ..., None
        ] * np.cross(w, u_)
        return (g[3] ** 2 * w2**2 - 0.25 * np.sum(num * num, axis=-1)) / (s4 * s4)

    U_, V_ = np.meshgrid(u, u, indexing="ij")
    f = fun(np.stack([U_, V_], axis=-1))
    step = u[1] - u[0]
    out = []
    for line in zero_contours(f, u, u):
        q = full(refine(line, fun, step))
        out.extend(_runs(q, np.abs(parallel_function(g, q)) <= 1e-6 * g[3] ** 2))
    return out


def pose_slice(
    g: Geometry,
    axes: tuple[int, int],
    value: float,
    lo: tuple[float, float],
    hi: tuple[float, float],
    samples: int = 161,
) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
    """Planar slice of the singularity loci in pose space: the coordinates ``axes`` vary,
    the third is ``value``.

    Returns ``(parallel, serial)``: ``parallel[k]`` are the polylines ``(m, 3)`` of poses
    where det J_pose = 0 in working mode k (only where that mode is real); ``serial`` the
    polylines where some arm's two solutions merge (A^2 + B^2 = C^2: the workspace boundary,
    det J_joints = 0, the same for every mode).
    """
    from kinematics._contour import refine, zero_contours

    (i, k) = axes
    other = 3 - i - k
    u = np.linspace(lo[0], hi[0], samples)
    v = np.linspace(lo[1], hi[1], samples)
    U_, V_ = np.meshgrid(u, v, indexing="ij")
    P = np.empty((*U_.shape, 3))
    P[..., i], P[..., k], P[..., other] = U_, V_, value

    def pose_of(line: np.ndarray) -> np.ndarray:
        x = np.empty((len(line), 3))
        x[:, i], x[:, k], x[:, other] = line[:, 0], line[:, 1], value
        return x

    def reach(x: np.ndarray) -> np.ndarray:
        # min over the arms of (A^2 + B^2 - C^2): >= 0 where every arm reaches the point.
        A, B, C = _arm_coefficients(g, x)
        return np.min((A**2 + B**2 - C**2) / (g[2] * g[3]) ** 2, axis=-1)

    step = min(u[1] - u[0], v[1] - v[0])
    serial = []
    for line in zero_contours(reach(P), u, v):
        x = pose_of(refine(line, lambda uv: reach(pose_of(uv)), step))
        serial.extend(_runs(x, np.abs(reach(x)) < 1e-9))
    q, real = inverse_modes(g, P)
    parallel = []
    for mode in range(8):

        def det_mode(uv: np.ndarray, mode: int = mode) -> np.ndarray:
            x = pose_of(uv)
            qm = inverse_modes(g, x)[0][:, mode, :].real
            return det_jpose(g, qm, x) / g[3] ** 3

        d = det_jpose(g, q[..., mode, :].real, P) / g[3] ** 3
        # Outside the region where the mode is real the sign is meaningless: use 0 there and
        # drop the spurious pieces along that region's edge below (|det| stays large).
        d = np.where(real[..., mode], d, 0.0)
        lines = []
        for line in zero_contours(d, u, v):
            pts = refine(line, det_mode, step)
            x = pose_of(pts)
            ok = inverse_modes(g, x)[1][:, mode] & (np.abs(det_mode(pts)) < 1e-8)
            lines.extend(_runs(x, ok))
        parallel.append(lines)
    return parallel, serial


def _runs(points: np.ndarray, ok: np.ndarray) -> list[np.ndarray]:
    out, start = [], None
    for j in range(len(points) + 1):
        good = j < len(points) and ok[j]
        if good and start is None:
            start = j
        elif not good and start is not None:
            if j - start > 1:
                out.append(points[start:j])
            start = None
    return out
