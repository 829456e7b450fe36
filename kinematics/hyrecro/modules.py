"""One 2RPR-PR module of a leg (thesis 5.1-5.2): forward and inverse kinematics, the
limit phi_max and the module workspace WS_pm."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics.hyrecro.common import (
    LIMIT_TOL,
    Geometry,
    _atan2,
    _sqrt,
)
from kinematics.rprpr import cubic_roots


@dataclass(frozen=True)
class ModuleForward:
    """H+ solution of a batch of symmetric modules: ``phi``, ``y`` ``(*batch,)`` (complex
    where no real H+ assembly exists) and ``real`` bool ``(*batch,)``."""

    phi: np.ndarray
    y: np.ndarray
    real: np.ndarray


def module_forward(b: float, p: float, lr: np.ndarray) -> ModuleForward:
    """Module FK, thesis eqs. (5.5)-(5.12); keeps the H+ solution (highest y, §3.3, §5.5.1).

    ``lr`` is ``(*batch, 2)`` = (l_ij, r_ij). Upsilon = y^2 solves the cubic (5.7) with
    coefficients (5.8)-(5.10) (roots by :func:`kinematics.rprpr.cubic_roots`, one Newton
    polish); the largest real non-negative root gives y = +sqrt(Upsilon), cos(phi) from (5.5)
    and sin(phi) from (5.11) (or (5.12) with the + sign when y = 0). Where no real
    non-negative root exists the root of largest real part is continued into the complex
    plane and ``real`` is False.
    """
    lr = np.asarray(lr, dtype=float)
    l, r = lr[..., 0], lr[..., 1]
    q = l**2 + r**2
    k2 = 2 * b**2 + 2 * p**2 - q  # (5.8)
    k1 = ((b + p) ** 2 - q / 2) * ((b - p) ** 2 - q / 2)  # (5.9)
    k0 = b**2 * (l + r) ** 2 * (l - r) ** 2 / 4  # (5.10)
    scale2 = max(b, p, 1.0) ** 2 + np.max(q, initial=0.0)
    U, has_real = _largest_root(k2, k1, k0, scale2)
    # One Newton step on the cubic (5.7) polishes the root to full precision.
    f = ((U + k2) * U + k1) * U + k0
    df = (3 * U + 2 * k2) * U + k1
    step = np.where(np.abs(df) > 1e-12 * scale2**2, f / np.where(df == 0, 1, df), 0)
    U = np.where(has_real, np.maximum((U - step).real, 0.0), U)
    U = U.real if np.all(has_real) else U.astype(complex)
    y = _sqrt(U)
    cos = (2 * U + 2 * b**2 + 2 * p**2 - q) / (4 * b * p)  # (5.5)
    y_small = np.abs(y) <= 1e-12 * max(b, p)
    sin_511 = (r**2 - l**2) / (4 * np.where(y_small, 1.0, y) * p)  # (5.11)
    sin_512 = _sqrt(np.clip(1 - cos**2, 0, None) if not np.iscomplexobj(cos) else 1 - cos**2)
    sin = np.where(y_small, sin_512, sin_511)  # (5.12)
    phi = _atan2(sin, cos)
    if np.iscomplexobj(phi):
        phi = np.where(has_real, phi.real, phi)
        y = np.where(has_real, np.real(y), y)
    return ModuleForward(phi=phi, y=y, real=has_real)


def _largest_root(
    k2: np.ndarray, k1: np.ndarray, k0: np.ndarray, scale2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Largest real non-negative root of U^3 + k2 U^2 + k1 U + k0 (5.7) and whether it exists.

    Three real roots (the usual case): the trigonometric form of the depressed cubic, exact
    and branch-free. Elsewhere (one real root, or a rounding-level discriminant) the
    companion-matrix roots of :func:`kinematics.rprpr.cubic_roots`; without a real
    non-negative root the root of largest real part is returned (complex), flag False.
    """
    a = k2 / 3
    pp = k1 - k2 * a  # depressed cubic t^3 + pp t + qq, U = t - k2 / 3
    qq = 2 * a**3 - a * k1 + k0
    disc = -(4 * pp**3 + 27 * qq**2)
    three = (disc > 1e-9 * scale2**3) & (pp < 0)
    m = 2 * np.sqrt(np.where(three, -pp / 3, 1.0))
    arg = np.clip(3 * qq / np.where(three, pp * m, 1.0), -1, 1)
    U = m * np.cos(np.arccos(arg) / 3) - a  # the largest of the three
    ok = three & (U >= -1e-9 * scale2)
    U = np.where(ok, np.maximum(U, 0.0), U)
    rest = ~three
    if not rest.any():
        return U, ok
    roots = cubic_roots(np.stack([np.ones_like(k2[rest]), k2[rest], k1[rest], k0[rest]], axis=-1))
    is_real = (np.abs(roots.imag) <= 1e-7 * scale2) & (roots.real >= -1e-9 * scale2)
    has = np.any(is_real, axis=-1)
    best = np.where(
        has, np.argmax(np.where(is_real, roots.real, -np.inf), axis=-1), np.argmax(roots.real, axis=-1)
    )
    Ur = np.take_along_axis(roots, best[..., None], axis=-1)[..., 0]
    Ur = np.where(has, np.maximum(Ur.real, 0.0) + 0j, Ur)
    # np.array (not astype/copy): a single configuration gives 0-d numpy scalars here
    out = np.array(U, dtype=complex if not np.all(has) else float)
    out[rest] = Ur if np.iscomplexobj(out) else Ur.real
    ok = np.array(ok, dtype=bool)
    ok[rest] = has
    return out, ok


def module_inverse(b: float, p: float, phi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Module IK, thesis eqs. (5.37)-(5.38): ``(*batch, 2)`` = (l_ij, r_ij) (complex-safe)."""
    c, s = np.cos(phi), np.sin(phi)
    l = _sqrt((p * c - b) ** 2 + (y - p * s) ** 2)  # (5.37)
    r = _sqrt((p * c - b) ** 2 + (y + p * s) ** 2)  # (5.38)
    return np.stack([l, r], axis=-1)


@lru_cache(maxsize=128)
def phi_limit(g: Geometry, n: int = 4097) -> float:
    """phi_max of the module workspace WS_pm (5.39); phi_min = -phi_max by symmetry.

    WS_pm is region R_1 (assembly mode H+) of fig. 5.10: with c = p cos(phi) - b and
    s_k = sqrt(rho_k^2 - c^2), both legs positive (y -+ p sin phi = +sqrt(l^2 - c^2)) gives
    y in [s_0 + p|sin phi|, s_1 - p|sin phi|], non-empty while
    s_1 - s_0 >= 2 p |sin phi|. phi_max is the first zero of that margin on (0, pi/2]
    (a fine grid, then bisection), capped at pi/2 where the diamond model stops. Cached per
    geometry (a pure function of the hashable tuple ``g``).
    """
    b, p, rho0, drho = g[0], g[1], g[2], g[3]
    rho1 = rho0 + drho

    def margin(phi: np.ndarray) -> np.ndarray:
        c2 = (p * np.cos(phi) - b) ** 2
        return np.sqrt(rho1**2 - c2) - np.sqrt(rho0**2 - c2) - 2 * p * np.abs(np.sin(phi))

    grid = np.linspace(0.0, np.pi / 2, n)
    m = margin(grid)
    neg = np.nonzero(m < 0)[0]
    if neg.size == 0:
        return float(np.pi / 2)
    lo, hi = grid[neg[0] - 1], grid[neg[0]]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if margin(np.array(mid)) >= 0:
            lo = mid
        else:
            hi = mid
    return float(lo)


def y_bounds(g: Geometry, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of y_ij in WS_pm (5.39) for each ``phi`` (see :func:`phi_limit`)."""
    b, p, rho0, drho = g[0], g[1], g[2], g[3]
    rho1 = rho0 + drho
    c2 = (p * np.cos(phi) - b) ** 2
    ps = p * np.abs(np.sin(phi))
    return np.sqrt(rho0**2 - c2) + ps, np.sqrt(rho1**2 - c2) - ps


def in_module_workspace(
    g: Geometry, phi: np.ndarray, y: np.ndarray, phi_max: float | None = None
) -> np.ndarray:
    """bool ``(*batch,)``: (phi, y) in WS_pm (5.39), up to ``LIMIT_TOL``."""
    phi_max = phi_limit(g) if phi_max is None else phi_max
    lo, hi = y_bounds(g, phi)
    tol = LIMIT_TOL * max(g[2], 1.0)
    return (np.abs(phi) <= phi_max + LIMIT_TOL) & (y >= lo - tol) & (y <= hi + tol)


def module_workspace_outline(g: Geometry, n: int = 181) -> np.ndarray:
    """Closed outline ``(2n, 2)`` of WS_pm in the (phi, y) plane (the diamond of fig. 5.10)."""
    phi_max = phi_limit(g)
    phi = np.linspace(-phi_max, phi_max, n)
    lo, hi = y_bounds(g, phi)
    return np.concatenate([np.stack([phi, lo], -1), np.stack([phi[::-1], hi[::-1]], -1)])
