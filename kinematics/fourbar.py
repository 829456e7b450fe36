"""The planar four-bar mechanism of PaRoLa (thesis 4.3.1, fig. 4.3a).

Frames and units: fixed joints O1 = (0, 0) and O2 = (l0, 0); the crank O1-A (length l1) makes
angle theta1 with +x, the coupler A-B (length l2) angle theta2, the rocker O2-B (length l3)
angle theta3 (all in rad, measured from +x). The loop closure is one complex equation

    l1 e^{i theta1} + l2 e^{i theta2} - l3 e^{i theta3} - l0 = 0,

two real equations in three angles: one angle is the input (index ``k`` = 0, 1, 2 for
theta1, theta2, theta3), the other two follow. Lengths in the units of the geometry.

Geometry is the 4-tuple ``g = (l0, l1, l2, l3)`` of positive floats, validated by the caller
(``robots.fourbar``).

The position problem for any input (thesis 4.3.1): with w = l0 - c_k e^{i theta_k} and the
unknown angles a, b (c = (l1, l2, -l3)), c_a e^{i theta_a} + c_b e^{i theta_b} = w. Writing
z = e^{i theta_b} and eliminating theta_a with |c_a e^{i theta_a}|^2 = c_a^2 (conjugates as
1/z, so complex solutions are included) gives the quadratic

    c_b conj(w) z^2 - (w conj(w) + c_b^2 - c_a^2) z + c_b w = 0,

two solutions (the two assembly modes), complex when the input is out of range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Geometry = tuple[float, float, float, float]

#: Imaginary parts of the angles below this count as real.
REAL_TOL = 1e-9
#: Discriminant (relative to max(g)^4, rounding level) below which the two solutions are one.
DOUBLE_TOL = 1e-13


@dataclass(frozen=True)
class FourBarForward:
    """Both solutions of the position problem for a batch of inputs.

    ``theta``: complex ``(*batch, 2, 3)`` = (theta1, theta2, theta3) per solution (the input
    column equals the input); ``real``: bool ``(*batch, 2)``; ``multiplicity``: int
    ``(*batch, 2)`` (2 at a dead point, where both coincide); ``degenerate``: bool
    ``(*batch,)`` where w = 0 (the unknown links turn freely about a common centre).
    """

    theta: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    degenerate: np.ndarray


@dataclass(frozen=True)
class Grashof:
    """Grashof classification of a design: s + l against p + q (shortest, longest, others).

    ``kind``: "grashof", "non-grashof" or "change-point" (s + l = p + q); ``type``: the
    mechanism's name ("crank-rocker", "double-crank", "double-rocker", "triple-rocker",
    "change-point"); ``shortest``: index 0..3 of the shortest link (l0..l3); ``margin``:
    (p + q) - (s + l), positive for a Grashof design.
    """

    kind: str
    type: str
    shortest: int
    margin: float


def coefficients(g: Geometry) -> np.ndarray:
    """c = (l1, l2, -l3), the coefficients of e^{i theta_j} in the loop equation."""
    _, l1, l2, l3 = g
    return np.array([l1, l2, -l3])


def others(k: int) -> tuple[int, int]:
    """The two unknown angle indices (a, b) for input index ``k``."""
    a, b = (j for j in range(3) if j != k)
    return a, b


def forward(g: Geometry, k: int, theta_in: np.ndarray) -> FourBarForward:
    """Position problem: both configurations for input angle ``theta_in (*batch,)`` of
    index ``k``, complex ones included (module docstring)."""
    l0 = g[0]
    c = coefficients(g)
    a, b = others(k)
    t = np.asarray(theta_in, dtype=complex)
    w = l0 - c[k] * np.exp(1j * t)
    wc = l0 - c[k] * np.exp(-1j * t)  # conj(w) continued analytically to complex inputs
    s = w * wc + c[b] ** 2 - c[a] ** 2
    disc = s**2 - 4 * c[b] ** 2 * w * wc
    scale = max(g) ** 4
    double = np.abs(disc) <= DOUBLE_TOL * scale
    root = np.where(double, 0.0, np.sqrt(disc))  # a double root split by rounding is one
    degenerate = np.abs(w) <= 1e-12 * max(g)
    wc_safe = np.where(degenerate, 1.0, wc)
    z = np.stack([(s + root) / (2 * c[b] * wc_safe), (s - root) / (2 * c[b] * wc_safe)], axis=-1)
    # solution 0 is the one with link b to the left of w (the two are mirror images about
    # the line 0-w): a labelling continuous in the input, unlike the sign of the square root
    side = np.imag(wc[..., None] * c[b] * z)
    swap = side[..., 0] < side[..., 1]
    z = np.where(swap[..., None], z[..., ::-1], z)
    ea = (w[..., None] - c[b] * z) / c[a]
    theta = np.empty((*t.shape, 2, 3), dtype=complex)
    theta[..., k] = t[..., None]
    theta[..., b] = -1j * np.log(z)
    theta[..., a] = -1j * np.log(ea)
    real = np.all(np.abs(theta.imag) <= REAL_TOL, axis=-1) & ~degenerate[..., None]
    theta = np.where(real[..., None], theta.real + 0j, theta)
    mult = np.where(double[..., None], 2, 1) * np.ones(z.shape, dtype=int)
    return FourBarForward(theta=theta, real=real, multiplicity=mult, degenerate=degenerate)


def loop_residual(g: Geometry, theta: np.ndarray) -> np.ndarray:
    """LHS of the loop equation (complex) for angles ``theta (*batch, 3)``; zero when the
    mechanism closes. Complex angles give the analytic continuation (both real equations
    as the real and imaginary parts of the pair returned), shape ``(*batch, 2)``."""
    l0, l1, l2, l3 = g
    t = np.asarray(theta, dtype=complex)
    cos = l1 * np.cos(t[..., 0]) + l2 * np.cos(t[..., 1]) - l3 * np.cos(t[..., 2]) - l0
    sin = l1 * np.sin(t[..., 0]) + l2 * np.sin(t[..., 1]) - l3 * np.sin(t[..., 2])
    return np.stack([cos, sin], axis=-1)


def input_intervals(g: Geometry, k: int) -> list[tuple[float, float]]:
    """Intervals of the input angle theta_k where the mechanism can be assembled.

    |w|^2 = l0^2 + c_k^2 - 2 l0 c_k cos theta_k must lie in [(|c_a| - |c_b|)^2,
    (|c_a| + |c_b|)^2]; an interval that reaches pi continues past it (returned with
    t1 > pi). The full circle is ``[(-pi, pi)]``; none when the design cannot close.
    """
    l0 = g[0]
    c = coefficients(g)
    a, b = others(k)
    ra, rb = abs(c[a]), abs(c[b])
    den = 2 * l0 * c[k]
    # |w|^2 = l0^2 + c_k^2 - den cos(theta); den > 0 for the crank and coupler, < 0 for the rocker
    u_lo = (l0**2 + c[k] ** 2 - (ra + rb) ** 2) / den
    u_hi = (l0**2 + c[k] ** 2 - (ra - rb) ** 2) / den
    lo, hi = min(u_lo, u_hi), max(u_lo, u_hi)
    if lo > 1 or hi < -1:
        return []
    a0 = float(np.arccos(min(hi, 1.0)))  # smallest |theta|
    a1 = float(np.arccos(max(lo, -1.0)))  # largest |theta|
    if a0 == 0.0 and a1 == np.pi:
        return [(-np.pi, np.pi)]
    if a0 == 0.0:
        return [(-a1, a1)]
    if a1 == np.pi:
        return [(a0, 2 * np.pi - a0)]
    return [(a0, a1), (-a1, -a0)]


def dead_points(g: Geometry, k: int) -> np.ndarray:
    """The input values ``(m,)`` where both solutions coincide (dead points: the two
    unknown links aligned, det d(loop)/d(theta_a, theta_b) = c_a c_b sin(theta_b - theta_a)
    = 0), i.e. the ends of :func:`input_intervals`."""
    out: list[float] = []
    for t0, t1 in input_intervals(g, k):
        if (t0, t1) != (-np.pi, np.pi):
            out += [t0, t1]
    return np.array([np.angle(np.exp(1j * t)) for t in out])


def configuration_branches(g: Geometry, n: int = 361) -> list[np.ndarray]:
    """The complete configuration space (thesis 4.3.1): every real (theta1, theta2, theta3)
    that closes the loop, as closed polylines ``(m, 3)``, one per connected branch.

    Parametrised by theta1 over each interval of :func:`input_intervals` (k = 0), ends
    included exactly: an interval bounded by dead points of theta1 is one loop (the two
    solutions joined at its ends); the full circle gives two loops (the two assembly
    modes never meet). Angles are continuous along a polyline (not wrapped).
    """
    out: list[np.ndarray] = []
    for t0, t1 in input_intervals(g, 0):
        t = np.linspace(t0, t1, n)
        f = forward(g, 0, t)
        th = np.real(f.theta)
        if (t0, t1) == (-np.pi, np.pi):
            for s in range(2):
                out.append(np.unwrap(th[:, s, :], axis=0))
        else:
            loop = np.concatenate([th[:, 0, :], th[::-1, 1, :]])
            out.append(np.unwrap(loop, axis=0))
    return out


def winds(branch: np.ndarray, j: int) -> bool:
    """True when angle ``j`` turns through a full revolution along the closed ``branch``."""
    return bool(abs(branch[-1, j] - branch[0, j]) > np.pi)


def grashof(g: Geometry) -> Grashof:
    """Grashof's criterion: the shortest link turns fully relative to the others iff
    s + l < p + q. The type names the mechanism by which link is shortest (ground: double
    crank; crank or rocker: crank-rocker; coupler: double rocker)."""
    lengths = np.array(g, dtype=float)
    order = np.argsort(lengths, kind="stable")
    s_i = int(order[0])
    s, l_ = lengths[order[0]], lengths[order[-1]]
    p_q = float(lengths.sum() - s - l_)
    margin = p_q - float(s + l_)
    tol = 1e-12 * float(lengths.max())
    if abs(margin) <= tol:
        return Grashof("change-point", "change-point", s_i, 0.0)
    if margin < 0:
        return Grashof("non-grashof", "triple-rocker", s_i, margin)
    name = {0: "double-crank", 1: "crank-rocker", 2: "double-rocker", 3: "crank-rocker"}[s_i]
    return Grashof("grashof", name, s_i, margin)


def joints_xy(g: Geometry, theta: np.ndarray) -> np.ndarray:
    """O1, A, B, O2 as ``(*batch, 4, 2)`` for real angles ``theta (*batch, 3)`` (B from
    the rocker side, B = O2 + l3 e^{i theta3})."""
    l0, l1, _, l3 = g
    t = np.asarray(theta, dtype=float)
    o1 = np.zeros((*t.shape[:-1], 2))
    o2 = o1 + np.array([l0, 0.0])
    a = l1 * np.stack([np.cos(t[..., 0]), np.sin(t[..., 0])], axis=-1)
    b = o2 + l3 * np.stack([np.cos(t[..., 2]), np.sin(t[..., 2])], axis=-1)
    return np.stack([o1, a, b, o2], axis=-2)


def scale_of(g: Geometry) -> float:
    return float(max(g))
