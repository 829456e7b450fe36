"""The general inverse kinematics (thesis 5.4.2-5.4.3): the intermediate coordinates
from T_B_A, then the joints."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.hyrecro.common import (
    CASE2_TOL,
    LIMIT_TOL,
    REAL_TOL,
    Geometry,
    _atan2,
    _sqrt,
    wrap,
)
from kinematics.hyrecro.modules import (
    in_module_workspace,
    module_inverse,
    phi_limit,
    y_bounds,
)


def is_case2(T: np.ndarray) -> np.ndarray:
    """bool ``(*batch,)``: R31 = R32 = 0, i.e. R33^2 = 1 (thesis 5.4.3.2)."""
    return np.hypot(T[..., 2, 0], T[..., 2, 1]) <= CASE2_TOL


def phi_difference_B(T: np.ndarray, sigma1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s_B, c_B) = sin, cos of phi_1B - phi_2B in Case 1, thesis eqs. (5.55)-(5.56)."""
    R31, R32 = T[..., 2, 0], T[..., 2, 1]
    n = np.hypot(R31, R32)
    n = np.where(n > 0, n, 1.0)
    return sigma1 * R32 / n, -sigma1 * R31 / n


@dataclass(frozen=True)
class Intermediate:
    """Intermediate joint coordinates (thesis 5.4.2) solved from the decision variables:
    ``phi1A, phi2A, yA, phi1B, phi2B, yB, thetaA, thetaB`` ``(*batch,)`` (complex where
    sin(theta_A) falls outside [-1, 1], eq. 5.59) and ``real`` bool ``(*batch,)``."""

    phi1A: np.ndarray
    phi2A: np.ndarray
    yA: np.ndarray
    phi1B: np.ndarray
    phi2B: np.ndarray
    yB: np.ndarray
    thetaA: np.ndarray
    thetaB: np.ndarray
    real: np.ndarray


def _hip_and_leg_A(
    g: Geometry,
    T: np.ndarray,
    s1: np.ndarray,
    c1: np.ndarray,
    yB: np.ndarray,
    sB: np.ndarray,
    cB: np.ndarray,
    sigma2: np.ndarray,
    complex_continuation: bool,
) -> dict[str, np.ndarray]:
    """The closed-form core of the general IK in sine/cosine form (no angles), shared by
    :func:`solve_intermediate` and :func:`feasible_region`.

    Inputs: sin, cos of phi_1B, y_B, s_B, c_B (5.55)-(5.56) and sigma2. Returns s_A, c_A
    (5.50)-(5.51), sin/cos theta_A (5.59)-(5.60), sin/cos theta_B (5.61)-(5.62), Omega_x,
    Omega_y (5.66)-(5.67) and ``real`` (|sin theta_A| <= 1). Without
    ``complex_continuation`` the entries where ``real`` is False are NaN.
    """
    t = g[4]
    R11, R12, R21, R22 = T[..., 0, 0], T[..., 0, 1], T[..., 1, 0], T[..., 1, 1]
    R31, R32, R33 = T[..., 2, 0], T[..., 2, 1], T[..., 2, 2]
    px, py, pz = T[..., 0, 3], T[..., 1, 3], T[..., 2, 3]
    sA = sB * R11 + cB * R12  # (5.50)
    cA = sB * R21 + cB * R22  # (5.51)
    ys, yc = yB * s1, yB * c1
    stA = -(R31 * ys + R32 * yc + pz) / t  # (5.59)
    real = np.abs(stA) <= 1 + 1e-12
    rad = 1 - stA * stA
    if complex_continuation and not np.all(real):
        ctA = sigma2 * np.sqrt(rad.astype(complex))  # (5.60)
    else:
        with np.errstate(invalid="ignore"):
            ctA = sigma2 * np.sqrt(np.where(real, np.maximum(rad, 0.0), np.nan))
    k = cB * R31 - sB * R32
    stB = R33 * stA + ctA * k  # (5.61)
    ctB = R33 * ctA - stA * k  # (5.62)
    tc = t * ctA
    Ox = R11 * ys + R12 * yc + px - tc * cA  # (5.66)
    Oy = R21 * ys + R22 * yc + py + tc * sA  # (5.67)
    return dict(sA=sA, cA=cA, stA=stA, ctA=ctA, stB=stB, ctB=ctB, Ox=Ox, Oy=Oy, real=real)


def solve_intermediate(
    g: Geometry,
    T: np.ndarray,
    phi1B: np.ndarray,
    yB: np.ndarray,
    sigma1: np.ndarray,
    sigma2: np.ndarray,
    phi2B: np.ndarray | None = None,
) -> Intermediate:
    """General IK up to y_1A, y_1B, thesis eqs. (5.41)-(5.72), batched over ``T``
    ``(*batch, 4, 4)`` and the decision variables ``(*batch,)``.

    Case 1 (R31, R32) != (0, 0): s_B, c_B from (5.55)-(5.56) (branch sigma1),
    phi_2B = phi_1B - atan2(s_B, c_B) (5.57). Case 2 (R33^2 = 1): ``phi2B`` is a decision
    variable and sigma1 is unused (5.72). Then s_A, c_A (5.50)-(5.51); sin(theta_A) (5.59),
    cos(theta_A) = sigma2 sqrt(1 - sin^2) (5.60); theta_B from (5.61)-(5.62), (5.63);
    Omega_x, Omega_y (5.66)-(5.67); y_A = +sqrt(Omega_x^2 + Omega_y^2) (5.68, the positive
    root, §5.4.3.1); phi_1A = atan2(Omega_x, Omega_y) (5.70); phi_2A from (5.58).
    Where |sin theta_A| > 1 the square root of (5.60) is continued into the complex plane
    and ``real`` is False.
    """
    case2 = is_case2(T)
    sB1, cB1 = phi_difference_B(T, sigma1)
    phi2B_dec = np.zeros_like(phi1B) if phi2B is None else phi2B
    sB = np.where(case2, np.sin(phi1B - phi2B_dec), sB1)
    cB = np.where(case2, np.cos(phi1B - phi2B_dec), cB1)
    phi2B_out = np.where(case2, phi2B_dec, wrap(phi1B - np.arctan2(sB, cB)))  # (5.57)
    c = _hip_and_leg_A(g, T, np.sin(phi1B), np.cos(phi1B), yB, sB, cB, sigma2, True)
    thetaA, thetaB = _atan2(c["stA"], c["ctA"]), _atan2(c["stB"], c["ctB"])  # (5.63)
    Ox, Oy = c["Ox"], c["Oy"]
    yA = _sqrt(Ox * Ox + Oy * Oy)  # (5.68), positive root
    phi1A = _atan2(Ox, Oy)  # (5.70)
    phi2A = wrap(phi1A - np.arctan2(c["sA"], c["cA"]))  # (5.58)
    real = c["real"]
    return Intermediate(
        phi1A=phi1A,
        phi2A=phi2A,
        yA=yA,
        phi1B=np.broadcast_to(phi1B, real.shape),
        phi2B=phi2B_out,
        yB=np.broadcast_to(yB, real.shape),
        thetaA=thetaA,
        thetaB=thetaB,
        real=real,
    )


def y1_range(
    g: Geometry, phi1: np.ndarray, phi2: np.ndarray, yj: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Valid y_1j: the intersection I_1 ∩ I_2 of thesis eqs. (5.73)-(5.77).

    I_1 = [y_1(phi_1), y_1^(phi_1)] (5.39), I_2 = [y_j + h - y_2^(phi_2),
    y_j + h - y_2(phi_2)] (5.75). Returns (lo, hi); empty where lo > hi (5.76).
    """
    h = g[5]
    lo1, hi1 = y_bounds(g, phi1)
    lo2, hi2 = y_bounds(g, phi2)
    return np.maximum(lo1, yj + h - hi2), np.minimum(hi1, yj + h - lo2)


def joints_from_intermediate(g: Geometry, inter: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Actuated joints ``(*batch, 10)`` from intermediate coordinates ``(*batch, 10)``
    (``INTERMEDIATE`` order) and ``theta`` ``(*batch, 2)``, by (5.37)-(5.38) per module."""
    b, p = g[0], g[1]
    cols = []
    for k in range(4):
        lr = module_inverse(b, p, inter[..., 2 * k], inter[..., 2 * k + 1])
        cols += [lr[..., 0], lr[..., 1]]
    return np.stack([*cols, theta[..., 0], theta[..., 1]], axis=-1)


@dataclass(frozen=True)
class Inverse:
    """A general IK solution of a batch: ``joints`` and ``intermediate`` ``(*batch, 10)``
    (complex where not ``real``), ``theta`` ``(*batch, 2)``, ``range_y1A`` and ``range_y1B``
    ``(*batch, 2)`` (lo, hi; empty when lo > hi), ``real``, ``within_limits`` (lengths in
    [rho0, rho0 + drho]) and ``in_workspace`` (all four modules in WS_pm, y_A > 0) bool
    ``(*batch,)``."""

    joints: np.ndarray
    intermediate: np.ndarray
    range_y1A: np.ndarray
    range_y1B: np.ndarray
    real: np.ndarray
    within_limits: np.ndarray
    in_workspace: np.ndarray


def inverse(
    g: Geometry,
    T: np.ndarray,
    phi1B: np.ndarray,
    yB: np.ndarray,
    y1A: np.ndarray,
    y1B: np.ndarray,
    sigma1: np.ndarray,
    sigma2: np.ndarray,
    phi2B: np.ndarray | None = None,
) -> Inverse:
    """General IK, thesis 5.4.3: :func:`solve_intermediate`, then y_2j = y_j + h - y_1j
    (5.73) and the lengths by (5.37)-(5.38); y_1j ranges by (5.73)-(5.77)."""
    b, p, rho0, drho, t, h = g
    it = solve_intermediate(g, T, phi1B, yB, sigma1, sigma2, phi2B)
    y1A = np.broadcast_to(y1A, it.real.shape)
    y1B = np.broadcast_to(y1B, it.real.shape)
    y2A, y2B = it.yA + h - y1A, it.yB + h - y1B
    inter = np.stack(
        np.broadcast_arrays(it.phi1A, y1A, it.phi2A, y2A, it.phi1B, y1B, it.phi2B, y2B, it.yA, it.yB),
        axis=-1,
    )
    theta = np.stack([it.thetaA, it.thetaB], axis=-1)
    q = joints_from_intermediate(g, inter, theta)
    real = it.real.copy()
    if np.iscomplexobj(q):
        real &= np.all(np.abs(q.imag) <= REAL_TOL * max(rho0, 1.0), axis=-1)
        q = np.where(real[..., None], q.real + 0j, q)
        inter = np.where(real[..., None], inter.real + 0j, inter)
    qr, ir = np.real(q), np.real(inter)
    tol = LIMIT_TOL * max(rho0, 1.0)
    within = real & np.all((qr[..., :8] >= rho0 - tol) & (qr[..., :8] <= rho0 + drho + tol), axis=-1)
    pm = phi_limit(g)
    in_ws = real & (ir[..., 8] > 0)
    for k in range(4):
        in_ws &= in_module_workspace(g, ir[..., 2 * k], ir[..., 2 * k + 1], pm)
    rA = np.stack(y1_range(g, ir[..., 0], ir[..., 2], ir[..., 8]), axis=-1)
    rB = np.stack(y1_range(g, ir[..., 4], ir[..., 6], ir[..., 9]), axis=-1)
    return Inverse(
        joints=q,
        intermediate=inter,
        range_y1A=rA,
        range_y1B=rB,
        real=real,
        within_limits=within,
        in_workspace=in_ws,
    )
