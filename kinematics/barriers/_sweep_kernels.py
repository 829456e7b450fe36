"""Compiled combinatorial sweeping (Algorithm 5) and Jacobians (7.5) of the Stewart platform
with 1D manifolds (7.3.1) and of the 3RRR (7.3.3), in one numba loop per task point.

Each kernel visits the swept axes, their values and the candidate solutions in the order of
the plain ``solve`` of :class:`kinematics.barriers.stewart.StewartBarriers` and
:class:`kinematics.barriers.threerrr.ThreeRRRBarriers` as :func:`kinematics.barriers.sampling.
sample_manifolds_reference` flattens them, and keeps the real solutions inside the joint
limits, so the samples come out in the same order as the reference's (the tests compare the
two on the example grids: same N(g), same barrier points).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: joint-limit tolerance of line 12 of Algorithm 5 (as in the reference)
LIMIT_TOL = 1e-12


@njit(cache=True)
def stewart_sweep(
    a: np.ndarray,
    b: np.ndarray,
    m: np.ndarray,
    p: np.ndarray,
    values: np.ndarray,
    lower: float,
    upper: float,
) -> tuple[np.ndarray, np.ndarray]:
    """M(t) of (7.9)-(7.10) with one leg length swept at a time: ``theta (N, 6)`` and
    ``gamma (N,)``; ``m`` = R_x(alpha) R_y(beta), ``p`` = (x, y, z), ``values (N_s,)`` the
    swept lengths (the same for every leg)."""
    n_s = values.shape[0]
    theta = np.empty((6 * n_s * 2, 6))
    gamma = np.empty(6 * n_s * 2)
    count = 0
    for k in range(6):
        d0 = p[0] - a[k, 0]
        d1 = p[1] - a[k, 1]
        d2 = p[2] - a[k, 2]
        # q = m^T (p - a_k)
        q0 = m[0, 0] * d0 + m[1, 0] * d1 + m[2, 0] * d2
        q1 = m[0, 1] * d0 + m[1, 1] * d1 + m[2, 1] * d2
        q2 = m[0, 2] * d0 + m[1, 2] * d1 + m[2, 2] * d2
        bk0, bk1, bk2 = b[k, 0], b[k, 1], b[k, 2]
        c_coef = 2 * (q0 * bk0 + q1 * bk1)
        s_coef = 2 * (q1 * bk0 - q0 * bk1)
        i0 = bk0 * bk0 + bk1 * bk1 + bk2 * bk2 + (d0 * d0 + d1 * d1 + d2 * d2) + 2 * q2 * bk2
        amp = np.hypot(c_coef, s_coef)
        if amp == 0:
            continue
        base = np.arctan2(s_coef, c_coef)
        for iv in range(n_s):
            v = values[iv]
            c = -(i0 - v * v) / amp
            if not np.abs(c) <= 1.0:
                continue
            half = np.arccos(c)
            for sign in (1.0, -1.0):
                g = base + sign * half
                cg, sg = np.cos(g), np.sin(g)
                ok = True
                for j in range(6):
                    if j == k:
                        theta[count, j] = v
                        continue
                    # R_z(gamma) b_j, then m, plus p - a_j
                    zx = cg * b[j, 0] - sg * b[j, 1]
                    zy = sg * b[j, 0] + cg * b[j, 1]
                    zz = b[j, 2]
                    lx = m[0, 0] * zx + m[0, 1] * zy + m[0, 2] * zz + p[0] - a[j, 0]
                    ly = m[1, 0] * zx + m[1, 1] * zy + m[1, 2] * zz + p[1] - a[j, 1]
                    lz = m[2, 0] * zx + m[2, 1] * zy + m[2, 2] * zz + p[2] - a[j, 2]
                    r = np.sqrt(lx * lx + ly * ly + lz * lz)
                    if r < lower - LIMIT_TOL or r > upper + LIMIT_TOL:
                        ok = False
                        break
                    theta[count, j] = r
                if ok and lower - LIMIT_TOL <= v <= upper + LIMIT_TOL:
                    gamma[count] = g
                    count += 1
    return theta[:count].copy(), gamma[:count].copy()


@njit(cache=True)
def stewart_jacobians(
    a: np.ndarray, b: np.ndarray, m: np.ndarray, p: np.ndarray, theta: np.ndarray, gamma: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """df/dtheta ``(N, 6, 6)``, df/dgamma ``(N, 6, 1)`` and df/d(y, z) ``(N, 6, 2)`` of (7.9)."""
    n = theta.shape[0]
    f_theta = np.zeros((n, 6, 6))
    f_psi = np.empty((n, 6, 1))
    f_t = np.empty((n, 6, 2))
    for s in range(n):
        cg, sg = np.cos(gamma[s]), np.sin(gamma[s])
        for j in range(6):
            zx = cg * b[j, 0] - sg * b[j, 1]
            zy = sg * b[j, 0] + cg * b[j, 1]
            zz = b[j, 2]
            dx = -sg * b[j, 0] - cg * b[j, 1]
            dy = cg * b[j, 0] - sg * b[j, 1]
            acc_psi = 0.0
            for i in range(3):
                li = m[i, 0] * zx + m[i, 1] * zy + m[i, 2] * zz + p[i] - a[j, i]
                acc_psi += li * (m[i, 0] * dx + m[i, 1] * dy)
                if i > 0:
                    f_t[s, j, i - 1] = 2 * li
            f_psi[s, j, 0] = 2 * acc_psi
            f_theta[s, j, j] = -2 * theta[s, j]
    return f_theta, f_psi, f_t


@njit(cache=True)
def _wrap(x: float) -> float:
    """An angle to [-pi, pi) (numpy's floored modulo, as :func:`kinematics.fivebar._wrap`)."""
    return (x + np.pi) % (2 * np.pi) - np.pi


@njit(cache=True)
def _elbows(ox: float, oy: float, a: float, b: float, px: float, py: float, out: np.ndarray) -> bool:
    """Both proximal angles of the 2R leg (O, a, b) reaching P into ``out (2,)``; False when
    P is out of reach (:func:`kinematics.fivebar.leg_angles`)."""
    dx, dy = px - ox, py - oy
    r = np.hypot(dx, dy)
    c = (a * a + r * r - b * b) / (2 * a * (r if r > 0 else 1.0))
    if not np.abs(c) <= 1.0:
        return False
    half = np.arccos(c)
    base = np.arctan2(dy, dx)
    out[0] = _wrap(base + half)
    out[1] = _wrap(base - half)
    return True


@njit(cache=True)
def rrr_sweep(
    o: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    rho: float,
    plat: np.ndarray,
    t: np.ndarray,
    values: np.ndarray,
    width: float = 0.0,
    overhang: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """M(t) of (7.14)-(7.19) with one augmented coordinate swept at a time: ``theta (N, 6)``
    (cos, sin of alpha_1..3) and ``phi (N,)``; ``o (3, 2)`` the base joints, ``a, b (3,)``
    the link lengths, ``rho`` the platform radius, ``plat (3, 2)`` B_j - P at phi = 0,
    ``values (N_s,)`` the swept coordinate values.

    ``width > 0`` also drops the samples whose distal-link rectangles (fig. 7.13) overlap,
    the test of :func:`rrr_links_free` on the same coordinates, so the samples kept are
    those of the sweep followed by :func:`rrr_links_free`. The pair of the swept leg j with
    leg r depends only on r's elbow, so each of these pairs is tested once for the four
    elbow combinations (8 link-link tests instead of 12)."""
    n_s = values.shape[0]
    cap = 6 * n_s * 16
    theta = np.empty((cap, 6))
    phi_out = np.empty(cap)
    e0 = np.empty(2)
    e1 = np.empty(2)
    trig = np.empty((4, 2))  # cos e0, sin e0, cos e1, sin e1 per elbow
    check = width > 0.0
    seg = np.empty((3, 2, 4))  # leg, elbow, (A_x, A_y, B_x, B_y)
    free_j = np.empty((2, 2), dtype=np.bool_)  # pair (j, r0) per elbow of r0, (j, r1) per r1
    work = np.empty((2, 4, 2))
    count = 0
    for k in range(6):
        j = k // 2
        r0 = 1 if j == 0 else 0
        r1 = 2 if j != 2 else 1
        for iv in range(n_s):
            v = values[iv]
            w = np.sqrt(1.0 - v * v)
            for s1 in range(2):
                other = w if s1 == 0 else -w
                if k % 2 == 0:
                    cs, sn = v, other
                else:
                    cs, sn = other, v
                if not (np.isfinite(cs) and np.isfinite(sn)):
                    continue
                dx = t[0] - o[j, 0] - a[j] * cs
                dy = t[1] - o[j, 1] - a[j] * sn
                dd = np.hypot(dx, dy)
                if dd == 0:
                    continue
                c = (dd * dd + rho * rho - b[j] * b[j]) / (2 * rho * dd)
                if not np.abs(c) <= 1.0:
                    continue
                half = np.arccos(c)
                base = np.arctan2(dy, dx) - _platform_angle(j)
                for s2 in range(2):
                    ph = base + half if s2 == 0 else base - half
                    cp, sp = np.cos(ph), np.sin(ph)
                    bx0 = t[0] + (cp * plat[r0, 0] - sp * plat[r0, 1])
                    by0 = t[1] + (sp * plat[r0, 0] + cp * plat[r0, 1])
                    bx1 = t[0] + (cp * plat[r1, 0] - sp * plat[r1, 1])
                    by1 = t[1] + (sp * plat[r1, 0] + cp * plat[r1, 1])
                    if not _elbows(o[r0, 0], o[r0, 1], a[r0], b[r0], bx0, by0, e0):
                        continue
                    if not _elbows(o[r1, 0], o[r1, 1], a[r1], b[r1], bx1, by1, e1):
                        continue
                    # cos and sin of the two elbows of each other leg, once for their four
                    # combinations (the same values the samples and the link test use)
                    for e in range(2):
                        trig[0, e] = np.cos(e0[e])
                        trig[1, e] = np.sin(e0[e])
                        trig[2, e] = np.cos(e1[e])
                        trig[3, e] = np.sin(e1[e])
                    if check:
                        # A_j, B_j as rrr_links_free computes them from theta and phi
                        seg[j, 0, 0] = o[j, 0] + a[j] * cs
                        seg[j, 0, 1] = o[j, 1] + a[j] * sn
                        seg[j, 0, 2] = t[0] + (cp * plat[j, 0] - sp * plat[j, 1])
                        seg[j, 0, 3] = t[1] + (sp * plat[j, 0] + cp * plat[j, 1])
                        for e in range(2):
                            seg[r0, e, 0] = o[r0, 0] + a[r0] * trig[0, e]
                            seg[r0, e, 1] = o[r0, 1] + a[r0] * trig[1, e]
                            seg[r0, e, 2] = bx0
                            seg[r0, e, 3] = by0
                        for e in range(2):
                            free_j[0, e] = not _links_overlap(seg[j, 0], seg[r0, e], width, overhang, work)
                        if not (free_j[0, 0] or free_j[0, 1]):
                            continue  # leg j hits leg r0 at both of its elbows: no sample
                        for e in range(2):
                            seg[r1, e, 0] = o[r1, 0] + a[r1] * trig[2, e]
                            seg[r1, e, 1] = o[r1, 1] + a[r1] * trig[3, e]
                            seg[r1, e, 2] = bx1
                            seg[r1, e, 3] = by1
                        for e in range(2):
                            free_j[1, e] = not _links_overlap(seg[j, 0], seg[r1, e], width, overhang, work)
                    for i0 in range(2):
                        if check and not free_j[0, i0]:
                            continue
                        for i1 in range(2):
                            if check and not free_j[1, i1]:
                                continue
                            if check and _links_overlap(seg[r0, i0], seg[r1, i1], width, overhang, work):
                                continue
                            theta[count, 2 * j] = cs
                            theta[count, 2 * j + 1] = sn
                            theta[count, 2 * r0] = trig[0, i0]
                            theta[count, 2 * r0 + 1] = trig[1, i0]
                            theta[count, 2 * r1] = trig[2, i1]
                            theta[count, 2 * r1 + 1] = trig[3, i1]
                            theta[count, k] = v
                            phi_out[count] = ph
                            count += 1
    return theta[:count].copy(), phi_out[:count].copy()


@njit(cache=True)
def _platform_angle(j: int) -> float:
    """t_j of :data:`kinematics.threerrr.PLATFORM_ANGLES`."""
    if j == 0:
        return np.pi / 6
    if j == 1:
        return 5 * np.pi / 6
    return -np.pi / 2


@njit(cache=True)
def rrr_jacobians(
    o: np.ndarray,
    a: np.ndarray,
    rho: float,
    plat: np.ndarray,
    t: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """df/dtheta ``(N, 6, 6)``, df/dphi ``(N, 6, 1)``, df/d(x, y) ``(N, 6, 2)`` of
    (7.14)-(7.19)."""
    n = theta.shape[0]
    f_theta = np.zeros((n, 6, 6))
    f_psi = np.zeros((n, 6, 1))
    f_t = np.zeros((n, 6, 2))
    for s in range(n):
        cp, sp = np.cos(phi[s]), np.sin(phi[s])
        for j in range(3):
            u0, u1 = theta[s, 2 * j], theta[s, 2 * j + 1]
            bx = t[0] + (cp * plat[j, 0] - sp * plat[j, 1])
            by = t[1] + (sp * plat[j, 0] + cp * plat[j, 1])
            d0 = bx - (o[j, 0] + a[j] * u0)
            d1 = by - (o[j, 1] + a[j] * u1)
            ang = phi[s] + _platform_angle(j)
            de0 = rho * np.sin(ang)
            de1 = -rho * np.cos(ang)
            f_theta[s, j, 2 * j] = 2 * u0
            f_theta[s, j, 2 * j + 1] = 2 * u1
            f_theta[s, 3 + j, 2 * j] = -2 * a[j] * d0
            f_theta[s, 3 + j, 2 * j + 1] = -2 * a[j] * d1
            f_psi[s, 3 + j, 0] = 2 * (d0 * de0 + d1 * de1)
            f_t[s, 3 + j, 0] = 2 * d0
            f_t[s, 3 + j, 1] = 2 * d1
    return f_theta, f_psi, f_t


@njit(cache=True)
def _corners(
    px: float, py: float, qx: float, qy: float, width: float, overhang: float, out: np.ndarray
) -> None:
    """Corners ``(4, 2)`` of the link rectangle around p-q (as
    :func:`kinematics.barriers.threerrr._rectangle`)."""
    dx, dy = qx - px, qy - py
    length = np.sqrt(dx * dx + dy * dy)
    if length <= 0:
        length = 1.0
    ux, uy = dx / length, dy / length
    nx, ny = -uy, ux
    ax, ay = px - overhang * ux, py - overhang * uy
    bx, by = qx + overhang * ux, qy + overhang * uy
    hx, hy = 0.5 * width * nx, 0.5 * width * ny
    out[0, 0], out[0, 1] = ax - hx, ay - hy
    out[1, 0], out[1, 1] = bx - hx, by - hy
    out[2, 0], out[2, 1] = bx + hx, by + hy
    out[3, 0], out[3, 1] = ax + hx, ay + hy


@njit(cache=True)
def _separated(r1: np.ndarray, r2: np.ndarray) -> bool:
    """Separating axis theorem on the four edge normals of two rectangles ``(4, 2)``."""
    for r in (r1, r2):
        for e in (1, 3):
            ex, ey = r[e, 0] - r[0, 0], r[e, 1] - r[0, 1]
            nrm = max(np.sqrt(ex * ex + ey * ey), 1e-300)
            ex, ey = ex / nrm, ey / nrm
            lo1, hi1, lo2, hi2 = np.inf, -np.inf, np.inf, -np.inf
            for c in range(4):
                s1 = r1[c, 0] * ex + r1[c, 1] * ey
                s2 = r2[c, 0] * ex + r2[c, 1] * ey
                lo1, hi1 = min(lo1, s1), max(hi1, s1)
                lo2, hi2 = min(lo2, s2), max(hi2, s2)
            if hi1 < lo2 or hi2 < lo1:
                return True
    return False


#: margin of the closed-form link-link test of :func:`_links_overlap` (metres): a pair this
#: close to touching goes to the separating-axis test on the corners
BOUND_MARGIN = 1e-9


@njit(cache=True)
def _links_overlap(s1: np.ndarray, s2: np.ndarray, width: float, overhang: float, work: np.ndarray) -> bool:
    """The link rectangles (:func:`_corners`) around the segments ``(A_x, A_y, B_x, B_y)`` s1
    and s2 overlap. First the separating axis theorem in closed form (the oriented-box test:
    on an edge normal e, the boxes are apart when |(C_2 - C_1) . e| exceeds the sum of their
    half-projections, each h_u |u . e| + h_n |n . e|); only when it is within
    :data:`BOUND_MARGIN` of deciding otherwise on some axis (a rounding tie) or a link has
    zero length do the corners and :func:`_separated` decide, as the reference does.
    ``work (2, 4, 2)`` is scratch space."""
    dx1, dy1 = s1[2] - s1[0], s1[3] - s1[1]
    dx2, dy2 = s2[2] - s2[0], s2[3] - s2[1]
    l1 = np.sqrt(dx1 * dx1 + dy1 * dy1)
    l2 = np.sqrt(dx2 * dx2 + dy2 * dy2)
    if l1 > 0.0 and l2 > 0.0:
        ux1, uy1 = dx1 / l1, dy1 / l1
        ux2, uy2 = dx2 / l2, dy2 / l2
        h1 = 0.5 * l1 + overhang
        h2 = 0.5 * l2 + overhang
        hw = 0.5 * width
        cx = 0.5 * (s2[0] + s2[2] - s1[0] - s1[2])
        cy = 0.5 * (s2[1] + s2[3] - s1[1] - s1[3])
        c = abs(ux1 * ux2 + uy1 * uy2)  # |u1 . u2| = |n1 . n2|
        sn = abs(ux1 * uy2 - uy1 * ux2)  # |u1 . n2| = |n1 . u2|
        # (distance of the centres along the axis, sum of the half-projections) per axis
        d_u1, r_u1 = abs(cx * ux1 + cy * uy1), h1 + h2 * c + hw * sn
        d_n1, r_n1 = abs(cy * ux1 - cx * uy1), hw + h2 * sn + hw * c
        d_u2, r_u2 = abs(cx * ux2 + cy * uy2), h2 + h1 * c + hw * sn
        d_n2, r_n2 = abs(cy * ux2 - cx * uy2), hw + h1 * sn + hw * c
        m = BOUND_MARGIN
        if d_u1 > r_u1 + m or d_n1 > r_n1 + m or d_u2 > r_u2 + m or d_n2 > r_n2 + m:
            return False
        if d_u1 < r_u1 - m and d_n1 < r_n1 - m and d_u2 < r_u2 - m and d_n2 < r_n2 - m:
            return True
    _corners(s1[0], s1[1], s1[2], s1[3], width, overhang, work[0])
    _corners(s2[0], s2[1], s2[2], s2[3], width, overhang, work[1])
    return not _separated(work[0], work[1])


@njit(cache=True)
def rrr_links_free(
    o: np.ndarray,
    a: np.ndarray,
    plat: np.ndarray,
    t: np.ndarray,
    theta: np.ndarray,
    phi: np.ndarray,
    width: float,
    overhang: float,
) -> np.ndarray:
    """bool ``(N,)``: no two distal-link rectangles A_j B_j of fig. 7.13 overlap
    (:func:`_links_overlap`)."""
    n = theta.shape[0]
    ok = np.ones(n, dtype=np.bool_)
    seg = np.empty((3, 4))
    work = np.empty((2, 4, 2))
    for s in range(n):
        cp, sp = np.cos(phi[s]), np.sin(phi[s])
        for j in range(3):
            seg[j, 0] = o[j, 0] + a[j] * theta[s, 2 * j]
            seg[j, 1] = o[j, 1] + a[j] * theta[s, 2 * j + 1]
            seg[j, 2] = t[0] + (cp * plat[j, 0] - sp * plat[j, 1])
            seg[j, 3] = t[1] + (sp * plat[j, 0] + cp * plat[j, 1])
        for i, k in ((0, 1), (0, 2), (1, 2)):
            if _links_overlap(seg[i], seg[k], width, overhang, work):
                ok[s] = False
                break
    return ok
