"""HyReCRo biped climbing robot (thesis ch. 5): module FK, chain FK, PSIK, general IK and the
feasible regions R_f of Algorithm 1.

Frames and units (thesis figs. 5.1-5.3): every frame of leg j in {A, B} lies in the plane
Pi_j of the leg. Foot frame j: origin on the foot platform, +Y_j along the leg, +Z_j normal
to Pi_j. F_j is fixed to the core link, G_j to the platform of module 2, H_j to the hip
(a rotation theta_j about Y of G_j, eq. 5.16); H_B is at (t, 0, 0) in H_A (eq. 5.19).
``T_B_A`` is the 4x4 transform of foot B in the frame of foot A (eq. 5.41). Lengths are in
the units of the geometry (cm for the thesis designs), angles in radians.

The geometry is passed as the 6-tuple ``g = (b, p, rho0, drho, t, h)`` (thesis 5.1); the
caller (``robots.hyrecro``) validates it. Each leg has two symmetric 2RPR-PR modules
(a1 = -a2 = b, b1 = b2 = p): module i of leg j has actuator lengths (l_ij, r_ij) in
[rho0, rho0 + drho] and pose (phi_ij, y_ij) (eqs. 5.1-5.2).

Joint vectors are ordered ``JOINTS``; the intermediate coordinates (thesis 5.4.2) are
ordered ``INTERMEDIATE``. Everything is batch-first and never mutates its inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics.rprpr import cubic_roots

Geometry = tuple[float, float, float, float, float, float]

JOINTS = ("l1A", "r1A", "l2A", "r2A", "l1B", "r1B", "l2B", "r2B", "thetaA", "thetaB")
INTERMEDIATE = ("phi1A", "y1A", "phi2A", "y2A", "phi1B", "y1B", "phi2B", "y2B", "yA", "yB")

#: Imaginary parts below this (relative to the length scale) count as real.
REAL_TOL = 1e-9
#: (R31, R32) with a norm below this is Case 2 of the IK (R33^2 = 1, thesis 5.4.3.2): feet
#: parallel to 1e-6 rad (poses typed with a few decimals stay in Case 2).
CASE2_TOL = 1e-6
#: Slack on the joint limits and the WS_pm bounds (absorbs rounding at the boundary).
LIMIT_TOL = 1e-9


def _is_complex(*xs: np.ndarray) -> bool:
    return any(np.iscomplexobj(x) for x in xs)


def _atan2(s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """atan2(s, c); for complex input the analytic continuation -i log((c + i s) / |.|)."""
    if _is_complex(s, c):
        s = np.asarray(s, dtype=complex)
        c = np.asarray(c, dtype=complex)
        return -1j * np.log((c + 1j * s) / np.sqrt(c * c + s * s))
    return np.arctan2(s, c)


def _sqrt(x: np.ndarray) -> np.ndarray:
    return np.sqrt(x.astype(complex)) if np.iscomplexobj(x) else np.sqrt(x)


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi] (real part only for complex input)."""
    if np.iscomplexobj(a):
        return wrap(a.real) + 1j * a.imag
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


# ----------------------------------------------------------------------------- modules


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


# ----------------------------------------------------------------------------- chain


def _transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros((*R.shape[:-2], 4, 4), dtype=np.result_type(R, t))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms ``(*batch, 4, 4)``: [R^T, -R^T t]."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return _transform(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def T_F_foot(phi1: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """T_{F_j/j}, thesis eq. (5.14): the core link in the foot frame."""
    c, s = np.cos(phi1), np.sin(phi1)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, s, z, -s, c, z, z, z, o], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([y1 * s, y1 * c, z], axis=-1))


def T_G_F(phi2: np.ndarray, y2: np.ndarray, h: float) -> np.ndarray:
    """T_{G_j/F_j}, thesis eq. (5.15): the platform of module 2 in the core-link frame."""
    c, s = np.cos(phi2), np.sin(phi2)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([z, y2 - h, z], axis=-1))


def T_H_G(theta: np.ndarray) -> np.ndarray:
    """T_{H_j/G_j}, thesis eq. (5.16): the hip rotation theta_j about Y."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([z, z, z], axis=-1))


def T_H_foot(phi1: np.ndarray, phi2: np.ndarray, yj: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """T_{H_j/j} in closed form, thesis eq. (5.43) (= (5.14)(5.15)(5.16), eq. 5.17)."""
    ct, st = np.cos(theta), np.sin(theta)
    cj, sj = np.cos(phi1 - phi2), np.sin(phi1 - phi2)
    z = np.zeros_like(cj + ct)
    R = np.stack([ct * cj, sj + z, st * cj, -ct * sj, cj + z, -st * sj, -st, z, ct], axis=-1).reshape(
        *z.shape, 3, 3
    )
    return _transform(R, np.stack([yj * np.sin(phi1) + z, yj * np.cos(phi1) + z, z], axis=-1))


def T_HB_HA(t: float, batch: tuple[int, ...] = ()) -> np.ndarray:
    """T_{H_B/H_A}, thesis eq. (5.19): a translation (t, 0, 0)."""
    T = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
    T[..., 0, 3] = t
    return T


@dataclass(frozen=True)
class Forward:
    """Chain FK of a batch: ``T_B_A`` ``(*batch, 4, 4)`` (complex where a module has no real
    H+ solution), ``intermediate`` ``(*batch, 10)`` ordered ``INTERMEDIATE`` and ``real``
    bool ``(*batch,)``."""

    T_B_A: np.ndarray
    intermediate: np.ndarray
    real: np.ndarray


def forward(g: Geometry, q: np.ndarray) -> Forward:
    """FK of the complete robot, thesis eqs. (5.13)-(5.19), for joints ``(*batch, 10)``.

    Each module by :func:`module_forward` (H+), y_j = y_1j + y_2j - h (5.40), T_{H_j/j}
    (5.43) and T_{B/A} = T_{H_A/A} T_{H_B/H_A} (T_{H_B/B})^-1 (5.18).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim > 1 and q[..., 0].size > 2 * RF_CHUNK:
        # big batches in cache-sized blocks (temporaries below malloc's mmap threshold)
        flat = q.reshape(-1, 10)
        parts = [_forward(g, flat[i : i + RF_CHUNK]) for i in range(0, len(flat), RF_CHUNK)]
        T = np.concatenate([f.T_B_A for f in parts])
        inter = np.concatenate([f.intermediate for f in parts])
        real = np.concatenate([f.real for f in parts])
        return Forward(
            T_B_A=T.reshape(*q.shape[:-1], 4, 4),
            intermediate=inter.reshape(*q.shape[:-1], 10),
            real=real.reshape(q.shape[:-1]),
        )
    return _forward(g, q)


def _forward(g: Geometry, q: np.ndarray) -> Forward:
    b, p, _, _, t, h = g
    mods = [module_forward(b, p, q[..., [2 * k, 2 * k + 1]]) for k in range(4)]
    (p1A, y1A), (p2A, y2A), (p1B, y1B), (p2B, y2B) = ((m.phi, m.y) for m in mods)
    real = mods[0].real & mods[1].real & mods[2].real & mods[3].real
    yA, yB = y1A + y2A - h, y1B + y2B - h
    TA = T_H_foot(p1A, p2A, yA, q[..., 8])
    TB = T_H_foot(p1B, p2B, yB, q[..., 9])
    T = TA @ T_HB_HA(t, q.shape[:-1]) @ invert_transform(TB)
    inter = np.stack(np.broadcast_arrays(p1A, y1A, p2A, y2A, p1B, y1B, p2B, y2B, yA, yB), -1)
    if np.all(real):
        T, inter = T.real, inter.real
    return Forward(T_B_A=T, intermediate=inter, real=real)


def leg_frames(g: Geometry, inter: np.ndarray, q_theta: np.ndarray) -> dict[str, np.ndarray]:
    """Frames of both legs for one or many real postures, all in the frame of foot A.

    ``inter`` ``(*batch, 10)`` ordered ``INTERMEDIATE``, ``q_theta`` ``(*batch, 2)`` =
    (thetaA, thetaB). Returns ``{"A", "F_A", "G_A", "H_A", "B", "F_B", "G_B", "H_B"}``
    -> ``(*batch, 4, 4)``, built from (5.14)-(5.19).
    """
    _, _, _, _, t, h = g
    v = [inter[..., k] for k in range(10)]
    p1A, y1A, p2A, y2A, p1B, y1B, p2B, y2B = v[:8]
    out: dict[str, np.ndarray] = {}
    A = np.broadcast_to(np.eye(4), (*inter.shape[:-1], 4, 4)).copy()
    FA = T_F_foot(p1A, y1A)
    GA = FA @ T_G_F(p2A, y2A, h)
    HA = GA @ T_H_G(q_theta[..., 0])
    HB = HA @ T_HB_HA(t, inter.shape[:-1])
    # Leg B seen from its own foot, then carried into frame A through the hip.
    FB_B = T_F_foot(p1B, y1B)
    GB_B = FB_B @ T_G_F(p2B, y2B, h)
    HB_B = GB_B @ T_H_G(q_theta[..., 1])
    B = HB @ invert_transform(HB_B)
    out.update(A=A, F_A=FA, G_A=GA, H_A=HA, H_B=HB, B=B, F_B=B @ FB_B, G_B=B @ GB_B)
    return out


# ----------------------------------------------------------------------------- PSIK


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
    g: Geometry,
    fixed_foot: str,
    mu: np.ndarray | float,
    omega: np.ndarray | float,
    y1: np.ndarray | float,
    y2: np.ndarray | float,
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


def psik_pose(g: Geometry, mu: np.ndarray | float, omega: np.ndarray | float) -> np.ndarray:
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


# ----------------------------------------------------------------------------- general IK


def is_case2(T: np.ndarray) -> np.ndarray:
    """bool ``(*batch,)``: R31 = R32 = 0, i.e. R33^2 = 1 (thesis 5.4.3.2)."""
    return np.hypot(T[..., 2, 0], T[..., 2, 1]) <= CASE2_TOL


def phi_difference_B(T: np.ndarray, sigma1: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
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
    sB: np.ndarray | float,
    cB: np.ndarray | float,
    sigma2: np.ndarray | float,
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
    sigma1: np.ndarray | float,
    sigma2: np.ndarray | float,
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
    y1A: np.ndarray | float,
    y1B: np.ndarray | float,
    sigma1: np.ndarray | float,
    sigma2: np.ndarray | float,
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


# ----------------------------------------------------------------------------- R_f


@dataclass(frozen=True)
class FeasibleRegion:
    """R_f of one branch: ``points`` ``(k, 2)`` (phi1B, yB) in Case 1 or ``(k, 3)``
    (phi1B, phi2B, yB) in Case 2; ``sigma1`` (0 in Case 2, where it is unused) and
    ``sigma2``; ``samples``: how many points Algorithm 1 drew."""

    sigma1: int
    sigma2: int
    points: np.ndarray
    samples: int


def branches(T: np.ndarray) -> list[tuple[int, int]]:
    """The (sigma1, sigma2) branches of the IK at one pose: four in Case 1, two (sigma1 = 0)
    in Case 2 (thesis 5.4.5)."""
    if is_case2(T):
        return [(0, -1), (0, 1)]
    return [(-1, -1), (-1, 1), (1, -1), (1, 1)]


def _y_bounds_cs(g: Geometry, c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`y_bounds` from cos(phi), sin(phi) (no trigonometry on the hot path)."""
    b, p, rho0, drho = g[0], g[1], g[2], g[3]
    rho1 = rho0 + drho
    c2 = (p * c - b) ** 2
    ps = p * np.abs(s)
    return np.sqrt(rho0**2 - c2) + ps, np.sqrt(rho1**2 - c2) - ps


#: Samples processed together by :func:`feasible_region`: small enough for the temporaries to
#: stay in cache and below malloc's mmap threshold (big temporaries cost page faults).
RF_CHUNK = 4096


def feasible_region(
    g: Geometry, T: np.ndarray, samples: int, rng: np.random.Generator
) -> list[FeasibleRegion]:
    """Algorithm 1 of thesis 5.4.5, vectorized over the samples, for every branch.

    For one pose ``T`` (4, 4): ``samples`` draws of phi_1B uniform on [phi_min, phi_max]
    (and phi_2B too in Case 2) and of the y_B fraction, shared by the branches (each branch
    is still Algorithm 1 on ``samples`` uniform draws; the trigonometry is done once). Per
    branch: phi_2B by (5.57) in Case 1 (line 4) and the check of line 5, y_B uniform on
    [y_1B(phi_1B) + y_2B(phi_2B) - h, y^_1B + y^_2B - h] (lines 6-8), then phi_1A (5.70),
    phi_2A (5.58), y_A (5.68) and the checks of lines 10-16; sin(theta_A) outside [-1, 1]
    (5.59) is rejected too. Like the sequential algorithm, rejected samples drop out early
    (array compaction). Angle checks |phi| <= phi_max are done as cos(phi) >= cos(phi_max),
    exact because phi_max < pi. The draws are processed in blocks of ``RF_CHUNK``. Every
    stored point admits non-empty y_1A, y_1B ranges (5.78)-(5.79).
    """
    pm = phi_limit(g)
    case2 = bool(is_case2(T))
    brs = branches(T)
    phi1B = rng.uniform(-pm, pm, samples)
    phi2B = rng.uniform(-pm, pm, samples) if case2 else None
    u = rng.random(samples)
    found: list[list[np.ndarray]] = [[] for _ in brs]
    for start in range(0, samples, RF_CHUNK):
        sl = slice(start, min(start + RF_CHUNK, samples))
        p2 = None if phi2B is None else phi2B[sl]
        for i, pts in enumerate(_feasible_block(g, T, pm, brs, phi1B[sl], p2, u[sl])):
            found[i].append(pts)
    dim = 3 if case2 else 2
    return [
        FeasibleRegion(s1, s2, np.concatenate(f) if f else np.zeros((0, dim)), samples)
        for (s1, s2), f in zip(brs, found, strict=True)
    ]


def _feasible_block(
    g: Geometry,
    T: np.ndarray,
    pm: float,
    brs: list[tuple[int, int]],
    phi1B: np.ndarray,
    phi2B: np.ndarray | None,
    u: np.ndarray,
) -> list[np.ndarray]:
    """Algorithm 1 on one block of draws, every branch; the stored points per branch."""
    h = g[5]
    cpm = np.cos(pm)
    S1, C1 = np.sin(phi1B), np.cos(phi1B)
    lo1, hi1 = _y_bounds_cs(g, C1, S1)
    if phi2B is not None:
        Sq, Cq = np.sin(phi2B), np.cos(phi2B)
        sB_all, cB_all = S1 * Cq - C1 * Sq, C1 * Cq + S1 * Sq  # of phi1B - phi2B
        lo2, hi2 = _y_bounds_cs(g, Cq, Sq)
        yB_all = (lo1 + lo2 - h) + u * ((hi1 + hi2) - (lo1 + lo2))  # lines 6-8
    out = []
    for sigma1, sigma2 in brs:
        if phi2B is not None:
            idx = np.arange(phi1B.size)
            s1, c1, sB, cB, yB = S1, C1, sB_all, cB_all, yB_all
        else:
            sB0, cB0 = phi_difference_B(T, float(sigma1))  # (5.55)-(5.56)
            sB, cB = float(sB0), float(cB0)
            cq = C1 * cB + S1 * sB  # cos(phi2B), phi2B = phi1B - atan2(sB, cB) (5.57)
            idx = np.nonzero(cq >= cpm)[0]  # line 5
            s1, c1, cq = S1[idx], C1[idx], cq[idx]
            sq = s1 * cB - c1 * sB
            lo2, hi2 = _y_bounds_cs(g, cq, sq)
            l1, h1 = lo1[idx], hi1[idx]
            yB = (l1 + lo2 - h) + u[idx] * ((h1 + hi2) - (l1 + lo2))  # lines 6-8
        k = _hip_and_leg_A(g, T, s1, c1, yB, sB, cB, float(sigma2), complex_continuation=False)
        keep = np.nonzero(k["real"])[0]
        Ox, Oy = k["Ox"][keep], k["Oy"][keep]
        sA, cA = k["sA"], k["cA"]
        if np.ndim(sA):
            sA, cA = sA[keep], cA[keep]
        yA = np.sqrt(Ox * Ox + Oy * Oy)  # (5.68)
        inv = 1.0 / np.where(yA > 0, yA, np.inf)
        sa1, ca1 = Ox * inv, Oy * inv  # phi1A = atan2(Ox, Oy) (5.70)
        sa2, ca2 = sa1 * cA - ca1 * sA, ca1 * cA + sa1 * sA  # phi2A = phi1A - atan2(sA, cA)
        ok = (yA > 0) & (ca1 >= cpm) & (ca2 >= cpm)  # lines 10, 12
        la1, ha1 = _y_bounds_cs(g, ca1, sa1)
        la2, ha2 = _y_bounds_cs(g, ca2, sa2)
        ok &= (yA >= la1 + la2 - h) & (yA <= ha1 + ha2 - h)  # lines 14-16
        sel = idx[keep[ok]]
        cols = [phi1B[sel]] + ([phi2B[sel]] if phi2B is not None else []) + [yB[keep[ok]]]
        out.append(np.stack(cols, axis=-1))
    return out


# ----------------------------------------------------------------------------- Euler


def euler_zxz_matrix(angles: np.ndarray) -> np.ndarray:
    """Rotation ``(*batch, 3, 3)`` of Z1 X2 Z3 Euler angles ``(*batch, 3)`` (thesis 5.5.2):
    R = Rz(a) Rx(b) Rz(c) (intrinsic: about Z, then the new X, then the new Z)."""
    a, b, c = angles[..., 0], angles[..., 1], angles[..., 2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.stack(
        [
            ca * cc - sa * cb * sc,
            -ca * sc - sa * cb * cc,
            sa * sb,
            sa * cc + ca * cb * sc,
            -sa * sc + ca * cb * cc,
            -ca * sb,
            sb * sc,
            sb * cc,
            cb,
        ],
        axis=-1,
    ).reshape(*a.shape, 3, 3)


def euler_zxz_from_matrix(R: np.ndarray) -> np.ndarray:
    """Z1 X2 Z3 angles ``(*batch, 3)`` of rotations ``(*batch, 3, 3)``, b in [0, pi]; at the
    gimbal lock (b = 0 or pi) c = 0 and a carries the whole rotation about Z."""
    b = np.arccos(np.clip(R[..., 2, 2], -1, 1))
    lock = np.hypot(R[..., 0, 2], R[..., 1, 2]) <= 1e-12
    a = np.where(lock, np.arctan2(R[..., 1, 0], R[..., 0, 0]), np.arctan2(R[..., 0, 2], -R[..., 1, 2]))
    c = np.where(lock, 0.0, np.arctan2(R[..., 2, 0], R[..., 2, 1]))
    return np.stack([a, b, c], axis=-1)


def posture_at(
    g: Geometry, T: np.ndarray, points: np.ndarray, sigma1: float, sigma2: float, where: float = 0.0
) -> Inverse:
    """Complete postures for R_f points ``(k, 2)`` (phi1B, yB) or ``(k, 3)`` (phi1B, phi2B,
    yB): y_1A, y_1B at ``lo + where (hi - lo)`` of their ranges (5.73)-(5.77); ``where = 0``
    is the simulator's choice of the minimum allowed values (5.5.2)."""
    pts = np.asarray(points, dtype=float)
    phi2 = pts[:, 1] if pts.shape[-1] == 3 else None
    Tb = np.broadcast_to(T, (pts.shape[0], 4, 4))
    it = solve_intermediate(g, Tb, pts[:, 0], pts[:, -1], sigma1, sigma2, phi2)
    loA, hiA = y1_range(g, np.real(it.phi1A), np.real(it.phi2A), np.real(it.yA))
    loB, hiB = y1_range(g, np.real(it.phi1B), np.real(it.phi2B), np.real(it.yB))
    return inverse(
        g,
        Tb,
        pts[:, 0],
        pts[:, -1],
        loA + where * (hiA - loA),
        loB + where * (hiB - loB),
        sigma1,
        sigma2,
        phi2,
    )
