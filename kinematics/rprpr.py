"""Analytic 2RPR-PR parallel mechanism (thesis ch. 3, fig. 3.1b; the leg module of HyReCRo).

Frames and units: the base frame has +x along the base, +y along the passive prismatic guide.
Base joints A1 = (a1, 0), A2 = (a2, 0); the platform centre slides along the y axis at (0, y)
and turns by ``phi`` (rad); platform joints B1 = (b1 cos phi, y + b1 sin phi) and
B2 = (-b2 cos phi, y - b2 sin phi). Actuated lengths l1 = |A1 B1|, l2 = |A2 B2| (eqs. 3.1-3.2).
Lengths are in the units of the geometry (arbitrary units for the thesis example, cm for
HyReCRo).

Geometry is passed as the 4-tuple ``g = (a1, a2, b1, b2)`` of floats with b1, b2 > 0 and
a1 != a2 (thesis 3.1.1); the caller validates it (``robots.rprpr``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative tolerance under which two roots of P(psi) are treated as one multiple root.
ROOT_MERGE_TOL = 1e-6
#: A root within this of +-1 is exactly +-1 (only rounding-level, so simple roots near +-1 keep
#: their digits; merged double roots at +-1 are exact to ~eps and get snapped).
SNAP_TOL = 1e-12
#: Relative tolerance under which two FK solutions count as the same (multiplicity).
SOLUTION_MERGE_TOL = 1e-6
#: Imaginary parts below this (relative to the geometry scale) count as real.
REAL_TOL = 1e-9


@dataclass(frozen=True)
class RPRPRForward:
    """All six FK solutions of a batch of joint pairs.

    ``phi``, ``y``: complex ``(*batch, 6)``; ``real``: bool ``(*batch, 6)``;
    ``multiplicity``: int ``(*batch, 6)`` (how many of the six coincide with this one);
    ``psi``: complex ``(*batch, 3)``, the roots of the characteristic polynomial (3.3).
    Solutions ``2k`` and ``2k + 1`` come from root ``psi[k]`` as ``phi+`` and ``phi-`` (3.8).
    """

    phi: np.ndarray
    y: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    psi: np.ndarray


def characteristic_polynomial(g: tuple[float, float, float, float], l: np.ndarray) -> np.ndarray:
    """Coefficients ``(p3, p2, p1, p0)`` of P(psi), eqs. (3.3)-(3.7); shape ``(*batch, 4)``.

    ``l`` is ``(*batch, 2)`` = (l1, l2); s_i = a_i^2 + b_i^2 - l_i^2.
    """
    a1, a2, b1, b2 = g
    s1 = a1**2 + b1**2 - l[..., 0] ** 2
    s2 = a2**2 + b2**2 - l[..., 1] ** 2
    p3 = np.full_like(s1, 8 * b1 * b2 * (a2 - a1) * (b1 + b2))  # (3.4)
    p2 = 4 * ((b1 + b2) * (b1 * s2 + b2 * s1) - (a1 * b1 + a2 * b2) ** 2)  # (3.5)
    p1 = 4 * (s1 - s2) * (a1 * b1 + a2 * b2) - p3  # (3.6)
    p0 = -4 * (b1 + b2) * (b1 * s2 + b2 * s1) - (s1 - s2) ** 2  # (3.7)
    return np.stack([p3, p2, p1, p0], axis=-1)


def cubic_roots(p: np.ndarray) -> np.ndarray:
    """The three complex roots of ``p[...,0] x^3 + ... + p[...,3]`` (``p3 != 0``), batched.

    Eigenvalues of the companion matrix, then clusters of roots closer than
    ``ROOT_MERGE_TOL`` (relative) are replaced by their mean: a double root perturbed by
    rounding splits by ~sqrt(eps) but the mean of the pair is exact to ~eps, which is what
    makes the quadruple solutions at lambda_pi and lambda_0 come out as one point.
    """
    c = p[..., 1:] / p[..., :1]
    comp = np.zeros((*p.shape[:-1], 3, 3))
    comp[..., 0, :] = -c
    comp[..., 1, 0] = 1.0
    comp[..., 2, 1] = 1.0
    r = np.linalg.eigvals(comp).astype(complex)
    scale = np.maximum(1.0, np.abs(r))
    d01 = np.abs(r[..., 0] - r[..., 1]) <= ROOT_MERGE_TOL * np.maximum(scale[..., 0], scale[..., 1])
    d02 = np.abs(r[..., 0] - r[..., 2]) <= ROOT_MERGE_TOL * np.maximum(scale[..., 0], scale[..., 2])
    d12 = np.abs(r[..., 1] - r[..., 2]) <= ROOT_MERGE_TOL * np.maximum(scale[..., 1], scale[..., 2])
    triple = (d01 & d02) | (d01 & d12) | (d02 & d12)
    out = r.copy()
    mean3 = r.mean(axis=-1)
    out[triple] = mean3[triple, None]
    for (i, j), m in (((0, 1), d01), ((0, 2), d02), ((1, 2), d12)):
        pair = m & ~triple
        mean2 = 0.5 * (r[..., i] + r[..., j])
        out[..., i] = np.where(pair, mean2, out[..., i])
        out[..., j] = np.where(pair, mean2, out[..., j])
    # A root within rounding of +-1 is exactly +-1 (the pi- and 0-hyperbolas, 3.1.1.2-3).
    for target in (-1.0, 1.0):
        near = np.abs(out - target) <= SNAP_TOL
        out = np.where(near, target + 0j, out)
    return out


def complex_acos(psi: np.ndarray) -> np.ndarray:
    """phi = acos(psi) for complex psi, eq. (3.26): arg(w) - i ln|w|, w = psi + i sqrt(1-psi^2)."""
    w = psi + 1j * np.sqrt(1 - psi.astype(complex) ** 2)
    return np.angle(w) - 1j * np.log(np.abs(w))


def forward(g: tuple[float, float, float, float], l: np.ndarray) -> RPRPRForward:
    """FK: all six solutions (phi, y) for joints ``l`` shaped ``(*batch, 2)``, thesis 3.1.1.

    For each root psi of (3.3), phi+- = +-acos(psi) (3.8, 3.26). y satisfies both (3.13),
    i.e. y^2 = R(psi) of (3.14), and the linear equation (3.1)-(3.2) whose solution is (3.9).
    Using y = +-sqrt(R(psi)) with the sign chosen by (3.9)'s residual is exact even where
    sin(phi) = 0, the special cases psi = -1 (3.15) and psi = 1 (3.19); y(phi-) = -y(phi+).
    """
    a1, a2, b1, b2 = g
    l = np.asarray(l, dtype=float)
    psi = cubic_roots(characteristic_polynomial(g, l))  # (*batch, 3)
    s1 = (a1**2 + b1**2 - l[..., 0] ** 2)[..., None]
    s2 = (a2**2 + b2**2 - l[..., 1] ** 2)[..., None]
    phi_p = complex_acos(psi)
    radicand = (2 * b1 * b2 * (a1 - a2) * psi - b1 * s2 - b2 * s1) / (b1 + b2)  # (3.14)
    scale2 = max(abs(a1), abs(a2), b1, b2) ** 2
    radicand = np.where(np.abs(radicand) <= 1e-13 * scale2, 0.0, radicand)  # y = 0 at lambda
    y_abs = np.sqrt(radicand.astype(complex))
    sin_p = np.sin(phi_p)
    rhs = s2 - s1 + 2 * (a1 * b1 + a2 * b2) * psi  # (3.9) numerator
    lhs_scale = 2 * (b1 + b2) * sin_p
    res_plus = np.abs(lhs_scale * y_abs - rhs)
    res_minus = np.abs(-lhs_scale * y_abs - rhs)
    y_p = np.where(res_minus < res_plus, -y_abs, y_abs)
    phi = np.stack([phi_p, -phi_p], axis=-1).reshape(*psi.shape[:-1], 6)
    y = np.stack([y_p, -y_p], axis=-1).reshape(*psi.shape[:-1], 6)
    scale = max(abs(a1), abs(a2), b1, b2)
    real = (np.abs(phi.imag) <= REAL_TOL) & (np.abs(y.imag) <= REAL_TOL * scale)
    phi = np.where(real, phi.real + 0j, phi)
    y = np.where(real, y.real + 0j, y)
    return RPRPRForward(phi=phi, y=y, real=real, multiplicity=_multiplicity(phi, y, scale), psi=psi)


def _multiplicity(phi: np.ndarray, y: np.ndarray, scale: float) -> np.ndarray:
    """Count, for each of the six solutions, how many solutions coincide with it."""
    f = np.stack([np.cos(phi.real), np.sin(phi.real), phi.imag, y.real / scale, y.imag / scale], axis=-1)
    i, j = np.triu_indices(6, k=1)
    close = np.sum((f[..., i, :] - f[..., j, :]) ** 2, axis=-1) <= SOLUTION_MERGE_TOL**2
    count = np.ones(phi.shape, dtype=int)
    for k in range(6):
        count[..., k] += close[..., (i == k) | (j == k)].sum(axis=-1)
    return count


def inverse(g: tuple[float, float, float, float], pose: np.ndarray) -> np.ndarray:
    """IK, eqs. (3.1)-(3.2): joints ``(*batch, 2)`` = (l1, l2) for ``pose`` = (phi, y).

    Each leg has one positive length, so there is a single working mode.
    """
    a1, a2, b1, b2 = g
    phi, y = pose[..., 0], pose[..., 1]
    c, s = np.cos(phi), np.sin(phi)
    l1 = np.hypot(b1 * c - a1, y + b1 * s)
    l2 = np.hypot(-b2 * c - a2, y - b2 * s)
    return np.stack([l1, l2], axis=-1)


def constraint_residuals(g: tuple[float, float, float, float], l: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """LHS - RHS of (3.1) and (3.2), complex-safe; shape ``(*batch, 2)``."""
    a1, a2, b1, b2 = g
    phi, y = pose[..., 0], pose[..., 1]
    c, s = np.cos(phi), np.sin(phi)
    r1 = (b1 * c - a1) ** 2 + (y + b1 * s) ** 2 - l[..., 0] ** 2
    r2 = (-b2 * c - a2) ** 2 + (y - b2 * s) ** 2 - l[..., 1] ** 2
    return np.stack([r1, r2], axis=-1)


def det_jpose(g: tuple[float, float, float, float], pose: np.ndarray) -> np.ndarray:
    """det(J_pose), eq. (3.23): zero at parallel singularities. Shape ``(*batch,)``."""
    a1, a2, b1, b2 = g
    phi, y = pose[..., 0], pose[..., 1]
    c, s = np.cos(phi), np.sin(phi)
    return 4 * (y**2 * (b1 + b2) * c + b1 * b2 * (a2 - a1) * s**2 + y * (a1 * b1 + a2 * b2) * s)


def singularity_branches(g: tuple[float, float, float, float], n: int = 721) -> list[np.ndarray]:
    """The parallel-singularity locus (3.23) as polylines in the (phi, y) plane.

    Sweeps phi over [-pi, pi] and solves the quadratic in y (thesis 3.1.2): A y^2 + B y + C = 0,
    A = (b1 + b2) cos phi, B = (a1 b1 + a2 b2) sin phi, C = b1 b2 (a2 - a1) sin^2 phi.
    Returns a list of ``(k, 2)`` arrays (phi, y), split where the roots are not real.
    """
    a1, a2, b1, b2 = g
    phi = np.linspace(-np.pi, np.pi, n)
    A = (b1 + b2) * np.cos(phi)
    B = (a1 * b1 + a2 * b2) * np.sin(phi)
    C = b1 * b2 * (a2 - a1) * np.sin(phi) ** 2
    disc = B**2 - 4 * A * C
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    # Numerically stable quadratic roots: q = -(B + sign(B) sq)/2, y = q/A, C/q.
    sign = np.where(B >= 0, 1.0, -1.0)
    q = -0.5 * (B + sign * sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        y1 = np.where(np.abs(A) > 1e-12, q / A, np.nan)
        y2 = np.where(np.abs(q) > 1e-300, C / q, 0.0)
    branches: list[np.ndarray] = []
    for y in (y1, y2):
        valid = ok & np.isfinite(y)
        branches.extend(_split_runs(np.stack([phi, y], axis=-1), valid, max_jump=5 * scale_of(g)))
    return branches


def scale_of(g: tuple[float, float, float, float]) -> float:
    """A length scale of the design (for tolerances and plot ranges)."""
    a1, a2, b1, b2 = g
    return float(max(abs(a1), abs(a2), b1, b2))


def _split_runs(points: np.ndarray, valid: np.ndarray, max_jump: float) -> list[np.ndarray]:
    """Split ``points`` into runs (>= 2 rows) of consecutive valid rows without jumps in y
    larger than ``max_jump``."""
    jump = np.zeros(len(points), dtype=bool)
    jump[1:] = np.abs(np.diff(points[:, 1])) > max_jump
    # a run starts at a valid row whose predecessor is invalid or separated by a jump
    prev_valid = np.concatenate([[False], valid[:-1]])
    starts = np.flatnonzero(valid & (~prev_valid | jump))
    if starts.size == 0:  # no valid row (e.g. joints where both curves are empty)
        return []
    ends = np.concatenate([starts[1:], [len(points)]])
    runs = []
    for a, b in zip(starts, ends, strict=True):
        stop = a + int(np.argmin(valid[a:b])) if not valid[a:b].all() else b
        if stop - a > 1:
            runs.append(points[a:stop])
    return runs


def hyperbola_pi(g: tuple[float, float, float, float], l2: np.ndarray) -> np.ndarray:
    """l1 on the pi-hyperbola (3.11) for given l2 (NaN where l1^2 < 0): P(-1) = 0."""
    a1, a2, b1, b2 = g
    x = l2**2 + (a1 + b1) ** 2 - (a2 - b2) ** 2
    return np.where(x >= 0, np.sqrt(np.abs(x)), np.nan)


def hyperbola_0(g: tuple[float, float, float, float], l2: np.ndarray) -> np.ndarray:
    """l1 on the 0-hyperbola (3.18) for given l2 (NaN where l1^2 < 0): P(1) = 0."""
    a1, a2, b1, b2 = g
    x = l2**2 + (a1 - b1) ** 2 - (a2 + b2) ** 2
    return np.where(x >= 0, np.sqrt(np.abs(x)), np.nan)


def lambda_pi(g: tuple[float, float, float, float]) -> tuple[float, float]:
    """lambda_pi = (|a1 + b1|, |a2 - b2|): quadruple solution (phi = pi, y = 0), 3.1.1.2."""
    a1, a2, b1, b2 = g
    return abs(a1 + b1), abs(a2 - b2)


def lambda_0(g: tuple[float, float, float, float]) -> tuple[float, float]:
    """lambda_0 = (|a1 - b1|, |a2 + b2|): quadruple solution (phi = 0, y = 0), 3.1.1.3."""
    a1, a2, b1, b2 = g
    return abs(a1 - b1), abs(a2 + b2)


def constraint_curves(
    g: tuple[float, float, float, float], l: np.ndarray, n: int = 361
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The real-plane curves (4.1) and (4.2) in (phi, y) for one joint pair ``l`` = (l1, l2).

    For each phi in [-pi, pi], y = -b1 sin phi +- sqrt(l1^2 - (b1 cos phi - a1)^2) on (4.1)
    and y = b2 sin phi +- sqrt(l2^2 - (b2 cos phi + a2)^2) on (4.2). Returns, per curve, a list
    of ``(k, 2)`` polylines (each closed loop is one polyline).
    """
    a1, a2, b1, b2 = g
    phi = np.linspace(-np.pi, np.pi, n)
    c, s = np.cos(phi), np.sin(phi)
    out: list[list[np.ndarray]] = []
    for centre, rad2 in (
        (-b1 * s, l[0] ** 2 - (b1 * c - a1) ** 2),
        (b2 * s, l[1] ** 2 - (b2 * c + a2) ** 2),
    ):
        ok = rad2 >= 0
        r = np.sqrt(np.where(ok, rad2, 0.0))
        upper = np.stack([phi, centre + r], axis=-1)
        lower = np.stack([phi, centre - r], axis=-1)
        runs = []
        for up, lo in zip(_split_runs(upper, ok, np.inf), _split_runs(lower, ok, np.inf), strict=True):
            runs.append(np.concatenate([up, lo[::-1], up[:1]]) if len(up) < n else up)
            if len(up) == n:
                runs.append(lo)
        out.append(runs)
    return out[0], out[1]


def transition_trajectory(theta: np.ndarray) -> np.ndarray:
    """The circular joint trajectory (3.28) around lambda_pi: l1 = 1.025 + 0.3 cos(theta),
    l2 = 1.075 + 0.3 sin(theta). Returns ``(*theta.shape, 2)``."""
    theta = np.asarray(theta, dtype=float)
    return np.stack([1.025 + 0.3 * np.cos(theta), 1.075 + 0.3 * np.sin(theta)], axis=-1)


#: the parameters g of the general 2RPR-PR (fig. 3.1a) in the Taylor analysis of 3.6.1: the
#: analytic mechanism of fig. 3.1b is alpha = pi/2 (slider perpendicular to the base) and
#: beta = pi (B, B1, B2 aligned)
TAYLOR_G_NAMES = ("a1", "a2", "b1", "b2", "alpha", "beta")


def taylor_points(y: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B1 - A1 and B2 - A2 ``(..., 2)`` of the general 2RPR-PR (fig. 3.1a) for y = (phi, y)
    and g = (a1, a2, b1, b2, alpha, beta): B = y (cos alpha, sin alpha) on the slider,
    B1 = B + b1 e(phi), B2 = B + b2 e(phi + beta); complex-safe. With alpha = pi/2 and
    beta = pi these are the vectors of (3.1)-(3.2)."""
    phi, yy = y[..., 0], y[..., 1]
    a1, a2, b1, b2, al, be = (g[..., i] for i in range(6))
    bx, by = yy * np.cos(al), yy * np.sin(al)
    v1 = np.stack([bx + b1 * np.cos(phi) - a1, by + b1 * np.sin(phi)], -1)
    v2 = np.stack([bx + b2 * np.cos(phi + be) - a2, by + b2 * np.sin(phi + be)], -1)
    return v1, v2


def taylor_jacobian(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """df/dy of f_i = |B_i - A_i|^2 - l_i^2 (3.1)-(3.2) for the general mechanism,
    ``(..., 2, 2)``: rows (f1, f2), columns (phi, y)."""
    phi = y[..., 0]
    b1, b2, al, be = g[..., 2], g[..., 3], g[..., 4], g[..., 5]
    v1, v2 = taylor_points(y, g)
    u = np.stack([np.cos(al), np.sin(al)], -1)
    d1 = b1[..., None] * np.stack([-np.sin(phi), np.cos(phi)], -1)
    d2 = b2[..., None] * np.stack([-np.sin(phi + be), np.cos(phi + be)], -1)
    row1 = np.stack([2 * np.sum(v1 * d1, -1), 2 * np.sum(v1 * u, -1)], -1)
    row2 = np.stack([2 * np.sum(v2 * d2, -1), 2 * np.sum(v2 * u, -1)], -1)
    return np.stack([row1, row2], -2)


def taylor_inverse(y: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(l1, l2) of the general mechanism for outputs ``y (..., 2)``."""
    v1, v2 = taylor_points(np.asarray(y, float), np.asarray(g, float))
    return np.stack([np.linalg.norm(v1, axis=-1), np.linalg.norm(v2, axis=-1)], -1)
