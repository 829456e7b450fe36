"""HyReCRo workspaces at numpy speed (thesis 6.2 and 6.5): maps for the workspace engine.

:mod:`kinematics.hyrecro` is the reference (eigenvalue cubic roots, 4x4 chains, python-fcl
collisions, ~1 ms per posture with collisions); the maps here do the same maths for batches
of millions of samples:

* module FK H+ (5.5)-(5.12) with the cubic (5.7) solved in closed form (trigonometric /
  Cardano, largest real root, one Newton polish) instead of a companion eigen-solve;
* the position of foot B in foot A (6.2) from the hip transforms (5.43) and (5.18);
* leg interference (6.5: each leg = a foot cuboid + a body cuboid, the separating axis
  theorem on the four A-B pairs) vectorised, with the cuboids of
  :func:`kinematics.hyrecro_collision.robot_cuboids`. The body cuboid of leg j, seen from its
  foot, spans [c, y_j] along the core link, so interference depends on the intermediate
  coordinates (phi_1j, phi_2j, y_j) only.

Parametrisations of the sampled vector q:

``actuated`` (6.5): q = (l1A, r1A, l2A, r2A, l1B, r1B, l2B, r2B, thetaA, thetaB), lengths in
[rho0, rho0 + drho], hip angles unbounded.
``intermediate`` (6.2, Algorithm 2): q = (phi1A, phi2A, phi1B, phi2B, sA, sB, thetaA, thetaB),
phi in [-phi_max, phi_max] (WS_pm, 5.39), y_j = y_j_min(phi) + s_j (y_j_max(phi) - y_j_min(phi))
with s_j in [0, 1] (6.6), so a box sample with beta-distributed s_j is exactly Algorithm 2.
``planar`` (6.5.2.2): q_ind = (l1A, l2A, r2A, l1B, r1B, l2B, r2B); the orientation
R = Rz(pi/2) of (6.14) with z = 0 fixes q_dep: Theta = 0 and Phi_A - Phi_B = -pi/2 (6.15),
p_z = -t sin(theta_A) = 0 so theta_A = theta_B in {0, pi} (two points per sample), and
phi_1A = phi_2A + Phi_B - pi/2, from which r1A follows by the module IK (5.37)-(5.38).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics import hyrecro as K
from kinematics.hyrecro_collision import box_dimensions

Geometry = K.Geometry

INTERMEDIATE_Q = ("phi1A", "phi2A", "phi1B", "phi2B", "sA", "sB", "thetaA", "thetaB")
PLANAR_Q = ("l1A", "l2A", "r2A", "l1B", "r1B", "l2B", "r2B")


# ----------------------------------------------------------------------------- modules


def cubic_largest_real_root(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Largest real root of x^3 + a x^2 + b x + c (closed form, then one Newton step)."""
    a3 = a / 3.0
    P = b - a * a3
    Q = 2.0 * a3 * a3 * a3 - a3 * b + c  # x*x*x: numpy's ** 3 takes the slow pow() path
    P3 = P / 3.0
    D = (Q / 2.0) ** 2 + P3 * P3 * P3
    one = np.flatnonzero(D > 0)  # one real root (Cardano); rare for the HyReCRo modules
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.sqrt(np.maximum(-P / 3.0, 0.0))
        m_ = np.where(m > 0, m, 1.0)
        arg = np.where(m > 0, -Q / (2.0 * m_ * m_ * m_), 0.0)
        x = 2.0 * m * np.cos(np.arccos(np.clip(arg, -1.0, 1.0)) / 3.0)  # three real roots
        if one.size:
            sd = np.sqrt(D[one])
            Qh = Q[one] / 2.0
            x[one] = np.cbrt(-Qh + sd) + np.cbrt(-Qh - sd)
    x -= a3
    f = ((x + a) * x + b) * x + c
    df = (3.0 * x + 2.0 * a) * x + b
    ok = np.abs(df) > 1e-300
    return x - np.where(ok, f / np.where(ok, df, 1.0), 0.0)


def module_h_plus(b: float, p: float, l: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
    """H+ solution (phi, y, real) of symmetric modules with lengths ``l``, ``r`` ``(N,)``
    (5.5)-(5.12): the same branch as :func:`kinematics.hyrecro.module_forward`."""
    q = l * l + r * r
    k2 = 2 * b * b + 2 * p * p - q  # (5.8)
    k1 = ((b + p) ** 2 - q / 2) * ((b - p) ** 2 - q / 2)  # (5.9)
    k0 = b * b * ((l + r) * (l - r)) ** 2 / 4  # (5.10)
    U = cubic_largest_real_root(k2, k1, k0)
    real = U >= -1e-9 * (max(b, p, 1.0) ** 2 + q)
    U = np.maximum(U, 0.0)
    y = np.sqrt(U)
    cos = (2 * U + 2 * b * b + 2 * p * p - q) / (4 * b * p)  # (5.5)
    small = y <= 1e-12 * max(b, p)
    sin = np.where(
        small, np.sqrt(np.clip(1 - cos * cos, 0, None)), (r * r - l * l) / (4 * np.where(small, 1.0, y) * p)
    )
    return np.arctan2(sin, cos), y, real & (np.abs(cos) <= 1 + 1e-9)


# ----------------------------------------------------------------------------- chain
#
# Rotations are kept as 3x3 nested lists of ``(N,)`` arrays (row, column): component-wise
# arithmetic on contiguous vectors is several times faster than stacked (N, 3, 3) products.

Mat = list[list[np.ndarray]]


def _R_hip(phi1: np.ndarray, phi2: np.ndarray, theta: np.ndarray) -> Mat:
    """Rotation of T_{H_j/j} (5.43)."""
    ct, st = np.cos(theta), np.sin(theta)
    cj, sj = np.cos(phi1 - phi2), np.sin(phi1 - phi2)
    return [[ct * cj, sj, st * cj], [-ct * sj, cj, -st * sj], [-st, np.zeros_like(cj), ct]]


def _mul_t(A: Mat, B: Mat) -> Mat:
    """A @ B^T."""
    return [[A[i][0] * B[k][0] + A[i][1] * B[k][1] + A[i][2] * B[k][2] for k in range(3)] for i in range(3)]


def _mul(A: Mat, B: Mat) -> Mat:
    """A @ B."""
    return [[A[i][0] * B[0][k] + A[i][1] * B[1][k] + A[i][2] * B[2][k] for k in range(3)] for i in range(3)]


def _apply(A: Mat, v: list) -> list[np.ndarray]:
    return [A[i][0] * v[0] + A[i][1] * v[1] + A[i][2] * v[2] for i in range(3)]


def foot_b_parts(g: Geometry, p1A, p2A, yA, p1B, p2B, yB, thA, thB) -> tuple[list[np.ndarray], Mat]:
    """Position (3 arrays) and rotation R_{B/A} of foot B in foot A, (5.18) and (6.2)-(6.3):
    T_{B/A} = T_{H_A/A} Trans(t, 0, 0) T_{H_B/B}^-1 with T_{H_j/j} of (5.43)."""
    t = g[4]
    RA, RB = _R_hip(p1A, p2A, thA), _R_hip(p1B, p2B, thB)
    pAx, pAy = yA * np.sin(p1A), yA * np.cos(p1A)
    pBx, pBy = yB * np.sin(p1B), yB * np.cos(p1B)
    w = [
        t - (RB[0][0] * pBx + RB[1][0] * pBy),
        -(RB[0][1] * pBx + RB[1][1] * pBy),
        -(RB[0][2] * pBx + RB[1][2] * pBy),
    ]
    pos = _apply(RA, w)
    pos[0] = pos[0] + pAx
    pos[1] = pos[1] + pAy
    return pos, _mul_t(RA, RB)


def foot_b(g: Geometry, p1A, p2A, yA, p1B, p2B, yB, thA, thB) -> tuple[np.ndarray, np.ndarray]:
    """Position ``(N, 3)`` and rotation ``(N, 3, 3)`` of foot B in foot A."""
    pos, R = foot_b_parts(g, p1A, p2A, yA, p1B, p2B, yB, thA, thB)
    return np.stack(pos, -1), np.stack([np.stack(r, -1) for r in R], -2)


# ----------------------------------------------------------------------------- collisions


def obb_overlap_parts(
    cA: list, RA: Mat, hA: list, cB: list, RB: Mat, hB: list, skip: np.ndarray | None = None
) -> np.ndarray:
    """bool ``(N,)``: oriented boxes intersect (15-axis separating axis theorem, Gottschalk).
    Boxes: centre (3 arrays), axes = columns of the rotation, half sizes (3 arrays); any
    entry may be a scalar shared by all N. Rows where ``skip`` is True are not tested
    (returned False)."""
    n = np.broadcast_shapes(*(np.shape(x) for x in (*cA, *cB, *hA, *hB)))[0]
    d = [np.broadcast_to(cB[k] - cA[k], (n,)) for k in range(3)]
    rA = sum(np.asarray(h) ** 2 for h in hA)
    rB = sum(np.asarray(h) ** 2 for h in hB)
    dist2 = d[0] ** 2 + d[1] ** 2 + d[2] ** 2
    near = dist2 <= (np.sqrt(rA) + np.sqrt(rB)) ** 2 + np.zeros(n)
    if skip is not None:
        near &= ~skip
    idx = np.flatnonzero(near)
    out = np.zeros(n, dtype=bool)
    if idx.size == 0:
        return out

    def take(x: object) -> np.ndarray | float:
        a = np.asarray(x)
        return a[idx] if a.ndim else float(a)

    A = [[take(RA[r][c]) for c in range(3)] for r in range(3)]
    B = [[take(RB[r][c]) for c in range(3)] for r in range(3)]
    a = [take(h) for h in hA]
    b = [take(h) for h in hB]
    dd = [x[idx] for x in d]
    R = [[A[0][i] * B[0][j] + A[1][i] * B[1][j] + A[2][i] * B[2][j] for j in range(3)] for i in range(3)]
    T = [A[0][i] * dd[0] + A[1][i] * dd[1] + A[2][i] * dd[2] for i in range(3)]
    E = [[np.abs(R[i][j]) + 1e-9 for j in range(3)] for i in range(3)]
    sep = np.zeros(idx.size, dtype=bool)
    for i in range(3):
        sep |= np.abs(T[i]) > a[i] + b[0] * E[i][0] + b[1] * E[i][1] + b[2] * E[i][2]
        tj = T[0] * R[0][i] + T[1] * R[1][i] + T[2] * R[2][i]
        sep |= np.abs(tj) > a[0] * E[0][i] + a[1] * E[1][i] + a[2] * E[2][i] + b[i]
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = a[i1] * E[i2][j] + a[i2] * E[i1][j]
            rb = b[j1] * E[i][j2] + b[j2] * E[i][j1]
            sep |= np.abs(T[i2] * R[i1][j] - T[i1] * R[i2][j]) > ra + rb
    out[idx] = ~sep
    return out


def obb_overlap(
    cA: np.ndarray, RA: np.ndarray, hA: np.ndarray, cB: np.ndarray, RB: np.ndarray, hB: np.ndarray
) -> np.ndarray:
    """:func:`obb_overlap_parts` for stacked arrays: centres ``(N, 3)``, axes as columns of
    ``(N, 3, 3)``, half sizes ``(N, 3)``."""

    def split(M: np.ndarray) -> Mat:
        return [[M[:, r, c] for c in range(3)] for r in range(3)]

    return obb_overlap_parts(list(cA.T), split(RA), list(hA.T), list(cB.T), split(RB), list(hB.T))


@dataclass(frozen=True)
class _Boxes:
    foot_c: float
    foot_h: tuple[float, float, float]
    body_hx: float
    body_hz: float
    clearance: float


def _boxes(g: Geometry) -> _Boxes:
    d = box_dimensions(g)
    return _Boxes(
        foot_c=0.5 * (d.gap + d.foot_height),
        foot_h=(d.foot_half_x, 0.5 * (d.foot_height - d.gap), d.foot_half_z),
        body_hx=d.body_half_x,
        body_hz=d.body_half_z,
        clearance=d.body_clearance,
    )


def legs_collide_parts(g: Geometry, p1A, yA, p1B, yB, pos: list, R: Mat) -> np.ndarray:
    """bool ``(N,)``: a cuboid of leg A intersects one of leg B (6.5; the pairs of
    :data:`kinematics.hyrecro_collision.SELF_PAIRS`, cuboids of
    :func:`kinematics.hyrecro_collision.robot_cuboids`), all in the frame of foot A."""
    bx = _boxes(g)
    n = yA.shape[0]
    zero, one = 0.0, 1.0  # constant entries stay scalars (broadcast)

    def body(p1: np.ndarray, y: np.ndarray) -> tuple[list, Mat, list]:
        c, s = np.cos(p1), np.sin(p1)
        m = 0.5 * (y + bx.clearance)
        RF = [[c, s, zero], [-s, c, zero], [zero, zero, one]]  # T_F_foot (5.14)
        half = [bx.body_hx, 0.5 * np.maximum(y - bx.clearance, 1e-9), bx.body_hz]
        return [m * s, m * c, zero], RF, half

    eye = [[one, zero, zero], [zero, one, zero], [zero, zero, one]]
    fA = ([0.0, bx.foot_c, 0.0], eye, list(bx.foot_h))
    bA = body(p1A, yA)
    fB = ([pos[k] + bx.foot_c * R[k][1] for k in range(3)], R, list(bx.foot_h))
    cB, RF, hB = body(p1B, yB)
    cBw = _apply(R, cB)
    bB = ([pos[k] + cBw[k] for k in range(3)], _mul(R, RF), hB)
    hit = np.zeros(n, dtype=bool)
    for a, b in ((bA, bB), (bA, fB), (fA, bB), (fA, fB)):
        hit |= obb_overlap_parts(*a, *b, skip=hit)  # pairs already found hitting are skipped
    return hit


def legs_collide(g: Geometry, p1A, yA, p1B, yB, pos_B: np.ndarray, R_B: np.ndarray) -> np.ndarray:
    """:func:`legs_collide_parts` with foot B's position ``(N, 3)`` and rotation ``(N, 3, 3)``."""
    R = [[R_B[:, r, c] for c in range(3)] for r in range(3)]
    return legs_collide_parts(g, p1A, yA, p1B, yB, list(pos_B.T), R)


# ----------------------------------------------------------------------------- maps


def actuated_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Reachable workspace by actuated joints ``q (N, 10)`` (6.5.1): foot B positions
    ``(N, 3)`` and validity ``(N,)`` (H+ real in every module, legs not interfering)."""
    b, p, _, _, _, h = g
    mods = [module_h_plus(b, p, q[:, 2 * k], q[:, 2 * k + 1]) for k in range(4)]
    (p1A, y1A, rA1), (p2A, y2A, rA2), (p1B, y1B, rB1), (p2B, y2B, rB2) = mods
    yA, yB = y1A + y2A - h, y1B + y2B - h
    pos, R = foot_b_parts(g, p1A, p2A, yA, p1B, p2B, yB, q[:, 8], q[:, 9])
    valid = rA1 & rA2 & rB1 & rB2
    if collisions:
        valid &= ~legs_collide_parts(g, p1A, yA, p1B, yB, pos, R)
    return np.stack(pos, -1), valid


def intermediate_bounds(g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Limits of the ``intermediate`` parametrisation (module docstring)."""
    pm = K.phi_limit(g)
    lo = np.array([-pm] * 4 + [0.0, 0.0, -np.pi, -np.pi])
    hi = np.array([pm] * 4 + [1.0, 1.0, np.pi, np.pi])
    return lo, hi


def intermediate_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Reachable workspace by intermediate coordinates (Algorithm 2, 6.2): ``q (N, 8)``."""
    h = g[5]
    p1A, p2A, p1B, p2B, sA, sB, thA, thB = q.T
    ys = []
    for p1, p2, s in ((p1A, p2A, sA), (p1B, p2B, sB)):
        lo1, hi1 = K.y_bounds(g, p1)
        lo2, hi2 = K.y_bounds(g, p2)
        lo, hi = lo1 + lo2 - h, hi1 + hi2 - h  # (6.6)
        ys.append(lo + s * (hi - lo))
    yA, yB = ys
    pos, R = foot_b_parts(g, p1A, p2A, yA, p1B, p2B, yB, thA, thB)
    valid = np.ones(q.shape[0], dtype=bool)
    if collisions:
        valid &= ~legs_collide_parts(g, p1A, yA, p1B, yB, pos, R)
    return np.stack(pos, -1), valid


def planar_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Planar constant-orientation workspace of 6.5.2.2 by solving q_dep from q_ind
    ``(N, 7)`` = :data:`PLANAR_Q`: points ``(N, 2, 2)`` (x, y of foot B for theta_A = theta_B
    = 0 and = pi) and validity ``(N, 2)`` (r1A within limits, modules in WS_pm, no
    interference)."""
    b, p, rho0, drho, _, h = g
    l1A, l2A, r2A, l1B, r1B, l2B, r2B = q.T
    p2A, y2A, ok2A = module_h_plus(b, p, l2A, r2A)
    p1B, y1B, ok1B = module_h_plus(b, p, l1B, r1B)
    p2B, y2B, ok2B = module_h_plus(b, p, l2B, r2B)
    p1A = p2A + (p1B - p2B) - np.pi / 2  # Phi_A - Phi_B = -pi/2 (6.15)
    c, s = np.cos(p1A), np.sin(p1A)
    cc = (p * c - b) ** 2
    rad = l1A**2 - cc
    y1A = p * s + np.sqrt(np.maximum(rad, 0.0))  # (5.37), H+: y - p sin(phi) = +sqrt(.)
    r1A = np.sqrt(cc + (y1A + p * s) ** 2)  # (5.38)
    tol = 1e-9 * max(rho0, 1.0)
    valid = ok2A & ok1B & ok2B & (rad >= 0) & (r1A >= rho0 - tol) & (r1A <= rho0 + drho + tol)
    valid &= K.in_module_workspace(g, p1A, y1A)
    yA, yB = y1A + y2A - h, y1B + y2B - h
    pts, oks = [], []
    for theta in (0.0, np.pi):
        th = np.full(q.shape[0], theta)
        pos, R = foot_b_parts(g, p1A, p2A, yA, p1B, p2B, yB, th, th)
        ok = valid.copy()
        if collisions:
            ok &= ~legs_collide_parts(g, p1A, yA, p1B, yB, pos, R)
        pts.append(np.stack(pos[:2], -1))
        oks.append(ok)
    return np.stack(pts, 1), np.stack(oks, 1)


def narrow_map(
    g: Geometry, q: np.ndarray, eps: tuple[float, float, float] = (0.5, 0.05, 0.001), collisions: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The same workspace by the narrow inequalities (6.16) on actuated ``q (N, 10)``:
    |z| < eps1, |cos(thetaA - thetaB) - 1| < eps2, |sin(Phi_A - Phi_B) + 1| < eps3.
    Returns foot B positions ``(N, 3)`` and validity ``(N,)``."""
    b, p, _, _, _, h = g
    mods = [module_h_plus(b, p, q[:, 2 * k], q[:, 2 * k + 1]) for k in range(4)]
    (p1A, y1A, rA1), (p2A, y2A, rA2), (p1B, y1B, rB1), (p2B, y2B, rB2) = mods
    valid = rA1 & rA2 & rB1 & rB2
    valid &= np.abs(np.cos(q[:, 8] - q[:, 9]) - 1) < eps[1]
    valid &= np.abs(np.sin((p1A - p2A) - (p1B - p2B)) + 1) < eps[2]
    yA, yB = y1A + y2A - h, y1B + y2B - h
    pos, R = foot_b(g, p1A, p2A, yA, p1B, p2B, yB, q[:, 8], q[:, 9])
    valid &= np.abs(pos[:, 2]) < eps[0]
    if collisions and valid.any():
        sel = np.flatnonzero(valid)
        valid[sel] = ~legs_collide(g, p1A[sel], yA[sel], p1B[sel], yB[sel], pos[sel], R[sel])
    return pos, valid
