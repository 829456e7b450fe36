"""The partially symmetric inverse kinematics, PSIK (thesis 5.4.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.hyrecro.chain import _transform
from kinematics.hyrecro.common import (
    LIMIT_TOL,
    Geometry,
)
from kinematics.hyrecro.modules import (
    in_module_workspace,
    module_forward,
    module_inverse,
    phi_limit,
)


@dataclass(frozen=True)
class PSIK:
    """PSIK solutions: ``joints`` ``(*batch, 10)`` ordered ``JOINTS``, ``phi1``, ``phi2``
    ``(*batch,)`` of the fixed leg j, ``real`` (|sin phi2| <= 1) and ``feasible`` (real and
    every length in [rho0, rho0 + drho] and both modules in WS_pm) bool ``(*batch,)``."""

    joints: np.ndarray
    phi1: np.ndarray
    phi2: np.ndarray
    real: np.ndarray
    feasible: np.ndarray


def psik(
    g: Geometry, fixed_foot: str, mu: np.ndarray, omega: np.ndarray, y1: np.ndarray, y2: np.ndarray
) -> PSIK:
    """Planar Symmetric IK, thesis eqs. (5.20)-(5.29), with decision variables (y_1j, y_2j).

    (5.25) gives phi_1j = phi_2j + omega - pi/2, so cos(phi_1j - phi_2j) = sin(omega) and
    (5.24) gives sin(phi_2j) = (2 mu sin(omega) - t) / (2 (y_1j + y_2j - h)) (the example's
    (5.36)); phi_2j = asin(.) in the H+ range (-pi/2, pi/2). Lengths of leg j from
    (5.26)-(5.29); leg k swaps them, l_ik = r_ij, r_ik = l_ij (5.21). The hip angles are
    theta_A = theta_B = 0 with foot A fixed and pi with foot B fixed, so that T_{k/j} is
    exactly (5.23) in both cases (:func:`psik_pose`).
    Where |sin phi_2j| > 1 there is no real solution: ``real`` is False and the arcsine is
    clipped so that the returned numbers stay finite (they are not a solution).
    """
    b, p, rho0, drho, t, h = g
    mu, omega, y1, y2 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (mu, omega, y1, y2)))
    den = 2 * (y1 + y2 - h)
    num = 2 * mu * np.sin(omega) - t
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = np.where(den != 0, num / np.where(den == 0, 1, den), np.inf)
    real = np.abs(s2) <= 1 + 1e-12
    phi2 = np.arcsin(np.clip(s2, -1, 1))
    phi1 = phi2 + omega - np.pi / 2  # (5.25)
    lr1 = module_inverse(b, p, phi1, y1)  # (5.26)-(5.27)
    lr2 = module_inverse(b, p, phi2, y2)  # (5.28)-(5.29)
    zero = np.zeros_like(phi1)
    leg_j = [lr1[..., 0], lr1[..., 1], lr2[..., 0], lr2[..., 1]]
    leg_k = [lr1[..., 1], lr1[..., 0], lr2[..., 1], lr2[..., 0]]  # (5.21)
    if fixed_foot == "A":
        cols = [*leg_j, *leg_k, zero, zero]
    elif fixed_foot == "B":
        # T_{H_A/H_B} is a translation by -t (5.19); turning both hip joints by pi gives
        # Ry(pi) Trans(-t) Ry(-pi) = Trans(+t), the form (5.20) assumes for any j.
        cols = [*leg_k, *leg_j, zero + np.pi, zero + np.pi]
    else:
        raise ValueError("fixed_foot must be 'A' or 'B'")
    q = np.stack(cols, axis=-1)
    lengths = q[..., :8]
    tol = LIMIT_TOL * max(rho0, 1.0)
    ok_len = np.all((lengths >= rho0 - tol) & (lengths <= rho0 + drho + tol), axis=-1)
    pm = phi_limit(g)
    ok_ws = in_module_workspace(g, phi1, y1, pm) & in_module_workspace(g, phi2, y2, pm)
    return PSIK(joints=q, phi1=phi1, phi2=phi2, real=real, feasible=real & ok_len & ok_ws)


def psik_pose(g: Geometry, mu: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """T_{k/j} of a PSIK posture, thesis eq. (5.23): ``(*batch, 4, 4)``."""
    mu, omega = np.broadcast_arrays(np.asarray(mu, dtype=float), np.asarray(omega, dtype=float))
    c, s = np.cos(2 * omega), np.sin(2 * omega)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([-c, -s, z, s, -c, z, z, z, o], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([mu * (1 - c), mu * s, z], axis=-1))


def psik_workspace(g: Geometry, samples: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Monte Carlo PSIK workspace (thesis 5.3.2, fig. 5.6): feasible (omega, mu) pairs.

    Samples the lengths of the fixed leg j uniformly in [rho0, rho0 + drho], solves its two
    modules (H+), keeps those in WS_pm and maps them to (omega, mu) by (5.24)-(5.25).
    Returns ``(points (k, 2), joints (k, 4))`` = ((omega, mu), (l1j, r1j, l2j, r2j)).
    """
    b, p, rho0, drho, t, h = g
    lr = rho0 + drho * rng.random((samples, 4))
    m1 = module_forward(b, p, lr[:, :2])
    m2 = module_forward(b, p, lr[:, 2:])
    pm = phi_limit(g)
    ok = m1.real & m2.real
    phi1, y1 = np.real(m1.phi), np.real(m1.y)
    phi2, y2 = np.real(m2.phi), np.real(m2.y)
    ok &= in_module_workspace(g, phi1, y1, pm) & in_module_workspace(g, phi2, y2, pm)
    cosd = np.cos(phi1 - phi2)
    ok &= np.abs(cosd) > 1e-9
    mu = (t - 2 * (h - y1 - y2) * np.sin(phi2)) / (2 * np.where(ok, cosd, 1.0))  # (5.24)
    omega = phi1 - phi2 + np.pi / 2  # (5.25)
    return np.stack([omega[ok], mu[ok]], axis=-1), lr[ok]
