"""The 2UPS-U parallel mechanism of PaRoLa (thesis 3.6.4, fig. 3.35; 4.3.1, fig. 4.3d;
4.4.3.2, fig. 4.9).

Frames and units: the passive universal joint is at the origin of the fixed frame; the
mobile body turns by R(alpha, beta) = Ry(beta) Rz(alpha): beta about the fixed Y axis, then
alpha about the mobile body's own z axis (rad). Leg i joins the fixed universal joint A_i
(fixed frame) to the spherical joint B_i (mobile frame); its length is
d_i = |R B_i - A_i|. Lengths in the units of the geometry.

With beta = -pi/2 (or pi/2) the mobile z axis lies along -X (+X), and alpha turns the body
about the fixed X axis: when A1 and A2 both lie on the X axis, the leg lengths do not
depend on alpha there, which is the finite self-motion of 4.4.3.2 (the exception of 3.6.4).

Geometry is the pair ``g = (A (2, 3), B (2, 3))`` of arrays, validated by the caller
(``robots.upsu``).

FK: each constraint e_i = A_i . R B_i = k_i, k_i = (|A_i|^2 + |B_i|^2 - d_i^2) / 2, is linear
in (cos beta, sin beta): cos beta U_i(alpha) + sin beta V_i(alpha) = W_i(alpha). Cramer's rule
and cos^2 + sin^2 = 1 give F(alpha) = (W1 V2 - W2 V1)^2 + (U1 W2 - U2 W1)^2 - (U1 V2 - U2 V1)^2
= 0, a trigonometric polynomial of degree 4, i.e. a polynomial of degree 8 in e^{i alpha}:
eight solutions, complex ones included. Its coefficients are read exactly from 16 samples
(an FFT), and each solution is polished by two complex Newton steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Geometry = tuple[np.ndarray, np.ndarray]

#: Imaginary parts below this count as real.
REAL_TOL = 1e-8
#: Relative tolerance under which two FK solutions count as the same (multiplicity).
SOLUTION_MERGE_TOL = 1e-6
#: F(alpha) with all coefficients below this (relative) vanishes identically: self-motion.
DEGENERATE_TOL = 1e-10


@dataclass(frozen=True)
class UPSUForward:
    """All eight FK solutions of a batch, real ones first (the most upright leading):
    ``pose`` complex ``(*batch, 8, 2)`` = (alpha, beta); ``real``, ``multiplicity``
    ``(*batch, 8)``; ``degenerate`` ``(*batch,)`` where F vanishes identically (a
    positive-dimensional solution set, 4.4.3.2)."""

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    degenerate: np.ndarray


def rotation(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """R = Ry(beta) Rz(alpha), ``(*batch, 3, 3)``, complex-safe."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z, o = np.zeros_like(ca), np.ones_like(ca)
    ry = np.stack([np.stack([cb, z, sb], -1), np.stack([z, o, z], -1), np.stack([-sb, z, cb], -1)], -2)
    rz = np.stack([np.stack([ca, -sa, z], -1), np.stack([sa, ca, z], -1), np.stack([z, z, o], -1)], -2)
    return ry @ rz


def _uvw(g: Geometry, alpha: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """U_i, V_i, W_i of the module docstring, each ``(*batch, 2)`` for ``alpha (*batch,)``
    and ``k (*batch, 2)``."""
    A, B = g
    ca, sa = np.cos(alpha)[..., None], np.sin(alpha)[..., None]
    ax, ay, az = A[:, 0], A[:, 1], A[:, 2]
    bx, by, bz = B[:, 0], B[:, 1], B[:, 2]
    px = bx * ca - by * sa  # (Rz(alpha) B)_x
    py = bx * sa + by * ca  # (Rz(alpha) B)_y
    U = ax * px + az * bz
    V = -az * px + ax * bz
    W = k - ay * py
    return U, V, W


def elimination(g: Geometry, alpha: np.ndarray, k: np.ndarray) -> np.ndarray:
    """F(alpha) of the module docstring for ``alpha (*batch, m)``, ``k (*batch, 2)``."""
    U, V, W = _uvw(g, alpha, k[..., None, :])
    c = W[..., 0] * V[..., 1] - W[..., 1] * V[..., 0]
    s = U[..., 0] * W[..., 1] - U[..., 1] * W[..., 0]
    d = U[..., 0] * V[..., 1] - U[..., 1] * V[..., 0]
    return c**2 + s**2 - d**2


def k_values(g: Geometry, d: np.ndarray) -> np.ndarray:
    """k_i = (|A_i|^2 + |B_i|^2 - d_i^2) / 2 for leg lengths ``d (*batch, 2)``."""
    A, B = g
    return 0.5 * (np.sum(A**2, -1) + np.sum(B**2, -1) - np.asarray(d, dtype=float) ** 2)


def constraint_residuals(g: Geometry, d: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """|R B_i - A_i|^2 - d_i^2 (complex-safe), ``(*batch, 2)`` for ``pose (*batch, 2)``."""
    A, B = g
    R = rotation(pose[..., 0], pose[..., 1])
    u = np.einsum("...jk,ik->...ij", R, B) - A
    return np.sum(u**2, -1) - np.asarray(d) ** 2


def inverse(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """IK: d_i = |R B_i - A_i| ``(*batch, 2)`` (one working mode: positive lengths)."""
    A, B = g
    x = np.asarray(pose, dtype=float)
    R = rotation(x[..., 0], x[..., 1])
    return np.linalg.norm(np.einsum("...jk,ik->...ij", R, B) - A, axis=-1)


def _jac(g: Geometry, pose: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals e_i - k_i ``(..., 2)`` and their derivatives d/d(alpha, beta) ``(..., 2, 2)``
    (complex-safe, for Newton): with p = Rz(alpha) B_i, e_i = cos(beta) (ax px + az bz) +
    sin(beta) (ax bz - az px) + ay py."""
    A, B = g
    al, be = pose[..., 0, None], pose[..., 1, None]
    ca, sa, cb, sb = np.cos(al), np.sin(al), np.cos(be), np.sin(be)
    ax, ay, az = A[:, 0], A[:, 1], A[:, 2]
    bx, by, bz = B[:, 0], B[:, 1], B[:, 2]
    px, py = bx * ca - by * sa, bx * sa + by * ca
    u, v = ax * px + az * bz, ax * bz - az * px
    e = cb * u + sb * v + ay * py
    e_alpha = -py * (cb * ax - sb * az) + ay * px
    e_beta = -sb * u + cb * v
    return e - k, np.stack([e_alpha, e_beta], axis=-1)


def forward(g: Geometry, d: np.ndarray) -> UPSUForward:
    """FK: all eight (alpha, beta) for leg lengths ``d (*batch, 2)`` (module docstring)."""
    A, B = g
    d = np.asarray(d, dtype=float)
    batch = d.shape[:-1]
    k = k_values(g, d)
    m = 16
    t = 2 * np.pi * np.arange(m) / m
    samples = elimination(g, np.broadcast_to(t, (*batch, m)), k)
    c = np.fft.fft(samples, axis=-1) / m  # c[j]: coefficient of e^{i j alpha}, j mod 16
    coeffs = np.stack([c[..., j % m] for j in range(4, -5, -1)], axis=-1)  # z^8 .. z^0
    scale = np.max(np.abs(coeffs), axis=-1)
    ab = float(np.max(np.linalg.norm(A, axis=-1)) * np.max(np.linalg.norm(B, axis=-1)))
    ref = ((np.max(np.abs(k), axis=-1) + ab) * ab) ** 2  # the size of the terms of F
    degenerate = scale <= DEGENERATE_TOL * ref
    lead = coeffs[..., 0]
    safe = np.where(np.abs(lead) > 1e-14 * np.maximum(scale, 1e-300), lead, 1e-14 * np.maximum(scale, 1e-300))
    comp = np.zeros((*batch, 8, 8), dtype=complex)
    comp[..., 0, :] = -coeffs[..., 1:] / safe[..., None]
    idx = np.arange(7)
    comp[..., idx + 1, idx] = 1.0
    comp = np.where(degenerate[..., None, None], np.eye(8), comp)
    z = np.linalg.eigvals(comp)
    z = np.where(np.abs(z) < 1e-300, 1e-300, z)  # a root at 0 (a vanishing z^0 term): far off
    alpha = -1j * np.log(z)
    U, V, W = _uvw(g, alpha, k[..., None, :])
    det = U[..., 0] * V[..., 1] - U[..., 1] * V[..., 0]
    det = np.where(np.abs(det) > 1e-300, det, 1e-300)
    cb = (W[..., 0] * V[..., 1] - W[..., 1] * V[..., 0]) / det
    sb = (U[..., 0] * W[..., 1] - U[..., 1] * W[..., 0]) / det
    eb = cb + 1j * sb
    beta = -1j * np.log(np.where(np.abs(eb) < 1e-300, 1e-300, eb))
    pose = np.stack([alpha, beta], axis=-1)
    for _ in range(2):
        with np.errstate(all="ignore"):  # far complex roots (|Im| ~ 700) overflow cosh: kept
            r, J = _jac(g, pose, k[..., None, :])
            detj = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
            ok = np.isfinite(detj) & (np.abs(detj) > 1e-12 * ab**2)
            detj = np.where(ok, detj, 1.0)
            da = (J[..., 1, 1] * r[..., 0] - J[..., 0, 1] * r[..., 1]) / detj
            db = (-J[..., 1, 0] * r[..., 0] + J[..., 0, 0] * r[..., 1]) / detj
            step = np.stack([da, db], -1)
            good = ok[..., None] & np.isfinite(step) & (np.abs(step) < 0.1)
        pose = np.where(good, pose - np.where(good, step, 0.0), pose)
    real = np.all(np.abs(pose.imag) <= REAL_TOL, axis=-1) & ~degenerate[..., None]
    pose = np.where(real[..., None], pose.real + 0j, pose)
    pose = np.where(real[..., None], np.angle(np.exp(1j * pose)) + 0j, pose)
    # real solutions first, the most upright (largest cos beta: mobile z axis up) leading
    key = np.where(real, -np.cos(pose[..., 1].real), 2.0 + np.abs(pose.imag).sum(axis=-1))
    order = np.argsort(key, axis=-1, kind="stable")
    pose = np.take_along_axis(pose, order[..., None], axis=-2)
    real = np.take_along_axis(real, order, axis=-1)
    return UPSUForward(pose=pose, real=real, multiplicity=_multiplicity(pose), degenerate=degenerate)


def _multiplicity(pose: np.ndarray) -> np.ndarray:
    f = np.concatenate([np.cos(pose.real), np.sin(pose.real), pose.imag], axis=-1)
    diff = f[..., :, None, :] - f[..., None, :, :]
    close = np.sum(np.abs(diff) ** 2, axis=-1) <= SOLUTION_MERGE_TOL**2
    return close.sum(axis=-1)


def singularity_function(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """S(alpha, beta) = det d(e_1, e_2)/d(alpha, beta) (eq. 3.57 with f_i = |R B_i - A_i|^2
    - d_i^2 = -2 e_i + const, up to the factor 4), ``(*batch,)``; zero at parallel
    singularities."""
    _, J = _jac(g, np.asarray(pose, dtype=complex), np.zeros(2))
    return J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]


def constraint_values(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """e_i = A_i . R B_i ``(*batch, 2)`` (the real-plane curves are e_i = k_i(d_i))."""
    r, _ = _jac(g, np.asarray(pose, dtype=complex), np.zeros(2))
    return np.real(r)


def scale_of(g: Geometry) -> float:
    A, B = g
    return float(max(np.abs(A).max(), np.abs(B).max(), 1e-12))


#: the parameters g of the Taylor analysis (3.6.1): A1, A2, B1, B2 coordinates in order
TAYLOR_G_NAMES = ("a1x", "a1y", "a1z", "a2x", "a2y", "a2z", "b1x", "b1y", "b1z", "b2x", "b2y", "b2z")


def taylor_jacobian(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """df/dy ``(..., 2, 2)`` of f_i = |R B_i - A_i|^2 - d_i^2 = const - 2 e_i for y = (alpha,
    beta) and g = (A1, A2, B1, B2) flattened ``(..., 12)``; complex-safe. With p = Rz(alpha)
    B_i: e_i = cos(beta) (ax px + az bz) + sin(beta) (ax bz - az px) + ay py."""
    al, be = y[..., 0], y[..., 1]
    ca, sa, cb, sb = np.cos(al), np.sin(al), np.cos(be), np.sin(be)
    rows = []
    for i in range(2):
        ax, ay, az = g[..., 3 * i], g[..., 3 * i + 1], g[..., 3 * i + 2]
        bx, by, bz = g[..., 6 + 3 * i], g[..., 7 + 3 * i], g[..., 8 + 3 * i]
        px, py = bx * ca - by * sa, bx * sa + by * ca
        e_alpha = -py * (cb * ax - sb * az) + ay * px
        e_beta = -sb * (ax * px + az * bz) + cb * (ax * bz - az * px)
        rows.append(np.stack([-2 * e_alpha, -2 * e_beta], -1))
    return np.stack(rows, -2)


def taylor_inverse(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(d1, d2) for outputs ``y (..., 2)`` and parameters ``g (..., 12)``."""
    y, g = np.asarray(y, dtype=float), np.asarray(g, dtype=float)
    R = rotation(y[..., 0], y[..., 1])
    a = g[..., :6].reshape(*g.shape[:-1], 2, 3)
    b = g[..., 6:12].reshape(*g.shape[:-1], 2, 3)
    u = np.einsum("...jk,...ik->...ij", R, b) - a
    return np.linalg.norm(u, axis=-1)
