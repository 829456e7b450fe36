"""The planar 3RPR parallel robot, general and analytic (thesis 3.4, figs. 3.14-3.19, 4.10-4.11).

Frames and units: base joints A = (0, 0), C = (c2, 0), F = (c3, d3); platform joints
B = (x, y), D = B + l2 (cos phi, sin phi), E = B + l3 (cos(phi + beta), sin(phi + beta));
actuated lengths rho1 = |AB|, rho2 = |CD|, rho3 = |FE| (eqs. 3.29-3.31 for d3 = 0, beta = 0).
Pose (x, y, phi) of joint B and the direction of BD. Lengths in the units of the geometry
(arbitrary units for the thesis example).

Geometry is the 6-tuple ``g = (c2, c3, d3, l2, l3, beta)``, validated by the caller
(``robots.threerpr``).

Two FK solvers:

* :func:`forward_general`, any design: the three-circle problem (shared with the 3RRR) reduced
  to a sextic in z = exp(i phi) (Gosselin's sextic); all six solutions, complex included.
* :func:`forward_analytic`, flat platforms (d3 = 0, beta = 0 or pi; thesis fig. 3.14b): the
  cubic P(psi), psi = cos phi, of eqs. (3.36)-(3.40), x from (3.34), y from (3.41), and
  y = +-sqrt(s1 - x^2) (3.35) at phi = 0, pi, which yields the quadruple solutions on the
  gamma-curves (3.44), (3.47). beta = pi is the same robot with l3 replaced by -l3.

:func:`forward` picks the analytic solver exactly when the design is flat.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics._circle_kernels import companion_roots, newton_polish, poly_roots
from kinematics._contour import refine_lines, zero_contours
from kinematics._cusps import is_triple, newton_cusp, reversals
from kinematics.rprpr import complex_acos, cubic_roots

Geometry = tuple[float, float, float, float, float, float]

#: Relative tolerance under which two roots of the sextic are one multiple root.
ROOT_MERGE_TOL = 1e-6
#: Relative tolerance under which two FK solutions count as the same (multiplicity).
SOLUTION_MERGE_TOL = 1e-6
#: Imaginary parts below this (relative) count as real.
REAL_TOL = 1e-8


@dataclass(frozen=True)
class ThreeCircleForward:
    """All six FK solutions of the three-circle problem for a batch.

    ``pose``: complex ``(*batch, 6, 3)`` = (x, y, phi) of the platform reference point;
    ``real``: bool ``(*batch, 6)``; ``multiplicity``: int ``(*batch, 6)``; ``degenerate``:
    bool ``(*batch,)`` where the sextic vanishes identically (architecture or self-motion
    singularity: the solutions are not isolated).
    """

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    degenerate: np.ndarray


# ----------------------------------------------------------------------------- geometry


def base_points(g: Geometry) -> np.ndarray:
    """A, C, F as ``(3, 2)``."""
    c2, c3, d3, _, _, _ = g
    return np.array([[0.0, 0.0], [c2, 0.0], [c3, d3]])


def platform_points(g: Geometry) -> np.ndarray:
    """B, D, E in the platform frame (B at the origin, BD along +x) as ``(3, 2)``."""
    _, _, _, l2, l3, beta = g
    return np.array([[0.0, 0.0], [l2, 0.0], [l3 * np.cos(beta), l3 * np.sin(beta)]])


def is_analytic(g: Geometry) -> bool:
    """Flat base and platform (d3 = 0 and beta = 0 or pi): the analytic robot of fig. 3.14b."""
    _, _, d3, _, _, beta = g
    return d3 == 0.0 and abs(np.sin(beta)) < 1e-15


def scale_of(g: Geometry) -> float:
    c2, c3, d3, l2, l3, _ = g
    return float(max(abs(c2), abs(c3), abs(d3), l2, l3))


def rotate(p: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """R(phi) p for points ``p (..., 2)`` and angles broadcasting with ``p[..., 0]``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1)


def joints_of(base: np.ndarray, plat: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Leg vectors u_j = P + R(phi) q_j - A_j, ``(*batch, 3, 2)``, for ``pose (*batch, 3)``."""
    phi = pose[..., None, 2]
    return pose[..., None, :2] + rotate(plat, phi) - base


def inverse(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """IK, eqs. (3.29)-(3.31) generalised: rho ``(*batch, 3)`` for ``pose (*batch, 3)``.
    One working mode (each leg has one positive length)."""
    u = joints_of(base_points(g), platform_points(g), pose)
    return np.hypot(u[..., 0], u[..., 1])


def constraint_residuals(g: Geometry, rho: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """|u_j|^2 - rho_j^2 (complex-safe), ``(*batch, 3)``."""
    u = joints_of(base_points(g), platform_points(g), pose)
    return np.sum(u**2, axis=-1) - rho**2


def pose_jacobian(base: np.ndarray, plat: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """d(|u_j|^2 / 2)/d(x, y, phi), rows (u_j, cross(R q_j, u_j)), ``(*batch, 3, 3)``."""
    u = joints_of(base, plat, pose)
    r = rotate(plat, pose[..., None, 2])
    return np.concatenate([u, (r[..., 0] * u[..., 1] - r[..., 1] * u[..., 0])[..., None]], axis=-1)


def pose_jacobian_det(base: np.ndarray, plat: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """det of :func:`pose_jacobian`; zero at parallel singularities (the three leg lines
    concurrent or parallel). Shape ``(*batch,)``."""
    m = pose_jacobian(base, plat, pose)
    return np.linalg.det(m) if np.isrealobj(m) else _det3(m)


def _det3(m: np.ndarray) -> np.ndarray:
    return (
        m[..., 0, 0] * (m[..., 1, 1] * m[..., 2, 2] - m[..., 1, 2] * m[..., 2, 1])
        - m[..., 0, 1] * (m[..., 1, 0] * m[..., 2, 2] - m[..., 1, 2] * m[..., 2, 0])
        + m[..., 0, 2] * (m[..., 1, 0] * m[..., 2, 1] - m[..., 1, 1] * m[..., 2, 0])
    )


def det_parallel(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """det J_pose of the 3RPR at ``pose (*batch, 3)``; zero at parallel singularities."""
    return pose_jacobian_det(base_points(g), platform_points(g), pose)


# ----------------------------------------------------------------------------- general FK

# Trigonometric polynomials are arrays of complex Fourier coefficients c_k of exp(i k phi),
# k = -K..K along the last axis.
_COS = np.array([0.5, 0.0, 0.5], dtype=complex)
_SIN = np.array([0.5j, 0.0, -0.5j], dtype=complex)


def _tmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Product of trigonometric polynomials (convolution of coefficients), batched."""
    m, n = a.shape[-1], b.shape[-1]
    out = np.zeros((*np.broadcast_shapes(a.shape[:-1], b.shape[:-1]), m + n - 1), dtype=complex)
    for i in range(m):
        out[..., i : i + n] += a[..., i, None] * b
    return out


def _const(c: np.ndarray, width: int = 3) -> np.ndarray:
    out = np.zeros((*np.shape(c), width), dtype=complex)
    out[..., width // 2] = c
    return out


def _pad(a: np.ndarray, width: int) -> np.ndarray:
    k = (width - a.shape[-1]) // 2
    return np.pad(a, [(0, 0)] * (a.ndim - 1) + [(k, k)])


def sextic(base: np.ndarray, rho: np.ndarray, plat: np.ndarray, with_scale: bool = False) -> Any:
    """Coefficients (highest first) of the degree-6 polynomial in z = exp(i phi) whose roots
    are the FK orientations of the three-circle problem, ``(*batch, 7)``.

    With X = B_1 - A_1 and v_j(phi) = R q'_j - a_j (q'_j = q_j - q_1, a_j = A_j - A_1), the
    differences of the circle equations are linear in X: 2 v_j . X = b_j with
    b_j = rho_j^2 - rho_1^2 - |v_j|^2 (j = 2, 3). Cramer gives X = N / (2 D) (N of degree 2,
    D of degree 1 in exp(i phi)) and |X|^2 = rho_1^2 becomes |N|^2 - 4 rho_1^2 D^2 = 0, a
    trigonometric polynomial of degree 4 whose exp(+-4 i phi) terms cancel identically
    (N_x + i N_y has no exp(-2 i phi) term): a sextic after multiplying by z^3.
    ``base (*batch, 3, 2)``, ``rho (*batch, 3)``, ``plat (3, 2)``. With ``with_scale`` also
    returns the size ``(*batch,)`` of the two terms, against which a vanishing polynomial
    (no isolated solution) is detected.
    """
    a = base[..., 1:, :] - base[..., :1, :]  # (*batch, 2, 2)
    q = plat[1:] - plat[:1]  # (2, 2)
    vx = q[:, 0, None] * _COS - q[:, 1, None] * _SIN - _const(a[..., 0])
    vy = q[:, 0, None] * _SIN + q[:, 1, None] * _COS - _const(a[..., 1])
    aq = a[..., 0, None] * (q[:, 0, None] * _COS - q[:, 1, None] * _SIN) + a[..., 1, None] * (
        q[:, 0, None] * _SIN + q[:, 1, None] * _COS
    )
    r2 = rho**2
    b = _const(r2[..., 1:] - r2[..., :1] - np.sum(q**2, axis=-1) - np.sum(a**2, axis=-1)) + 2 * aq
    nx = _tmul(b[..., 0, :], vy[..., 1, :]) - _tmul(b[..., 1, :], vy[..., 0, :])
    ny = _tmul(vx[..., 0, :], b[..., 1, :]) - _tmul(vx[..., 1, :], b[..., 0, :])
    d = _tmul(vx[..., 0, :], vy[..., 1, :]) - _tmul(vy[..., 0, :], vx[..., 1, :])
    nn = _tmul(nx, nx) + _tmul(ny, ny)
    dd = 4 * r2[..., :1] * _pad(_tmul(d, d), 9)
    # poly[..., 0] and poly[..., 8] (exp(-+4 i phi)) vanish identically; all are real-valued
    # trigonometric polynomials so c_{-k} = conj(c_k).
    poly = (nn - dd)[..., 7:0:-1]
    if with_scale:
        return poly, np.maximum(np.abs(nn).max(axis=-1), np.abs(dd).max(axis=-1))
    return poly


def _merge_roots(r: np.ndarray, tol: float) -> np.ndarray:
    """Replace clusters of roots closer than ``tol`` (relative) by their mean, batched."""
    scale = np.maximum(1.0, np.abs(r))
    close = np.abs(r[..., :, None] - r[..., None, :]) <= tol * np.maximum(
        scale[..., :, None], scale[..., None, :]
    )
    return np.sum(np.where(close, r[..., None, :], 0), axis=-1) / close.sum(axis=-1)


def circle_fk(
    base: np.ndarray, rho: np.ndarray, plat: np.ndarray, ordered: bool = True
) -> ThreeCircleForward:
    """All six solutions of the three-circle problem: poses (x, y, phi) of the platform frame
    such that |P + R(phi) q_j - A_j| = rho_j. ``base (*batch, 3, 2)``, ``rho (*batch, 3)``,
    ``plat (3, 2)`` (platform points in the platform frame).

    Roots of :func:`sextic` (companion eigenvalues, clusters merged), phi = -i log z, X from
    Cramer's rule (or, where D(phi) = 0, from the line-circle intersection of one linear
    equation with |X| = rho_1), then two Newton steps on the full system polish every
    solution (a step is kept only if it lowers the residual).

    ``ordered=False`` finds the roots with the compiled Aberth-Ehrlich continuation
    (:func:`kinematics._circle_kernels.poly_roots`, several times faster; the companion
    eigenvalues for the cells where it did not converge): the same solutions, in another
    order per batch element (the planning lattice, which matches solutions by their
    features, not by index; a test compares the two).
    """
    base = np.asarray(base, dtype=float)
    rho = np.asarray(rho, dtype=float)
    batch = rho.shape[:-1]
    base = np.broadcast_to(base, (*batch, 3, 2))
    scale = max(float(np.max(np.abs(plat))), 1e-300)
    scale = np.maximum(scale, np.max(np.abs(base - base[..., :1, :]), axis=(-1, -2)))
    c, terms = sextic(base, rho, plat, with_scale=True)
    cmax = np.max(np.abs(c), axis=-1)
    degenerate = cmax <= 1e-10 * terms
    c = np.where(degenerate[..., None], np.array([1, 0, 0, 0, 0, 0, -1], dtype=complex), c)
    # A vanishing leading (trailing) coefficient sends a root to z = inf (0): keep it finite.
    tiny = 1e-12 * np.maximum(cmax, 1e-300)
    for k in (0, 6):
        small = np.abs(c[..., k]) < tiny
        c[..., k] = np.where(small, tiny, c[..., k])
    if ordered:
        z = companion_roots(c)
    else:
        z = poly_roots(np.ascontiguousarray(c.reshape(-1, 7))).reshape(c.shape[:-1] + (6,))
    z = _merge_roots(z, ROOT_MERGE_TOL)
    phi = np.angle(z) - 1j * np.log(np.abs(z))
    x = _solve_position(base, rho, plat, phi, scale)
    pose = np.concatenate([x, phi[..., None]], axis=-1)
    pose = _newton(base, rho, plat, pose, steps=2)
    p_ref = base[..., None, 0, :] + pose[..., :2] - rotate(plat[0], pose[..., 2])
    pose = np.concatenate([p_ref, pose[..., 2:]], axis=-1)
    return _finish(pose, scale, degenerate)


def _solve_position(
    base: np.ndarray, rho: np.ndarray, plat: np.ndarray, phi: np.ndarray, scale: np.ndarray
) -> np.ndarray:
    """X = B_1 - A_1 ``(*batch, 6, 2)`` for each root ``phi (*batch, 6)``."""
    a = base[..., None, 1:, :] - base[..., None, :1, :]  # (*batch, 1, 2, 2)
    q = plat[1:] - plat[:1]
    v = rotate(q, phi[..., None]) - a  # (*batch, 6, 2, 2)
    r2 = rho[..., None, :] ** 2
    b = r2[..., 1:] - r2[..., :1] - np.sum(v**2, axis=-1)  # (*batch, 6, 2)
    d = v[..., 0, 0] * v[..., 1, 1] - v[..., 0, 1] * v[..., 1, 0]
    nx = b[..., 0] * v[..., 1, 1] - b[..., 1] * v[..., 0, 1]
    ny = v[..., 0, 0] * b[..., 1] - v[..., 1, 0] * b[..., 0]
    sc = scale[..., None]
    good = np.abs(d) > 1e-7 * sc**2
    dd = np.where(good, d, 1.0)
    x = np.stack([nx / (2 * dd), ny / (2 * dd)], axis=-1)
    if np.all(good):
        return x
    # D(phi) = 0 (flat designs at phi = 0, pi): X on the line 2 v . X = b of the better
    # conditioned leg and on the circle |X| = rho_1; both intersections are candidates and
    # coincident roots of the sextic take one each (the two y of eq. 3.35).
    out = x.copy()
    for idx in zip(*np.nonzero(~good), strict=True):
        bi, k = idx[:-1], idx[-1]
        vv = v[(*bi, k)]
        j = int(np.argmax(np.abs(np.sum(vv**2, axis=-1))))
        w = vv[j]
        ww = np.sum(w**2)
        perp = np.array([-w[1], w[0]])
        t2 = (rho[(*bi, 0)] ** 2 - b[(*bi, k, j)] ** 2 / (4 * ww)) / ww
        t = np.sqrt(complex(t2))
        cands = [b[(*bi, k, j)] / (2 * ww) * w + s * t * perp for s in (1.0, -1.0)]
        res = [abs(np.sum((cd + v[(*bi, k, 1 - j)]) ** 2) - rho[(*bi, 2 - j)] ** 2) for cd in cands]
        # How many earlier roots share this phi: alternate the sign between them.
        same = [kk for kk in range(k) if not good[(*bi, kk)] and abs(phi[(*bi, kk)] - phi[(*bi, k)]) <= 1e-6]
        tie = abs(res[0] - res[1]) <= 1e-9 * scale[bi] ** 2
        pick = len(same) % 2 if tie else int(np.argmin(res))
        out[(*bi, k)] = cands[pick]
    return out


def _residual(base: np.ndarray, rho: np.ndarray, plat: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Circle equations with X = pose[:2] measured from A_1 and the platform point 1 as
    reference: ``(*batch, m, 3)``."""
    a = base - base[..., :1, :]
    q = plat - plat[:1]
    u = pose[..., None, :2] + rotate(q, pose[..., None, 2]) - a[..., None, :, :]
    return np.sum(u**2, axis=-1) - rho[..., None, :] ** 2


def _newton(base: np.ndarray, rho: np.ndarray, plat: np.ndarray, pose: np.ndarray, steps: int) -> np.ndarray:
    """``steps`` Newton steps on the circle equations for every solution ``pose (*batch, m,
    3)``, each kept only if it lowers the residual (compiled:
    :func:`kinematics._circle_kernels.newton_polish`; numpy reference :func:`_newton_reference`)."""
    batch, m = pose.shape[:-2], pose.shape[-2]
    a = np.broadcast_to(base - base[..., :1, :], (*batch, 3, 2)).reshape(-1, 3, 2)
    r = np.broadcast_to(rho, (*batch, 3)).reshape(-1, 3)
    out = newton_polish(
        np.ascontiguousarray(a, dtype=float),
        np.ascontiguousarray(r, dtype=float),
        np.ascontiguousarray(plat - plat[:1], dtype=float),
        np.ascontiguousarray(pose.reshape(-1, m, 3), dtype=complex),
        steps,
    )
    return out.reshape(pose.shape)


def _newton_reference(
    base: np.ndarray, rho: np.ndarray, plat: np.ndarray, pose: np.ndarray, steps: int
) -> np.ndarray:
    a = base - base[..., :1, :]
    q = plat - plat[:1]
    for _ in range(steps):
        phi = pose[..., None, 2]
        rq = rotate(q, phi)  # (*batch, m, 3, 2)
        u = pose[..., None, :2] + rq - a[..., None, :, :]
        f = np.sum(u**2, axis=-1) - rho[..., None, :] ** 2
        drq = np.stack([-rq[..., 1], rq[..., 0]], axis=-1)
        jac = 2 * np.concatenate([u, np.sum(u * drq, axis=-1)[..., None]], axis=-1)
        det = _det3(jac)
        ok = np.abs(det) > 1e-14 * np.maximum(1.0, np.max(np.abs(jac), axis=(-1, -2))) ** 3
        jac_safe = np.where(ok[..., None, None], jac, np.eye(3))
        step = np.linalg.solve(jac_safe, f[..., None])[..., 0]
        cand = pose - np.where(ok[..., None], step, 0)
        fn = _residual(base, rho, plat, cand)
        better = np.linalg.norm(fn, axis=-1) < np.linalg.norm(f, axis=-1)
        pose = np.where(better[..., None], cand, pose)
    return pose


def _finish(pose: np.ndarray, scale: np.ndarray, degenerate: np.ndarray) -> ThreeCircleForward:
    sc = np.asarray(scale)[..., None]
    phi = pose[..., 2]
    real = (np.abs(phi.imag) <= REAL_TOL) & np.all(
        np.abs(pose[..., :2].imag) <= REAL_TOL * sc[..., None], axis=-1
    )
    phi = np.where(np.abs(phi.imag) <= REAL_TOL, phi.real + 0j, phi)
    phi = (phi.real + np.pi) % (2 * np.pi) - np.pi + 1j * phi.imag
    xy = np.where(real[..., None], pose[..., :2].real + 0j, pose[..., :2])
    pose = np.concatenate([xy, phi[..., None]], axis=-1)
    return ThreeCircleForward(
        pose=pose, real=real, multiplicity=_multiplicity(pose, sc), degenerate=degenerate
    )


def _multiplicity(pose: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """For each solution, how many of the solutions of its batch element coincide with it."""
    phi = pose[..., 2]
    f = np.stack(
        [
            np.cos(phi.real),
            np.sin(phi.real),
            phi.imag,
            pose[..., 0].real / scale,
            pose[..., 0].imag / scale,
            pose[..., 1].real / scale,
            pose[..., 1].imag / scale,
        ],
        axis=-1,
    )
    d2 = np.sum((f[..., :, None, :] - f[..., None, :, :]) ** 2, axis=-1)
    return np.sum(d2 <= SOLUTION_MERGE_TOL**2, axis=-1)


def forward_general(g: Geometry, rho: np.ndarray, ordered: bool = True) -> ThreeCircleForward:
    """FK of any 3RPR: all six solutions (x, y, phi) of the sextic, ``rho (*batch, 3)``
    (``ordered``: see :func:`circle_fk`)."""
    return circle_fk(base_points(g), rho, platform_points(g), ordered)


# ----------------------------------------------------------------------------- analytic FK


def _flat(g: Geometry) -> tuple[float, float, float, float]:
    """(c2, c3, l2, L3) of a flat design, L3 = l3 cos(beta) = +-l3 (beta = 0 or pi)."""
    c2, c3, _, l2, l3, beta = g
    return c2, c3, l2, l3 * float(np.sign(np.cos(beta)))


def cubic_coefficients(g: Geometry, rho: np.ndarray) -> np.ndarray:
    """(K3, K2, K1, K0) of P(psi), eqs. (3.36)-(3.40); ``(*batch, 4)``. Flat designs only."""
    c2, c3, l2, l3 = _flat(g)
    s1 = rho[..., 0] ** 2
    s2 = rho[..., 1] ** 2 - c2**2 - l2**2
    s3 = rho[..., 2] ** 2 - c3**2 - l3**2
    c32, l23 = c3 - c2, l2 - l3
    k3 = np.full_like(s1, 8 * c2 * c3 * l2 * l3 * c32 * l23)  # (3.37)
    k2 = 4 * (
        c2**2 * c3**2 * l23**2
        + l2**2 * l3**2 * c32**2
        + (c3 * l2 + c2 * l3) * c32 * l23 * s1
        + (c32 * l2 - c2 * l23) * c3 * l3 * s2
        + (l23 * c3 - l3 * c32) * c2 * l2 * s3
    )  # (3.38)
    k1 = 2 * (
        c32 * l23 * s1**2
        - c3 * l3 * s2**2
        - c2 * l2 * s3**2
        + (l3 * c32 - c3 * l23) * s1 * s2
        + (c2 * l23 - l2 * c32) * s1 * s3
        + (c3 * l2 + c2 * l3) * s2 * s3
        - 2 * l23 * c32 * (c2 * c3 + l2 * l3) * s1
        + 2 * (c3**2 * c2 * l23 - l3**2 * l2 * c32) * s2
        + 2 * (l2**2 * l3 * c32 - c2**2 * c3 * l23) * s3
    )  # (3.39)
    k0 = (
        (c32**2 + l23**2) * s1**2
        + (c3**2 + l3**2) * s2**2
        + (c2**2 + l2**2) * s3**2
        + 2 * (l3 * l23 - c3 * c32) * s1 * s2
        + 2 * (c2 * c32 - l2 * l23) * s1 * s3
        - 2 * (c2 * c3 + l2 * l3) * s2 * s3
        - 4 * (c3 * l2 - c2 * l3) ** 2 * s1
    )  # (3.40)
    return np.stack([k3, k2, k1, k0], axis=-1)


def forward_analytic(g: Geometry, rho: np.ndarray) -> ThreeCircleForward:
    """FK of the analytic 3RPR (d3 = 0, beta = 0 or pi), thesis 3.4.1: all six solutions.

    For each root psi of (3.36), phi+- = +-acos(psi) (3.8, 3.26), x from (3.34) and y with
    y^2 = s1 - x^2 (3.35), the sign fixed by the linear equation (3.33) whose solution is
    (3.41), then two guarded Newton steps on (3.29)-(3.31). This stays exact at phi = 0, pi
    (psi = +-1, the 0- and pi-hyperboloids) where
    (3.41) is 0/0, and gives y = 0 for both signs on the gamma-curves (3.44), (3.47): the
    quadruple solutions.
    """
    c2, c3, l2, l3 = _flat(g)
    rho = np.asarray(rho, dtype=float)
    psi = cubic_roots(cubic_coefficients(g, rho))  # (*batch, 3)
    s1 = (rho[..., 0] ** 2)[..., None]
    s2 = (rho[..., 1] ** 2 - c2**2 - l2**2)[..., None]
    s3 = (rho[..., 2] ** 2 - c3**2 - l3**2)[..., None]
    c32, l23 = c3 - c2, l2 - l3
    e = c3 * l2 - c2 * l3
    x = (-2 * l2 * l3 * c32 * psi + l2 * (s1 - s3) + l3 * (s2 - s1)) / (2 * e)  # (3.34)
    phi_p = complex_acos(psi)
    scale = scale_of(g)
    radicand = s1 - x**2  # (3.35)
    radicand = np.where(np.abs(radicand) <= 1e-13 * scale**2, 0.0, radicand)
    y_abs = np.sqrt(radicand.astype(complex))
    sin_p = np.sin(phi_p)
    rhs = s2 - s3 + 2 * (c2 * l2 - c3 * l3) * psi - 2 * (c32 + l23 * psi) * x  # (3.33)
    lhs = 2 * l23 * sin_p
    y_p = np.where(np.abs(-lhs * y_abs - rhs) < np.abs(lhs * y_abs - rhs), -y_abs, y_abs)
    n = psi.shape[:-1]
    phi = np.stack([phi_p, -phi_p], axis=-1).reshape(*n, 6)
    xs = np.stack([x, x], axis=-1).reshape(*n, 6)
    ys = np.stack([y_p, -y_p], axis=-1).reshape(*n, 6)
    pose = np.stack([xs, ys, phi], axis=-1)
    # Polish simple solutions (B is the platform origin and A the base origin, so the pose
    # is also the unknown of :func:`_newton`); multiple ones have a singular Jacobian and stay.
    base = np.broadcast_to(base_points(g), (*n, 3, 2))
    pose = _newton(base, rho, platform_points(g), pose, steps=2)
    return _finish(pose, np.full(n, scale), np.zeros(n, dtype=bool))


def forward(g: Geometry, rho: np.ndarray, ordered: bool = True) -> ThreeCircleForward:
    """All six FK solutions: the analytic cubic for flat designs, the sextic otherwise
    (``ordered=False``: any solution order, see :func:`circle_fk`)."""
    return forward_analytic(g, rho) if is_analytic(g) else forward_general(g, rho, ordered)


# ----------------------------------------------------------------------------- singularities


def slice_configurations(g: Geometry, fixed: int, value: float, tp: np.ndarray) -> np.ndarray:
    """Poses ``(*batch, 3)`` with rho_fixed = value, parameterised by ``tp (*batch, 2)`` =
    (theta, phi): the platform joint of leg ``fixed`` at A_fixed + value (cos theta, sin
    theta) (the polar parameterisation of thesis 3.6, eqs. 3.66-3.67)."""
    base, plat = base_points(g), platform_points(g)
    theta, phi = tp[..., 0], tp[..., 1]
    pk = base[fixed] + value * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    xy = pk - rotate(plat[fixed], phi)
    return np.concatenate([xy, phi[..., None]], axis=-1)


def slice_curves(g: Geometry, fixed: int, value: float, n: int = 181) -> list[tuple[np.ndarray, np.ndarray]]:
    """Planar slice of the joint-space parallel-singularity surface at rho_fixed = value
    (fig. 4.10c, fig. 3.17a): polylines of ``(joints (k, 3), pose (k, 3))``.

    det J_pose = 0 is contoured on the torus (theta, phi) of :func:`slice_configurations`,
    refined by Newton steps, and mapped to the joint space by the IK."""
    t = np.linspace(-np.pi, np.pi, n, endpoint=False)
    T, P = np.meshgrid(t, t, indexing="ij")

    def f(tp: np.ndarray) -> np.ndarray:
        return det_parallel(g, slice_configurations(g, fixed, value, tp))

    grid = f(np.stack([T, P], axis=-1))
    out = []
    for line in refine_lines(zero_contours(grid, t, t, (True, True)), f, 2 * np.pi / n):
        pose = slice_configurations(g, fixed, value, line)
        pose[:, 2] = (pose[:, 2] + np.pi) % (2 * np.pi) - np.pi
        out.append((inverse(g, pose), pose))
    return out


def surface_slices(g: Geometry, fixed: int, values: np.ndarray, n: int = 101) -> list[np.ndarray]:
    """The joint-space singularity surface (fig. 3.15a) as a stack of slices
    rho_fixed = v for each of ``values``: joint polylines ``(k, 3)``."""
    return [q for v in np.asarray(values, dtype=float) for q, _ in slice_curves(g, fixed, float(v), n)]


def cusps(
    g: Geometry,
    fixed: int,
    value: float,
    curves: list[tuple[np.ndarray, np.ndarray]],
    keep: Callable[[np.ndarray], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Cusps of the slice rho_fixed = value (triple FK solutions; two of them meet at a
    swallowtail when the design is deformed, figs. 4.11d-g): Newton
    (:func:`kinematics._cusps.newton_cusp`) from the reversals of the slice ``curves`` of
    :func:`slice_curves`; ``keep(joints (3,))`` picks the reversals worth refining (all by
    default). Returns joints ``(m, 3)`` and poses ``(m, 3)``."""
    base, plat = base_points(g), platform_points(g)

    def config(tp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = slice_configurations(g, fixed, value, tp)
        return p, pose_jacobian(base, plat, p)

    qs: list[np.ndarray] = []
    ps: list[np.ndarray] = []
    for q0, p0 in reversals(curves, [j for j in range(3) if j != fixed]):
        if keep is not None and not keep(q0):
            continue
        pk = p0[:2] + rotate(plat[fixed], p0[2]) - base[fixed]
        tp = newton_cusp(config, fixed, np.array([np.arctan2(pk[1], pk[0]), p0[2]]))
        if tp is None:
            continue
        pose_c = slice_configurations(g, fixed, value, tp)
        q_c = inverse(g, pose_c)
        if not is_triple(forward(g, q_c).pose, pose_c):
            continue
        pose_c[2] = (pose_c[2] + np.pi) % (2 * np.pi) - np.pi
        if all(np.abs(q_c - q).max() > 1e-6 for q in qs):
            qs.append(q_c)
            ps.append(pose_c)
    return np.array(qs).reshape(-1, 3), np.array(ps).reshape(-1, 3)


def constant_orientation_singularities(
    g: Geometry, phi: float, box: tuple[float, float, float, float], n: int = 161
) -> list[np.ndarray]:
    """Parallel singularities at constant orientation (a conic in (x, y)), inside
    ``box = (xmin, xmax, ymin, ymax)``: polylines ``(k, 2)`` of (x, y)."""
    x = np.linspace(box[0], box[1], n)
    y = np.linspace(box[2], box[3], n)
    X, Y = np.meshgrid(x, y, indexing="ij")

    def f(p: np.ndarray) -> np.ndarray:
        return det_parallel(g, np.concatenate([p, np.full((*p.shape[:-1], 1), phi)], axis=-1))

    grid = f(np.stack([X, Y], axis=-1))
    step = max(x[1] - x[0], y[1] - y[0])
    return refine_lines(zero_contours(grid, x, y), f, step)


def workspace_grid(
    g: Geometry,
    rho_min: float,
    rho_max: float,
    phi: float | None = None,
    n: int = 121,
    n_phi: int = 72,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant-orientation workspace at ``phi`` (fig. 4.10a), or with ``phi=None`` the
    reachable workspace (positions of B reachable with at least one of ``n_phi`` sampled
    orientations, fig. 4.10b), for leg lengths in [rho_min, rho_max].
    Returns ``(x (n,), y (n,), mask (n, n))``."""
    base, plat = base_points(g), platform_points(g)
    reach = rho_max + scale_of(g)
    x = np.linspace(-reach, reach + scale_of(g), n)
    y = np.linspace(-reach, reach, n)
    X, Y = np.meshgrid(x, y, indexing="ij")
    phis = np.array([phi]) if phi is not None else np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    mask = np.zeros(X.shape, dtype=bool)
    for ph in phis:
        ok = np.ones(X.shape, dtype=bool)
        rq = rotate(plat, np.array(ph))
        for j in range(3):
            r = np.hypot(X + rq[j, 0] - base[j, 0], Y + rq[j, 1] - base[j, 1])
            ok &= (r >= rho_min) & (r <= rho_max)
        mask |= ok
    return x, y, mask


def workspace_boundary(mask: np.ndarray, x: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
    """Border polylines ``(k, 2)`` of a boolean workspace grid (marching squares at 1/2)."""
    return zero_contours(mask.astype(float) - 0.5, x, y)


# ----------------------------------------------------------------------------- analytic extras


def hyperboloid_coefficients(g: Geometry, kind: str) -> tuple[float, float, float, float]:
    """(alpha, beta, gamma, delta) of alpha rho1^2 + beta rho2^2 + gamma rho3^2 = delta:
    the pi-hyperboloid (3.42) for ``kind='pi'``, the 0-hyperboloid (3.45) for ``kind='0'``."""
    c2, c3, l2, l3 = _flat(g)
    if kind == "pi":
        a, b, c = c2 - c3 + l2 - l3, c3 + l3, c2 + l2
    else:
        a, b, c = c2 - c3 - l2 + l3, c3 - l3, c2 - l2
    return a, b, -c, a * b * c


def hyperboloid_slice(
    g: Geometry, kind: str, fixed: int, value: float, span: float, n: int = 241
) -> list[np.ndarray]:
    """The pi- or 0-hyperboloid cut by the plane rho_fixed = value, as polylines of joints
    ``(k, 3)`` with the other two lengths in [0, span] (fig. 3.17a)."""
    coef = hyperboloid_coefficients(g, kind)
    alpha = [coef[0], coef[1], coef[2]]
    free = [j for j in range(3) if j != fixed]
    u = np.linspace(0.0, span, n)
    out = []
    for a_idx, b_idx in ((free[0], free[1]), (free[1], free[0])):
        if alpha[b_idx] == 0:
            continue
        rest = coef[3] - alpha[fixed] * value**2 - alpha[a_idx] * u**2
        v2 = rest / alpha[b_idx]
        ok = (v2 >= 0) & (v2 <= span**2)
        v = np.sqrt(np.where(ok, v2, 0.0))
        rho = np.zeros((n, 3))
        rho[:, fixed] = value
        rho[:, a_idx] = u
        rho[:, b_idx] = v
        # Parameterise by the coordinate along which the curve is a graph (steeper half
        # is taken by the swapped pass).
        slope = np.abs(np.gradient(v, u))
        ok &= slope <= 1.0 + 1e-12
        idx = np.nonzero(ok)[0]
        if idx.size:
            for run in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1):
                if len(run) > 1:
                    out.append(rho[run])
    return out


def gamma_curve(g: Geometry, name: str, omega: np.ndarray) -> np.ndarray:
    """Joints ``(*omega.shape, 3)`` on the gamma-curves of quadruple FK solutions:
    ``'pi+'``, ``'pi-'`` (3.44, phi = pi, y = 0) and ``'0+'``, ``'0-'`` (3.47, phi = 0, y = 0),
    for omega = rho2 > 0."""
    c2, c3, l2, l3 = _flat(g)
    sign = 1.0 if name.endswith("+") else -1.0
    w = np.asarray(omega, dtype=float)
    if name.startswith("pi"):
        r1, r3 = np.abs(c2 + l2 + sign * w), np.abs(c2 - c3 + l2 - l3 + sign * w)
    else:
        r1, r3 = np.abs(c2 - l2 + sign * w), np.abs(c2 - c3 - l2 + l3 + sign * w)
    return np.stack([r1, w, r3], axis=-1)


def trajectory_t0(theta: np.ndarray) -> np.ndarray:
    """Trajectory t0 (3.48) encircling gamma_0^- for the thesis design, ``(*theta, 3)``."""
    th = np.asarray(theta, dtype=float)
    return np.stack(
        [0.5 + 0.8 * 0.1 * np.cos(th), 0.9 - 0.6 * 0.1 * np.cos(th), 0.4 + 0.1 * np.sin(th)],
        axis=-1,
    )


def trajectory_rho2(theta: np.ndarray, rho2: float = 1.0) -> np.ndarray:
    """Circle (3.49) around the point d in the plane rho2 = 1: rho1 = 0.6 + 0.1 cos theta,
    rho3 = 0.5 + 0.1 sin theta. ``(*theta, 3)``."""
    th = np.asarray(theta, dtype=float)
    return np.stack([0.6 + 0.1 * np.cos(th), np.full_like(th, rho2), 0.5 + 0.1 * np.sin(th)], axis=-1)


# ----------------------------------------------------------------------------- 3.6: rho3 fixed

#: the parameters g of the 2-DOF 3RPR of thesis 3.6.2 (rho3 kept constant), in its order
TAYLOR_G_NAMES = ("c2", "c3", "d3", "l1", "l3", "beta", "rho3")


def taylor_vectors(y: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The leg vectors AB (3.64) and CD (3.65) ``(..., 2)`` of the 2-DOF 3RPR of 3.6.2 for
    y = (theta3, phi) (polar angle of E about F, direction of EB reversed) and g =
    (c2, c3, d3, l1, l3, beta, rho3); complex-safe."""
    t3, phi = y[..., 0], y[..., 1]
    c2, c3, d3, l1, l3, beta, rho3 = (g[..., i] for i in range(7))
    ex, ey = c3 + rho3 * np.cos(t3), d3 + rho3 * np.sin(t3)
    ab = np.stack([ex - l3 * np.cos(phi), ey - l3 * np.sin(phi)], -1)
    cd = np.stack([ex - c2 + l1 * np.cos(phi + np.pi - beta), ey + l1 * np.sin(phi + np.pi - beta)], -1)
    return ab, cd


def taylor_jacobian(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """df/dy of (3.66)-(3.67), ``(..., 2, 2)``: rows (f1, f2), columns (theta3, phi)."""
    t3, phi = y[..., 0], y[..., 1]
    l1, l3, beta, rho3 = g[..., 3], g[..., 4], g[..., 5], g[..., 6]
    ab, cd = taylor_vectors(y, g)
    de = np.stack([-rho3 * np.sin(t3), rho3 * np.cos(t3)], -1)  # dE/dtheta3
    dab_phi = np.stack([l3 * np.sin(phi), -l3 * np.cos(phi)], -1)
    dcd_phi = np.stack([-l1 * np.sin(phi + np.pi - beta), l1 * np.cos(phi + np.pi - beta)], -1)
    row1 = np.stack([2 * np.sum(ab * de, -1), 2 * np.sum(ab * dab_phi, -1)], -1)
    row2 = np.stack([2 * np.sum(cd * de, -1), 2 * np.sum(cd * dcd_phi, -1)], -1)
    return np.stack([row1, row2], -2)


def taylor_inverse(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(rho1, rho2) = (|AB|, |CD|) of (3.66)-(3.67) for outputs ``y (..., 2)``."""
    ab, cd = taylor_vectors(np.asarray(y, float), np.asarray(g, float))
    return np.stack([np.linalg.norm(ab, axis=-1), np.linalg.norm(cd, axis=-1)], -1)


def taylor_parameters(g: Geometry, rho3: float) -> np.ndarray:
    """The 3.6.2 parameters (c2, c3, d3, l1, l3, beta, rho3) of design ``g`` (this module's
    frame: D = B + l2 e(phi), E = B + l3 e(phi + beta)): the 3.6.2 frame measures phi along
    BE, with ED = l1 e(phi + pi - beta36), so l1 = |l2 - l3 e^{i beta}| and beta36 = beta +
    pi - arg(l2 - l3 e^{i beta})."""
    c2, c3, d3, l2, l3, beta = g
    w = l2 - l3 * np.exp(1j * beta)
    return np.array([c2, c3, d3, abs(w), l3, beta + np.pi - np.angle(w), rho3])
