"""HyReCRo workspaces at compiled speed (thesis 6.2 and 6.5): maps for the workspace engine.

:mod:`kinematics.hyrecro` is the reference (eigenvalue cubic roots, 4x4 chains, python-fcl
collisions, ~1 ms per posture with collisions); the maps here do the same maths for batches
of millions of samples:

* module FK H+ (5.5)-(5.12) with the cubic (5.7) solved in closed form (trigonometric /
  Cardano, largest real root, one Newton polish) instead of a companion eigen-solve;
* the position and rotation of foot B in foot A (6.2) from the hip transforms (5.43) and
  (5.18);
* leg interference (6.5: each leg = a foot cuboid + a body cuboid, the separating axis
  theorem on the four A-B pairs), with the cuboids of
  :func:`kinematics.hyrecro.collision.robot_cuboids`. The body cuboid of leg j, seen from its
  foot, spans [c, y_j] along the core link, so interference depends on the intermediate
  coordinates (phi_1j, phi_2j, y_j) only.

Why compiled: the workspace engine maps ~2e7 samples per run (GG, 6.5.1), and as numpy array
expressions these maps cost ~1.5-2 us per sample, mostly in temporaries. Here the maths is
scalar code compiled by numba (``njit``, no fastmath: IEEE arithmetic in the order written,
so the results are those of the numpy formulation up to rounding), and each map is one
``prange`` kernel writing into preallocated outputs. The kernels release the GIL, run on
numba's default number of threads (thread-safe layer: :mod:`kinematics`) and are cached on
disk (``cache=True``: the first call in a fresh checkout compiles them, ~10 s; later
processes load them in ~0.5 s).

The actuated kernel (the hot one) works on blocks of samples: the four modules and the sin,
cos of the hip angles of a block are computed in loops that LLVM vectorises (branch-free
code, helpers inlined, ``error_model="numpy"`` so that divisions need no zero check). Two
libm calls would prevent that and are replaced, within 2 ulp of libm (tested):
cos(arccos(x) / 3) of the trigonometric cubic (:func:`_cos_acos_third`) and sin, cos
(:func:`_sincos`, fdlibm). sin and cos of phi come from the module equations directly, not
through atan2. A vectorised pass also rules out interference where every box pair is
separated by its bounding spheres or a face axis (~85% of the samples of 6.5.1); foot B and
the full separating axis test of the remaining samples run one sample at a time.

Parametrisations of the sampled vector q:

``actuated`` (6.5): q = (l1A, r1A, l2A, r2A, l1B, r1B, l2B, r2B, thetaA, thetaB), lengths in
[rho0, rho0 + drho], hip angles unbounded.
``intermediate`` (6.2, Algorithm 2): q = (phi1A, phi2A, phi1B, phi2B, sA, sB, thetaA, thetaB),
phi in [-phi_max, phi_max] (WS_pm, 5.39), y_j = y_j_min(phi) + s_j (y_j_max(phi) - y_j_min(phi))
with s_j in [0, 1] (6.6), so a box sample with beta-distributed s_j is exactly Algorithm 2.
``planar`` (6.5.2.2): q_ind = (l1A, l2A, r2A, l1B, r1B, l2B, r2B); the orientation
R = Rz(pi/2) of (6.14) with z = 0 fixes q_dep: Theta = 0 and Phi_A - Phi_B = -pi/2 (6.15),
p_z = -t sin(theta_A) = 0 so theta_A = theta_B in {0, pi} (two points per sample), and
phi_1A = phi_2A + Phi_B - pi/2, from which r1A follows by the module IK (5.37)-(5.38)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from kinematics import hyrecro as K
from kinematics.hyrecro.collision import box_dimensions

Geometry = K.Geometry

INTERMEDIATE_Q = ("phi1A", "phi2A", "phi1B", "phi2B", "sA", "sB", "thetaA", "thetaB")
PLANAR_Q = ("l1A", "l2A", "r2A", "l1B", "r1B", "l2B", "r2B")

_scalar = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
# inline="always" (numba IR) only for the helpers called inside the vectorised loops: LLVM
# leaves the larger calls out of line, and a call keeps a loop scalar (~4x slower).
_inline = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", inline="always")
_kernel = numba.njit(parallel=True, cache=True, nogil=True, fastmath=False, error_model="numpy")

# 3x3 matrices are flat row-major 9-tuples, vectors 3-tuples (they stay in registers).


# ----------------------------------------------------------------------------- modules


@_inline
def _cos_acos_third(x: float) -> float:
    """cos(arccos(x) / 3) for x in [-1, 1] without the two libm calls (~40 ns on the
    benchmark machine, and not vectorisable): c = cos(arccos(x) / 3) is the largest root of
    4 c^3 - 3 c = x (triple angle), and with c = 1/2 + w, w in [0, 1/2] is the only
    non-negative root of 2 w^3 + 3 w^2 = u^2, u^2 = (1 + x) / 2. A quintic fit of w / u in
    u (relative error 3.4e-6) and one Halley step give c within ~1.3 ulp (the tests compare
    with libm, itself within ~1.6 ulp of the exact value)."""
    u2 = (1.0 + x) / 2.0
    u = np.sqrt(u2)
    w = u * (
        0.57734831
        + u * (-0.11102368 + u * (0.05250556 + u * (-0.02856204 + u * (0.01256706 - u * 0.00283665))))
    )
    G = (2.0 * w + 3.0) * w * w - u2
    dG = 6.0 * w * (w + 1.0)
    den = dG * dG - 0.5 * G * (12.0 * w + 6.0)
    step = G * dG / den
    return 0.5 + (w - step if den > 0.0 else w)  # den = 0 only at x = -1 (w = 0)


@_inline
def _newton(x: float, a: float, b: float, c: float) -> float:
    """One Newton step on x^3 + a x^2 + b x + c."""
    f = ((x + a) * x + b) * x + c
    df = (3.0 * x + 2.0 * a) * x + b
    step = f / df
    return x - step if abs(df) > 1e-300 else x


@_inline
def _cubic_trig(a: float, b: float, c: float) -> tuple[float, bool]:
    """(largest root, one real root) of x^3 + a x^2 + b x + c by the trigonometric form
    (three real roots) and one Newton step; when the flag is set (one real root, D > 0)
    the value is meaningless and :func:`_cubic_cardano` applies."""
    third = 1.0 / 3.0  # products instead of divisions: the Newton step absorbs the rounding
    a3 = a * third
    P3 = (b - a * a3) * third
    Qh = (2.0 * a3 * a3 * a3 - a3 * b + c) / 2.0
    m2 = 0.0 if -P3 < 0.0 else -P3
    m = np.sqrt(m2)
    arg = -Qh / (m2 * m)
    arg = arg if m > 0 else 0.0
    arg = -1.0 if arg < -1.0 else (1.0 if arg > 1.0 else arg)
    x = 2.0 * m * _cos_acos_third(arg) - a3
    return _newton(x, a, b, c), Qh * Qh + P3 * P3 * P3 > 0


@_scalar
def _cubic_cardano(a: float, b: float, c: float) -> float:
    """The real root of x^3 + a x^2 + b x + c when it has one (Cardano), one Newton step."""
    third = 1.0 / 3.0
    a3 = a * third
    P3 = (b - a * a3) * third
    Qh = (2.0 * a3 * a3 * a3 - a3 * b + c) / 2.0
    sd = np.sqrt(Qh * Qh + P3 * P3 * P3)
    return _newton(np.cbrt(-Qh + sd) + np.cbrt(-Qh - sd) - a3, a, b, c)


@_scalar
def _cubic_root(a: float, b: float, c: float) -> float:
    """Largest real root of x^3 + a x^2 + b x + c: trigonometric form when the three roots
    are real, Cardano's when one is, then one Newton step."""
    x, one = _cubic_trig(a, b, c)
    return _cubic_cardano(a, b, c) if one else x


@_inline
def _module_cubic(b: float, p: float, l: float, r: float) -> tuple[float, float, float, float]:
    """Coefficients (k2, k1, k0) of the cubic (5.7) in U = y^2, (5.8)-(5.10), and l^2 + r^2."""
    q = l * l + r * r
    k2 = 2 * b * b + 2 * p * p - q  # (5.8)
    k1 = ((b + p) * (b + p) - q / 2) * ((b - p) * (b - p) - q / 2)  # (5.9)
    d = (l + r) * (l - r)
    k0 = b * b * (d * d) / 4  # (5.10)
    return k2, k1, k0, q


@_inline
def _module_pose(
    b: float, p: float, l: float, r: float, q: float, U: float
) -> tuple[float, float, float, bool]:
    """(sin phi, cos phi, y, real) from the root U = y^2 of (5.7): (5.5), (5.6), (5.11);
    sin and cos normalised (they are a unit pair up to rounding when the solution is real)."""
    bp = max(b, p)
    scale = max(bp, 1.0)
    real = U >= -1e-9 * (scale * scale + q)
    U = 0.0 if U < 0.0 else U
    y = np.sqrt(U)
    cos = (2 * U + 2 * b * b + 2 * p * p - q) / (4 * b * p)  # (5.5)
    s2 = 1 - cos * cos
    s_small = np.sqrt(0.0 if s2 < 0.0 else s2)
    s_eq = (r * r - l * l) / (4 * y * p)  # (5.6)
    sin = s_small if y <= 1e-12 * bp else s_eq
    real = real & (abs(cos) <= 1 + 1e-9)
    n = np.sqrt(sin * sin + cos * cos)
    inv = 1.0 / n
    sin, cos = (sin * inv, cos * inv) if n > 0.0 else (0.0, 1.0)
    return sin, cos, y, real


@_inline
def _module_trig(b: float, p: float, l: float, r: float) -> tuple[float, float, float, bool, bool]:
    """:func:`_module` with the trigonometric cubic only (vectorisable); the last flag marks
    the samples (one real root of (5.7)) that :func:`_module` must redo."""
    k2, k1, k0, q = _module_cubic(b, p, l, r)
    U, one = _cubic_trig(k2, k1, k0)
    sin, cos, y, real = _module_pose(b, p, l, r, q, U)
    return sin, cos, y, real, one


@_scalar
def _module(b: float, p: float, l: float, r: float) -> tuple[float, float, float, bool]:
    """(sin phi, cos phi, y, real) of the H+ solution of a symmetric module (5.5)-(5.12),
    the same branch as :func:`kinematics.hyrecro.module_forward`."""
    k2, k1, k0, q = _module_cubic(b, p, l, r)
    return _module_pose(b, p, l, r, q, _cubic_root(k2, k1, k0))


# ----------------------------------------------------------------------------- sin, cos

# fdlibm's argument reduction (pi/2 in 33 + 33 + 53 bits) and kernels k_sin.c / k_cos.c
# (Sun Microsystems 1993, "permission to use, copy, modify, and distribute this software is
# freely granted, provided that this notice is preserved").
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1, _PIO2_2, _PIO2_2T = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624879595063154e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_SINCOS_MAX = 8e5  # |x| up to which fn * _PIO2_1 is exact (fn < 2^20)


@_inline
def _sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for |x| <= _SINCOS_MAX, within 1 ulp (libm: 0.5 ulp); branch-free, so
    the hip-angle loop of the actuated kernel is vectorised (libm's sincos: ~25 ns a call
    on the benchmark machine, ~4 ns here). Larger |x| (or nan): use np.sin, np.cos."""
    fn = np.floor(x * _INVPIO2 + 0.5)  # x = fn pi/2 + y0 + y1, |y0| <= pi/4
    t = x - fn * _PIO2_1
    w = fn * _PIO2_2
    r = t - w
    w = fn * _PIO2_2T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    z = y0 * y0
    v = z * y0
    rs = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S1)
    rc = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    qx = min(0.25 * z, 0.28125)
    qx = (qx + 2097152.0) - 2097152.0 if abs(y0) >= 0.3 else 0.0  # few bits: 1 - qx is exact
    c = (1.0 - qx) - ((0.5 * z - qx) - (z * rc - y0 * y1))
    k = fn - 4.0 * np.floor(0.25 * fn)  # quadrant 0, 1, 2, 3
    odd = (k == 1.0) | (k == 3.0)
    sn, cs = (c, s) if odd else (s, c)
    sn = -sn if k >= 2.0 else sn
    cs = -cs if (k == 1.0) | (k == 2.0) else cs
    return sn, cs


# ----------------------------------------------------------------------------- chain


@_inline
def _dot(A: tuple, i: int, B: tuple, j: int, si: int, sj: int) -> float:
    """sum_k A[i + si k] B[j + sj k]: a row (s = 1, start 3 r) or column (s = 3) product."""
    return A[i] * B[j] + A[i + si] * B[j + sj] + A[i + 2 * si] * B[j + 2 * sj]


@_inline
def _mul_t(A: tuple, B: tuple) -> tuple:
    """A @ B^T."""
    return (
        _dot(A, 0, B, 0, 1, 1), _dot(A, 0, B, 3, 1, 1), _dot(A, 0, B, 6, 1, 1),
        _dot(A, 3, B, 0, 1, 1), _dot(A, 3, B, 3, 1, 1), _dot(A, 3, B, 6, 1, 1),
        _dot(A, 6, B, 0, 1, 1), _dot(A, 6, B, 3, 1, 1), _dot(A, 6, B, 6, 1, 1),
    )  # fmt: skip


@_inline
def _t_mul(A: tuple, B: tuple) -> tuple:
    """A^T @ B."""
    return (
        _dot(A, 0, B, 0, 3, 3), _dot(A, 0, B, 1, 3, 3), _dot(A, 0, B, 2, 3, 3),
        _dot(A, 1, B, 0, 3, 3), _dot(A, 1, B, 1, 3, 3), _dot(A, 1, B, 2, 3, 3),
        _dot(A, 2, B, 0, 3, 3), _dot(A, 2, B, 1, 3, 3), _dot(A, 2, B, 2, 3, 3),
    )  # fmt: skip


@_inline
def _apply(A: tuple, v: tuple) -> tuple:
    """A @ v."""
    return (_dot(A, 0, v, 0, 1, 1), _dot(A, 3, v, 0, 1, 1), _dot(A, 6, v, 0, 1, 1))


@_inline
def _R_hip(cj: float, sj: float, ct: float, st: float) -> tuple:
    """Rotation of T_{H_j/j} (5.43) from cos, sin of phi_1j - phi_2j and of theta_j."""
    return (ct * cj, sj, st * cj, -ct * sj, cj, -st * sj, -st, 0.0, ct)


@_inline
def _foot_b(t: float, sA: float, cA: float, RA: tuple, yA: float, sB: float, cB: float, RB: tuple, yB: float):
    """Position and rotation R_{B/A} of foot B in foot A, (5.18) and (6.2)-(6.3):
    T_{B/A} = T_{H_A/A} Trans(t, 0, 0) T_{H_B/B}^-1 with T_{H_j/j} of (5.43) (rotation
    ``Rj``, translation y_j (sin phi_1j, cos phi_1j, 0) from ``sj``, ``cj``, ``yj``)."""
    pBx, pBy = yB * sB, yB * cB
    w = (
        t - (RB[0] * pBx + RB[3] * pBy),
        -(RB[1] * pBx + RB[4] * pBy),
        -(RB[2] * pBx + RB[5] * pBy),
    )
    pos = _apply(RA, w)
    return (pos[0] + yA * sA, pos[1] + yA * cA, pos[2]), _mul_t(RA, RB)


@_scalar
def _foot_b_angles(t, p1A, p2A, yA, p1B, p2B, yB, thA, thB):
    """:func:`_foot_b` from the intermediate coordinates; also returns sin, cos of phi_1A and
    phi_1B for :func:`_legs_collide`."""
    sA, cA, sB, cB = np.sin(p1A), np.cos(p1A), np.sin(p1B), np.cos(p1B)
    RA = _R_hip(np.cos(p1A - p2A), np.sin(p1A - p2A), np.cos(thA), np.sin(thA))
    RB = _R_hip(np.cos(p1B - p2B), np.sin(p1B - p2B), np.cos(thB), np.sin(thB))
    pos, R = _foot_b(t, sA, cA, RA, yA, sB, cB, RB, yB)
    return pos, R, sA, cA, sB, cB


# ----------------------------------------------------------------------------- collisions


@_inline
def _near(d: tuple, a: tuple, b: tuple) -> bool:
    """Bounding spheres of two boxes (half sizes ``a``, ``b``, centres ``d`` apart) meet."""
    rA = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    rB = np.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
    return d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= (rA + rB) * (rA + rB)


@_inline
def _face_separated(T: tuple, R: tuple, a: tuple, b: tuple) -> bool:
    """One of the six face axes of :func:`_sat` separates the boxes; all six are evaluated
    (no branches: the outcome is data-dependent, mispredicted jumps cost more)."""
    eps = 1e-9
    E00, E01, E02 = abs(R[0]) + eps, abs(R[1]) + eps, abs(R[2]) + eps
    E10, E11, E12 = abs(R[3]) + eps, abs(R[4]) + eps, abs(R[5]) + eps
    E20, E21, E22 = abs(R[6]) + eps, abs(R[7]) + eps, abs(R[8]) + eps
    return (
        (abs(T[0]) > a[0] + b[0] * E00 + b[1] * E01 + b[2] * E02)
        | (abs(T[1]) > a[1] + b[0] * E10 + b[1] * E11 + b[2] * E12)
        | (abs(T[2]) > a[2] + b[0] * E20 + b[1] * E21 + b[2] * E22)
        | (abs(T[0] * R[0] + T[1] * R[3] + T[2] * R[6]) > a[0] * E00 + a[1] * E10 + a[2] * E20 + b[0])
        | (abs(T[0] * R[1] + T[1] * R[4] + T[2] * R[7]) > a[0] * E01 + a[1] * E11 + a[2] * E21 + b[1])
        | (abs(T[0] * R[2] + T[1] * R[5] + T[2] * R[8]) > a[0] * E02 + a[1] * E12 + a[2] * E22 + b[2])
    )


@_scalar
def _sat(T: tuple, R: tuple, a: tuple, b: tuple) -> bool:
    """Box B (centre ``T``, axes the columns of ``R``, half sizes ``b``, all in the frame of
    box A) intersects box A (axis-aligned at the origin, half sizes ``a``): no separating
    axis among the 15 of Gottschalk's test (the 6 face axes, then the 9 edge-edge ones);
    |R| gets 1e-9 against parallel edges."""
    if _face_separated(T, R, a, b):
        return False
    eps = 1e-9
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            ra = a[i1] * (abs(R[3 * i2 + j]) + eps) + a[i2] * (abs(R[3 * i1 + j]) + eps)
            rb = b[j1] * (abs(R[3 * i + j2]) + eps) + b[j2] * (abs(R[3 * i + j1]) + eps)
            if abs(T[i2] * R[3 * i1 + j] - T[i1] * R[3 * i2 + j]) > ra + rb:
                return False
    return True


@_scalar
def _obb_overlap(cA: tuple, A: tuple, a: tuple, cB: tuple, B: tuple, b: tuple) -> bool:
    """Oriented boxes intersect: centres, axes = columns of the rotations, half sizes
    (bounding spheres, then :func:`_sat` on R = A^T B, T = A^T (cB - cA))."""
    d = (cB[0] - cA[0], cB[1] - cA[1], cB[2] - cA[2])
    if not _near(d, a, b):
        return False
    T = (_dot(A, 0, d, 0, 3, 1), _dot(A, 1, d, 0, 3, 1), _dot(A, 2, d, 0, 3, 1))
    return _sat(T, _t_mul(A, B), a, b)


@_inline
def _rz_t(c: float, s: float, v: tuple) -> tuple:
    """F^T v for F = T_F_foot's rotation [[c, s, 0], [-s, c, 0], [0, 0, 1]] (5.14)."""
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


@_inline
def _rz_t_mul(c: float, s: float, M: tuple) -> tuple:
    """F^T M, F as in :func:`_rz_t`."""
    return (
        c * M[0] - s * M[3], c * M[1] - s * M[4], c * M[2] - s * M[5],
        s * M[0] + c * M[3], s * M[1] + c * M[4], s * M[2] + c * M[5],
        M[6], M[7], M[8],
    )  # fmt: skip


@_inline
def _mul_rz(M: tuple, c: float, s: float) -> tuple:
    """M F, F as in :func:`_rz_t`."""
    return (
        M[0] * c - M[1] * s, M[0] * s + M[1] * c, M[2],
        M[3] * c - M[4] * s, M[3] * s + M[4] * c, M[5],
        M[6] * c - M[7] * s, M[6] * s + M[7] * c, M[8],
    )  # fmt: skip


@_inline
def _leg_boxes(sA, cA, yA, sB, cB, yB, pos, R, fc, hx, hz, cl):
    """The leg boxes of :func:`_legs_collide` in the frame of foot A: centres of body A,
    body B and foot B, half sizes of the bodies, rotation of body B (foot A is axis-aligned
    at (0, fc, 0), body A rotated by F_A (5.14), foot B by ``R``)."""
    mA, mB = 0.5 * (yA + cl), 0.5 * (yB + cl)  # body centres: (y_j + c) / 2 along the core link
    hyA, hyB = yA - cl, yB - cl
    hbA = (hx, 0.5 * (1e-9 if hyA < 1e-9 else hyA), hz)  # (a select: max() is a call)
    hbB = (hx, 0.5 * (1e-9 if hyB < 1e-9 else hyB), hz)
    cbA = (mA * sA, mA * cA, 0.0)
    cw = (
        R[0] * (mB * sB) + R[1] * (mB * cB),
        R[3] * (mB * sB) + R[4] * (mB * cB),
        R[6] * (mB * sB) + R[7] * (mB * cB),
    )
    cbB = (pos[0] + cw[0], pos[1] + cw[1], pos[2] + cw[2])
    cfB = (pos[0] + fc * R[1], pos[1] + fc * R[4], pos[2] + fc * R[7])
    return cbA, hbA, cbB, hbB, _mul_rz(R, cB, sB), cfB


@_scalar
def _legs_collide(sA, cA, yA, sB, cB, yB, pos, R, fc, f0, f1, f2, hx, hz, cl) -> bool:
    """A cuboid of leg A intersects one of leg B (6.5; the pairs of
    :data:`kinematics.hyrecro.collision.SELF_PAIRS`, cuboids of
    :func:`kinematics.hyrecro.collision.robot_cuboids`), all in the frame of foot A; ``sj``,
    ``cj``: sin, cos of phi_1j; foot B at ``pos`` with rotation ``R``; box dimensions of
    :func:`_box_args`. Leg body j is rotated by F_j (5.14) in foot j, the feet are boxes
    along their frames, so the products of :func:`_obb_overlap` reduce to rotations about z
    (the same sums without the zero terms)."""
    fh = (f0, f1, f2)
    cbA, hbA, cbB, hbB, RbB, cfB = _leg_boxes(sA, cA, yA, sB, cB, yB, pos, R, fc, hx, hz, cl)
    d = (cbB[0] - cbA[0], cbB[1] - cbA[1], cbB[2] - cbA[2])
    if _near(d, hbA, hbB) and _sat(_rz_t(cA, sA, d), _rz_t_mul(cA, sA, RbB), hbA, hbB):
        return True
    d = (cfB[0] - cbA[0], cfB[1] - cbA[1], cfB[2] - cbA[2])
    if _near(d, hbA, fh) and _sat(_rz_t(cA, sA, d), _rz_t_mul(cA, sA, R), hbA, fh):
        return True
    d = (cbB[0] - 0.0, cbB[1] - fc, cbB[2] - 0.0)
    if _near(d, fh, hbB) and _sat(d, RbB, fh, hbB):
        return True
    d = (cfB[0] - 0.0, cfB[1] - fc, cfB[2] - 0.0)
    return _near(d, fh, fh) and _sat(d, R, fh, fh)


@_inline
def _legs_may_collide(sA, cA, yA, sB, cB, yB, pos, R, fc, f0, f1, f2, hx, hz, cl) -> bool:
    """False where :func:`_legs_collide` is certainly False: every pair is separated by its
    bounding spheres or a face axis. Branch-free (vectorised), so the per-sample test runs
    only for the few samples left."""
    fh = (f0, f1, f2)
    cbA, hbA, cbB, hbB, RbB, cfB = _leg_boxes(sA, cA, yA, sB, cB, yB, pos, R, fc, hx, hz, cl)
    d1 = (cbB[0] - cbA[0], cbB[1] - cbA[1], cbB[2] - cbA[2])
    d2 = (cfB[0] - cbA[0], cfB[1] - cbA[1], cfB[2] - cbA[2])
    d3 = (cbB[0] - 0.0, cbB[1] - fc, cbB[2] - 0.0)
    d4 = (cfB[0] - 0.0, cfB[1] - fc, cfB[2] - 0.0)
    return (
        (_near(d1, hbA, hbB) & (not _face_separated(_rz_t(cA, sA, d1), _rz_t_mul(cA, sA, RbB), hbA, hbB)))
        | (_near(d2, hbA, fh) & (not _face_separated(_rz_t(cA, sA, d2), _rz_t_mul(cA, sA, R), hbA, fh)))
        | (_near(d3, fh, hbB) & (not _face_separated(d3, RbB, fh, hbB)))
        | (_near(d4, fh, fh) & (not _face_separated(d4, R, fh, fh)))
    )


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


def _box_args(g: Geometry) -> tuple[float, ...]:
    """(foot_c, foot half sizes x3, body half x, body half z, clearance) for the kernels."""
    bx = _boxes(g)
    return (bx.foot_c, *bx.foot_h, bx.body_hx, bx.body_hz, bx.clearance)


# ----------------------------------------------------------------------------- kernels

_BLOCK = 256  # samples per block of the block kernels (their buffers stay in L1)


@_kernel
def _cubic_kernel(a, b, c, x):
    for i in numba.prange(x.shape[0]):
        x[i] = _cubic_root(a[i], b[i], c[i])


@_kernel
def _module_kernel(b, p, l, r, phi, y, real):
    n = l.shape[0]
    for blk in numba.prange((n + _BLOCK - 1) // _BLOCK):
        i0, i1 = blk * _BLOCK, min(n, (blk + 1) * _BLOCK)
        s, c = np.empty(i1 - i0), np.empty(i1 - i0)
        _modules(b, p, l[i0:i1], r[i0:i1], s, c, y[i0:i1], real[i0:i1])
        for j in range(i1 - i0):
            phi[i0 + j] = np.arctan2(s[j], c[j])


@_kernel
def _foot_b_kernel(t, v, pos, R):
    for i in numba.prange(v.shape[0]):
        x, Ri, _, _, _, _ = _foot_b_angles(
            t, v[i, 0], v[i, 1], v[i, 2], v[i, 3], v[i, 4], v[i, 5], v[i, 6], v[i, 7]
        )
        for k in range(3):
            pos[i, k] = x[k]
            for m in range(3):
                R[i, k, m] = Ri[3 * k + m]


@_kernel
def _obb_kernel(cA, RA, hA, cB, RB, hB, out):
    for i in numba.prange(out.shape[0]):
        A, B = RA[i], RB[i]
        out[i] = _obb_overlap(
            (cA[i, 0], cA[i, 1], cA[i, 2]),
            (A[0, 0], A[0, 1], A[0, 2], A[1, 0], A[1, 1], A[1, 2], A[2, 0], A[2, 1], A[2, 2]),
            (hA[i, 0], hA[i, 1], hA[i, 2]),
            (cB[i, 0], cB[i, 1], cB[i, 2]),
            (B[0, 0], B[0, 1], B[0, 2], B[1, 0], B[1, 1], B[1, 2], B[2, 0], B[2, 1], B[2, 2]),
            (hB[i, 0], hB[i, 1], hB[i, 2]),
        )


@_scalar
def _modules(b: float, p: float, l: np.ndarray, r: np.ndarray, s, c, y, real) -> None:
    """Modules with lengths ``l``, ``r`` ``(n,)``: sin phi, cos phi, y and real into ``s``,
    ``c``, ``y``, ``real``; a SIMD loop of :func:`_module_trig`, then :func:`_module` for the
    rare modules whose cubic (5.7) has one real root."""
    one = np.empty(l.shape[0], dtype=np.bool_)
    for j in range(l.shape[0]):
        s[j], c[j], y[j], real[j], one[j] = _module_trig(b, p, l[j], r[j])
    for j in range(l.shape[0]):
        if one[j]:
            s[j], c[j], y[j], real[j] = _module(b, p, l[j], r[j])


@_scalar
def _sincos_rows(x: np.ndarray, s: np.ndarray, c: np.ndarray) -> None:
    """sin and cos of ``x`` ``(n,)`` into ``s``, ``c``: a SIMD loop of :func:`_sincos`, libm
    beyond its range."""
    for j in range(x.shape[0]):
        s[j], c[j] = _sincos(x[j])
    for j in range(x.shape[0]):
        if not abs(x[j]) <= _SINCOS_MAX:
            s[j], c[j] = np.sin(x[j]), np.cos(x[j])


@_inline
def _foot_b_column(t: float, h: float, v: np.ndarray, j: int):
    """Foot B (:func:`_foot_b`) of sample ``j`` of a block of the actuated kernel: ``v``
    ``(16, m)`` holds sin phi, cos phi, y of the modules 1A, 2A, 1B, 2B and sin, cos of
    thetaA, thetaB. Also returns sin, cos of phi_1A, phi_1B, y_A, y_B and cos, sin of
    Phi_A = phi_1A - phi_2A and Phi_B."""
    s1A, c1A, y1A, s2A, c2A, y2A = v[0, j], v[1, j], v[2, j], v[3, j], v[4, j], v[5, j]
    s1B, c1B, y1B, s2B, c2B, y2B = v[6, j], v[7, j], v[8, j], v[9, j], v[10, j], v[11, j]
    cjA, sjA = c1A * c2A + s1A * s2A, s1A * c2A - c1A * s2A
    cjB, sjB = c1B * c2B + s1B * s2B, s1B * c2B - c1B * s2B
    yA, yB = y1A + y2A - h, y1B + y2B - h  # (5.12)
    RA, RB = _R_hip(cjA, sjA, v[13, j], v[12, j]), _R_hip(cjB, sjB, v[15, j], v[14, j])
    x, R = _foot_b(t, s1A, c1A, RA, yA, s1B, c1B, RB, yB)
    return x, R, (s1A, c1A, yA, s1B, c1B, yB), (cjA, sjA, cjB, sjB)


@_scalar
def _may_collide_rows(t, h, v, fc, f0, f1, f2, hx, hz, cl, may) -> None:
    """:func:`_legs_may_collide` for a block (``v`` as in :func:`_foot_b_column`), in a
    vectorised loop (it writes only ``may``: more output rows would defeat LLVM's alias
    checks)."""
    for j in range(v.shape[1]):
        x, R, (sA, cA, yA, sB, cB, yB), _ = _foot_b_column(t, h, v, j)
        may[j] = _legs_may_collide(sA, cA, yA, sB, cB, yB, x, R, fc, f0, f1, f2, hx, hz, cl)


@_scalar
def _finish_rows(
    i0, t, h, v, real, may, fc, f0, f1, f2, hx, hz, cl, collisions, narrow, eps, pos, valid
) -> None:
    """Samples ``i0 + j`` of a block of the actuated kernel, one at a time: foot B into
    ``pos``, validity (real modules, the inequalities (6.16) if ``narrow``, no collision:
    :func:`_legs_collide` where :func:`_legs_may_collide` left a doubt) into ``valid``."""
    for j in range(v.shape[1]):
        i = i0 + j
        x, R, (sA, cA, yA, sB, cB, yB), (cjA, sjA, cjB, sjB) = _foot_b_column(t, h, v, j)
        pos[i, 0], pos[i, 1], pos[i, 2] = x
        ok = real[0, j] and real[1, j] and real[2, j] and real[3, j]
        if narrow:
            ok = (
                ok
                and abs(v[13, j] * v[15, j] + v[12, j] * v[14, j] - 1) < eps[1]  # cos(thetaA - thetaB)
                and abs(sjA * cjB - cjA * sjB + 1) < eps[2]  # sin(Phi_A - Phi_B)
                and abs(x[2]) < eps[0]
            )
        if ok and collisions and may[j]:
            ok = not _legs_collide(sA, cA, yA, sB, cB, yB, x, R, fc, f0, f1, f2, hx, hz, cl)
        valid[i] = ok


@_kernel
def _actuated_kernel(q, b, p, t, h, fc, f0, f1, f2, hx, hz, cl, collisions, narrow, eps, pos, valid):
    """actuated_map and narrow_map (``narrow``: the inequalities (6.16) with ``eps``).

    Blocks of samples: the joints are copied into columns; the four modules, the hip angles
    and the interference pre-test of the block run in SIMD loops (:func:`_modules`,
    :func:`_sincos_rows`, :func:`_may_collide_rows`), then :func:`_finish_rows`."""
    n = q.shape[0]
    for blk in numba.prange((n + _BLOCK - 1) // _BLOCK):
        i0 = blk * _BLOCK
        m = min(_BLOCK, n - i0)
        qT = np.empty((10, m))
        for j in range(m):
            for k in range(10):
                qT[k, j] = q[i0 + j, k]
        v = np.empty((16, m))  # sin phi, cos phi, y of the modules 1A, 2A, 1B, 2B; sin, cos theta
        real = np.empty((4, m), dtype=np.bool_)
        for k in range(4):
            _modules(b, p, qT[2 * k], qT[2 * k + 1], v[3 * k], v[3 * k + 1], v[3 * k + 2], real[k])
        _sincos_rows(qT[8], v[12], v[13])
        _sincos_rows(qT[9], v[14], v[15])
        may = np.empty(m, dtype=np.bool_)
        if collisions:
            _may_collide_rows(t, h, v, fc, f0, f1, f2, hx, hz, cl, may)
        _finish_rows(i0, t, h, v, real, may, fc, f0, f1, f2, hx, hz, cl, collisions, narrow, eps, pos, valid)


@_kernel
def _frames_kernel(v, ok_in, t, fc, f0, f1, f2, hx, hz, cl, collisions, pos, valid):
    """Foot B for intermediate coordinates ``v`` = (phi1A, phi2A, yA, phi1B, phi2B, yB,
    thetaA, thetaB); ``valid`` = ``ok_in`` and (no collision)."""
    for i in numba.prange(v.shape[0]):
        yA, yB = v[i, 2], v[i, 5]
        x, R, sA, cA, sB, cB = _foot_b_angles(t, v[i, 0], v[i, 1], yA, v[i, 3], v[i, 4], yB, v[i, 6], v[i, 7])
        pos[i, 0], pos[i, 1], pos[i, 2] = x
        ok = ok_in[i]
        if ok and collisions:
            ok = not _legs_collide(sA, cA, yA, sB, cB, yB, x, R, fc, f0, f1, f2, hx, hz, cl)
        valid[i] = ok


def _flat(*xs: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Broadcast ``xs`` and return the common shape and contiguous float64 copies, raveled."""
    arrs = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in xs))
    return arrs[0].shape, [np.ascontiguousarray(a).ravel() for a in arrs]


def _samples(q: np.ndarray, n: int, name: str = "q") -> np.ndarray:
    q = np.ascontiguousarray(q, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != n:
        raise ValueError(f"{name} must have shape (N, {n}), got {q.shape}")
    return q


# ----------------------------------------------------------------------------- public


def cubic_largest_real_root(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Largest real root of x^3 + a x^2 + b x + c (closed form, then one Newton step);
    arrays broadcast together."""
    shape, (a, b, c) = _flat(a, b, c)
    x = np.empty(a.shape[0])
    _cubic_kernel(a, b, c, x)
    return x.reshape(shape)


def module_h_plus(b: float, p: float, l: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
    """H+ solution (phi, y, real) of symmetric modules with lengths ``l``, ``r`` ``(N,)``
    (5.5)-(5.12): the same branch as :func:`kinematics.hyrecro.module_forward`."""
    shape, (l, r) = _flat(l, r)
    phi, y, real = np.empty(l.shape[0]), np.empty(l.shape[0]), np.empty(l.shape[0], dtype=bool)
    _module_kernel(float(b), float(p), l, r, phi, y, real)
    return phi.reshape(shape), y.reshape(shape), real.reshape(shape)


def foot_b(g: Geometry, p1A, p2A, yA, p1B, p2B, yB, thA, thB) -> tuple[np.ndarray, np.ndarray]:
    """Position ``(N, 3)`` and rotation ``(N, 3, 3)`` of foot B in foot A, (5.18) and
    (6.2)-(6.3): T_{B/A} = T_{H_A/A} Trans(t, 0, 0) T_{H_B/B}^-1 with T_{H_j/j} of (5.43).
    The intermediate coordinates are ``(N,)`` arrays (or scalars; they broadcast)."""
    shape, cols = _flat(p1A, p2A, yA, p1B, p2B, yB, thA, thB)
    v = np.stack(cols, -1)
    pos, R = np.empty((v.shape[0], 3)), np.empty((v.shape[0], 3, 3))
    _foot_b_kernel(float(g[4]), v, pos, R)
    return pos.reshape(*shape, 3), R.reshape(*shape, 3, 3)


def obb_overlap(
    cA: np.ndarray, RA: np.ndarray, hA: np.ndarray, cB: np.ndarray, RB: np.ndarray, hB: np.ndarray
) -> np.ndarray:
    """bool ``(N,)``: oriented boxes intersect (15-axis separating axis theorem, Gottschalk).
    Centres ``(N, 3)``, axes as columns of ``(N, 3, 3)``, half sizes ``(N, 3)``."""
    n = np.broadcast_shapes(
        *(np.shape(x)[:-1] for x in (cA, hA, cB, hB)), *(np.shape(x)[:-2] for x in (RA, RB))
    )

    def arr(x: np.ndarray, tail: tuple[int, ...]) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=np.float64), (*n, *tail)))

    cA, hA, cB, hB = (arr(x, (3,)).reshape(-1, 3) for x in (cA, hA, cB, hB))
    RA, RB = (arr(x, (3, 3)).reshape(-1, 3, 3) for x in (RA, RB))
    out = np.empty(cA.shape[0], dtype=bool)
    _obb_kernel(cA, RA, hA, cB, RB, hB, out)
    return out.reshape(n)


# ----------------------------------------------------------------------------- maps


def actuated_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Reachable workspace by actuated joints ``q (N, 10)`` (6.5.1): foot B positions
    ``(N, 3)`` and validity ``(N,)`` (H+ real in every module, legs not interfering)."""
    return _actuated(g, q, collisions, None)


def _actuated(
    g: Geometry, q: np.ndarray, collisions: bool, eps: tuple[float, float, float] | None
) -> tuple[np.ndarray, np.ndarray]:
    q = _samples(q, 10)
    b, p, _, _, t, h = (float(x) for x in g)
    pos, valid = np.empty((q.shape[0], 3)), np.empty(q.shape[0], dtype=bool)
    e = np.zeros(3) if eps is None else np.asarray(eps, dtype=np.float64)
    boxes = _box_args(g)
    _actuated_kernel(q, b, p, t, h, *boxes, bool(collisions), eps is not None, e, pos, valid)
    return pos, valid


def _frames(
    g: Geometry, v: list[np.ndarray], ok: np.ndarray, collisions: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Foot B positions and validity (``ok`` and no interference) from the intermediate
    coordinates ``v`` = [phi1A, phi2A, yA, phi1B, phi2B, yB, thetaA, thetaB]."""
    v = np.stack(v, -1).astype(np.float64, copy=False)
    pos, valid = np.empty((v.shape[0], 3)), np.empty(v.shape[0], dtype=bool)
    _frames_kernel(v, ok, float(g[4]), *_box_args(g), bool(collisions), pos, valid)
    return pos, valid


def intermediate_bounds(g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Limits of the ``intermediate`` parametrisation (module docstring)."""
    pm = K.phi_limit(g)
    lo = np.array([-pm] * 4 + [0.0, 0.0, -np.pi, -np.pi])
    hi = np.array([pm] * 4 + [1.0, 1.0, np.pi, np.pi])
    return lo, hi


def intermediate_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Reachable workspace by intermediate coordinates (Algorithm 2, 6.2): ``q (N, 8)``."""
    h = g[5]
    p1A, p2A, p1B, p2B, sA, sB, thA, thB = _samples(q, 8).T
    ys = []
    for p1, p2, s in ((p1A, p2A, sA), (p1B, p2B, sB)):
        lo1, hi1 = K.y_bounds(g, p1)
        lo2, hi2 = K.y_bounds(g, p2)
        lo, hi = lo1 + lo2 - h, hi1 + hi2 - h  # (6.6)
        ys.append(lo + s * (hi - lo))
    yA, yB = ys
    ok = np.ones(p1A.shape[0], dtype=bool)
    return _frames(g, [p1A, p2A, yA, p1B, p2B, yB, thA, thB], ok, collisions)


def planar_map(g: Geometry, q: np.ndarray, collisions: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Planar constant-orientation workspace of 6.5.2.2 by solving q_dep from q_ind
    ``(N, 7)`` = :data:`PLANAR_Q`: points ``(N, 2, 2)`` (x, y of foot B for theta_A = theta_B
    = 0 and = pi) and validity ``(N, 2)`` (r1A within limits, modules in WS_pm, no
    interference)."""
    b, p, rho0, drho, _, h = g
    l1A, l2A, r2A, l1B, r1B, l2B, r2B = _samples(q, 7).T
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
        th = np.full(p1A.shape[0], theta)
        pos, ok = _frames(g, [p1A, p2A, yA, p1B, p2B, yB, th, th], valid, collisions)
        pts.append(pos[:, :2])
        oks.append(ok)
    return np.stack(pts, 1), np.stack(oks, 1)


def narrow_map(
    g: Geometry, q: np.ndarray, eps: tuple[float, float, float] = (0.5, 0.05, 0.001), collisions: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """The same workspace by the narrow inequalities (6.16) on actuated ``q (N, 10)``:
    |z| < eps1, |cos(thetaA - thetaB) - 1| < eps2, |sin(Phi_A - Phi_B) + 1| < eps3.
    Returns foot B positions ``(N, 3)`` and validity ``(N,)``."""
    return _actuated(g, q, collisions, eps)
