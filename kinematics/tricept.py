"""The 3UPS-PU parallel module of the Tricept (thesis 4.3.1, fig. 4.3g; ref. [141]), the
spatial generalisation of the analytic 2RPR-PR of thesis ch. 3.

Frames and units: base frame with +z up. The passive PU leg is a prismatic joint along the
base z axis carrying the platform centre P = (0, 0, z), then a universal joint whose first
axis is the base x axis and whose second axis is the platform's own y axis:
R(alpha, beta) = Rx(alpha) Ry(beta) (rad). Leg i joins the base joint A_i = (a_ix, a_iy, 0)
to the platform joint B_i = (b_ix, b_iy, 0) (platform frame); its length is
l_i = |P + R B_i - A_i| (eq. T1). Lengths in the units of the geometry. As in the 2RPR-PR
(A_i on the base line, B_i on the platform line through P), the base joints lie in the base
plane and the platform joints in the platform plane through P.

Geometry is the pair ``g = (A (3, 2), B (3, 2))``, validated by the caller
(``robots.tricept``).

Forward kinematics (every solution, complex included). Expanding (T1) with
k_i = l_i^2 - |A_i|^2 - |B_i|^2 gives three equations linear in the six monomials
m = (1, ca, sa, cb, ca sb, sa sb) (ca = cos alpha, ...) with coefficients that depend on z:

    (z^2 - k_i) - 2 a_iy b_iy ca + 2 z b_iy sa - 2 a_ix b_ix cb - 2 z b_ix ca sb
    - 2 a_iy b_ix sa sb = 0                                                       (T2)

For fixed z, (T2) solves (m1, m3, m5) = (ca, cb, sa sb) linearly in tau = (m0, m2, m4) =
(1, sa, ca sb) (the constant 3 x 3 block C_b of columns 1, 3, 5 must be invertible). The
monomials obey three quadrics: m1^2 + m2^2 = m0^2, m3^2 + m4^2 + m5^2 = m0^2 and
m2 m4 = m1 m5 (T3), i.e. three conics in tau whose coefficients are polynomials of degree 4
in z; they share a point iff their degree-4 Macaulay matrix M(z) (18 x 15) loses rank (T4).
That resultant is even in z, a polynomial of degree 14 in t = z^2, the analogue of the
cubic (3.3) of the 2RPR-PR: the generic count is 28 solutions, in pairs (z, alpha, beta)
and (-z, -alpha, -beta) (the reflection in the base plane), like (phi, y) and (-phi, -y) of
(3.8). The heights are the eigenvalues of the polynomial eigenvalue problem W M(z) v = 0
(W a fixed random 15 x 18 projection; a 60 x 60 block companion matrix), kept where M(z)
itself is rank-deficient; the common point tau is the null vector of M(z); every solution
is polished by complex Newton steps on (T1), and of a mirror pair the better-recovered
one gives the other.

Special singularities (the analogues of lambda_0, lambda_pi, 3.1.1.2-3): with P in the base
plane (z = 0) and the platform plane on the base plane (alpha, beta in {0, pi}), every leg
vector lies in the base plane and the whole Jacobian d(l_i^2)/d(z, alpha, beta) vanishes
(rank 0): P(t) has a fourfold root at t = 0 and the FK an eightfold solution. There are four
such joint points, one per flat orientation (R = I, Rx(pi), Ry(pi), Rz(pi)).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

Geometry = tuple[np.ndarray, np.ndarray]

#: FK solutions per joint vector (degree 14 in t = z^2, two z per t; verified on random
#: designs in tests/kinematics/test_tricept.py)
GENERIC_COUNT = 28
#: degree of P(t) (T4)
DEGREE = 14
#: Imaginary parts below this (relative to the design scale) count as real.
REAL_TOL = 1e-8
#: Relative tolerance under which two FK solutions count as the same (multiplicity).
SOLUTION_MERGE_TOL = 1e-6
#: the flat-solution defect (dimensionless, unit-scale design) under which z = 0 solves (T2)
ZERO_ROOT_TOL = 1e-10
#: samples of P on the circle |t| = rho (more than the degree: no aliasing)
SAMPLES = 32
#: heights beyond Z_FAR (1 + l_max) (unit-scale design) are eigenvalues at infinity
Z_FAR = 20.0
#: names and (alpha, beta) of the four flat orientations of the special singularities
SPECIAL_ORIENTATIONS: tuple[tuple[str, float, float], ...] = (
    ("λ00", 0.0, 0.0),
    ("λπ0", np.pi, 0.0),
    ("λ0π", 0.0, np.pi),
    ("λππ", np.pi, np.pi),
)


@dataclass(frozen=True)
class TriceptForward:
    """All 28 FK solutions of a batch, real ones first (highest z leading):
    ``pose`` complex ``(*batch, 28, 3)`` = (z, alpha, beta); ``real``, ``multiplicity``
    ``(*batch, 28)``; ``residual`` ``(*batch, 28)``: the largest relative residual of
    (T1) (:func:`relative_residuals`) of each solution."""

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    residual: np.ndarray


def scale_of(g: Geometry) -> float:
    A, B = g
    return float(max(np.abs(A).max(), np.abs(B).max(), 1e-12))


def rotation(alpha: np.ndarray, beta: np.ndarray) -> np.ndarray:
    """R = Rx(alpha) Ry(beta), ``(*batch, 3, 3)``, complex-safe."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    rows = [
        np.stack([cb, z, sb], -1),
        np.stack([sa * sb, ca, -sa * cb], -1),
        np.stack([-ca * sb, sa, ca * cb], -1),
    ]
    return np.stack(rows, -2)


def leg_vectors(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """P + R B_i - A_i, ``(*batch, 3, 3)`` (leg i in row i) for ``pose (*batch, 3)``."""
    A, B = g
    x = np.asarray(pose)
    R = rotation(x[..., 1], x[..., 2])
    A3 = np.concatenate([A, np.zeros((3, 1))], axis=1)
    B3 = np.concatenate([B, np.zeros((3, 1))], axis=1)
    P = np.zeros((*x.shape[:-1], 1, 3), dtype=x.dtype)
    P[..., 0, 2] = x[..., 0]
    return P + np.einsum("...jk,ik->...ij", R, B3) - A3


def inverse(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """IK (T1): l_i = |P + R B_i - A_i|, ``(*batch, 3)`` (one working mode)."""
    return np.linalg.norm(leg_vectors(g, np.asarray(pose, dtype=float)), axis=-1)


def constraint_residuals(g: Geometry, l: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """|P + R B_i - A_i|^2 - l_i^2 (complex-safe), ``(*batch, 3)``."""
    v = leg_vectors(g, np.asarray(pose, dtype=complex))
    return np.sum(v**2, -1) - np.asarray(l) ** 2


def jacobian(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """J = d(|P + R B_i - A_i|^2)/d(z, alpha, beta), ``(*batch, 3, 3)``, complex-safe:
    2 v_i . dv_i with dP/dz = e_z, dR/dalpha = Rx' Ry, dR/dbeta = Rx Ry'."""
    A, B = g
    x = np.asarray(pose)
    al, be = x[..., 1], x[..., 2]
    v = leg_vectors(g, x)
    ca, sa, cb, sb = np.cos(al), np.sin(al), np.cos(be), np.sin(be)
    bx, by = B[:, 0], B[:, 1]
    ca_, sa_, cb_, sb_ = (c[..., None] for c in (ca, sa, cb, sb))
    # R B = (cb bx, sa sb bx + ca by, -ca sb bx + sa by)
    d_alpha = np.stack([0 * bx + 0 * ca_, ca_ * sb_ * bx - sa_ * by, sa_ * sb_ * bx + ca_ * by], -1)
    d_beta = np.stack([-sb_ * bx, sa_ * cb_ * bx, -ca_ * cb_ * bx], -1)
    jz = 2 * v[..., 2]
    ja = 2 * np.sum(v * d_alpha, -1)
    jb = 2 * np.sum(v * d_beta, -1)
    return np.stack([jz, ja, jb], -1)


def det_jacobian(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """det J ``(*batch,)``: zero at the parallel singularities (the singularity surface is
    its zero set mapped to the joint space by the IK); the serial ones need l_i = 0."""
    return np.linalg.det(jacobian(g, pose))


# ----------------------------------------------------------------------------- FK


def _coefficients(g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """The constant block C_b ``(3, 3)`` of (T2) (columns of ca, cb, sa sb) and its
    inverse; ValueError when it is singular (the elimination needs it)."""
    A, B = g
    ax, ay, bx, by = A[:, 0], A[:, 1], B[:, 0], B[:, 1]
    Cb = np.stack([-2 * ay * by, -2 * ax * bx, -2 * ay * bx], -1)
    s = scale_of(g) ** 2
    if abs(np.linalg.det(Cb)) <= 1e-9 * s**3:
        raise ValueError("the block (a_iy b_iy, a_ix b_ix, a_iy b_ix) of (T2) is singular")
    return Cb, np.linalg.inv(Cb)


def check_design(g: Geometry) -> None:
    """ValueError unless the FK elimination (T2)-(T4) applies to design ``g``."""
    _coefficients(g)


def _null_basis(g: Geometry, k: np.ndarray, z: np.ndarray) -> np.ndarray:
    """K(z) ``(..., 6, 3)`` with m = K tau, from (T2); ``k (..., 3)``, ``z (...)``."""
    A, B = g
    bx, by = B[:, 0], B[:, 1]
    _, Cbi = _coefficients(g)
    z_ = z[..., None]
    Ca = np.stack([z_**2 - k, 2 * z_ * by + 0 * k, -2 * z_ * bx + 0 * k], -1)  # (..., 3, 3)
    Mb = -np.einsum("ij,...jk->...ik", Cbi, Ca)
    K = np.zeros((*z.shape, 6, 3), dtype=complex)
    K[..., 0, 0] = 1.0
    K[..., 2, 1] = 1.0
    K[..., 4, 2] = 1.0
    K[..., 1, :] = Mb[..., 0, :]
    K[..., 3, :] = Mb[..., 1, :]
    K[..., 5, :] = Mb[..., 2, :]
    return K


@functools.cache
def _quadrics() -> np.ndarray:
    """The quadrics (T3) of the monomials m, ``(3, 6, 6)`` symmetric."""
    Q = np.zeros((3, 6, 6))
    Q[0, 1, 1] = Q[0, 2, 2] = 1.0
    Q[0, 0, 0] = -1.0
    Q[1, 3, 3] = Q[1, 4, 4] = Q[1, 5, 5] = 1.0
    Q[1, 0, 0] = -1.0
    Q[2, 2, 4] = Q[2, 4, 2] = 0.5
    Q[2, 1, 5] = Q[2, 5, 1] = -0.5
    return Q


#: the monomials of degree 2 (multipliers) and 4 (columns) in tau, for the Macaulay matrix
_MON2 = tuple(e for e in itertools.product(range(3), repeat=3) if sum(e) == 2)
_MON4 = tuple(e for e in itertools.product(range(5), repeat=3) if sum(e) == 4)


@functools.cache
def _macaulay_map() -> np.ndarray:
    """Constant 0/1 tensor ``(18, 15, 3, 3, 3)``: row (j, mu) of the degree-4 Macaulay
    matrix is conic j times the quadratic monomial mu: M[r, c] = sum E[r, c, j, a, b]
    S_j[a, b]."""
    E = np.zeros((18, 15, 3, 3, 3))
    for j in range(3):
        for i, mu in enumerate(_MON2):
            for a in range(3):
                for b in range(3):
                    e = list(mu)
                    e[a] += 1
                    e[b] += 1
                    E[6 * j + i, _MON4.index(tuple(e)), j, a, b] += 1.0
    return E


def macaulay_coefficients(g: Geometry, k: np.ndarray) -> np.ndarray:
    """The degree-4 Macaulay matrix M(z) of the three conics (T3) as a polynomial in z
    (T4): ``(*batch, 5, 18, 15)``, the coefficient of z^d at index d. It loses rank exactly
    at the heights z of the FK solutions (the conics then share a point tau, whose degree-4
    monomials span its null space)."""
    A, B = g
    bx, by = B[:, 0], B[:, 1]
    _, Cbi = _coefficients(g)
    k = np.asarray(k, dtype=float)
    batch = k.shape[:-1]
    zero, one = np.zeros(3), np.ones(3)
    # K(z) = K0 + z K1 + z^2 K2 (6 x 3), m = K tau, m_b = -Cbi Ca(z) tau
    blocks = (
        np.stack([-k, 0 * k, 0 * k], -1),
        np.broadcast_to(np.stack([zero, 2 * by, -2 * bx], -1), (*batch, 3, 3)),
        np.broadcast_to(np.stack([one, zero, zero], -1), (*batch, 3, 3)),
    )
    Kd = np.zeros((*batch, 3, 6, 3))
    for d, Ca in enumerate(blocks):
        Mb = -np.einsum("ij,...jk->...ik", Cbi, Ca)
        Kd[..., d, 1, :], Kd[..., d, 3, :], Kd[..., d, 5, :] = Mb[..., 0, :], Mb[..., 1, :], Mb[..., 2, :]
    Kd[..., 0, 0, 0] = Kd[..., 0, 2, 1] = Kd[..., 0, 4, 2] = 1.0
    S = np.zeros((*batch, 5, 3, 3, 3))
    for a in range(3):
        for b in range(3):
            S[..., a + b, :, :, :] += np.einsum(
                "...xi,jxy,...yk->...jik", Kd[..., a, :, :], _quadrics(), Kd[..., b, :, :]
            )
    return np.einsum("rcjab,...djab->...drc", _macaulay_map(), S)


def _eval(Md: np.ndarray, z: np.ndarray) -> np.ndarray:
    """M(z) = sum_d Md[d] z^d for ``Md (*batch, 5, 18, 15)``, ``z (*batch, m)``:
    ``(*batch, m, 18, 15)``."""
    p = (z[..., None] + 0j) ** np.arange(5)
    return np.einsum("...md,...drc->...mrc", p, Md)


#: the fixed random projection (15 x 18) that squares the Macaulay pencil, and the shift z0
#: of the reversed polynomial eigenvalue problem (unit-scale design)
_RNG = np.random.default_rng(20190605)
_W = _RNG.normal(size=(15, 18)) + 1j * _RNG.normal(size=(15, 18))
_Z0 = 0.37 + 0.61j
_BINOM = np.array([[1, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 2, 1, 0, 0], [1, 3, 3, 1, 0], [1, 4, 6, 4, 1]])


def height_candidates(Md: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigenvalues of the projected polynomial eigenvalue problem W M(z) v = 0 (T4): 60
    candidate heights ``(*batch, 60)`` (the FK ones, and spurious ones from the projection
    or near infinity, where the leading coefficient of M loses rank), each one's rank
    defect sigma_min / sigma_max of M(z) ``(*batch, 60)`` and the right singular vectors of
    the two smallest singular values ``(*batch, 60, 2, 15)`` (the first holds the degree-4
    monomials of tau at a true height).
    Linearised by the block companion matrix of the reversed polynomial in
    mu = 1 / (z - z0)."""
    batch = Md.shape[:-3]
    Mp = np.einsum("ir,...drc->...dic", _W, Md)
    N = [sum(_BINOM[d, p] * _Z0 ** (d - p) * Mp[..., d, :, :] for d in range(p, 5)) for p in range(5)]
    n0i = np.linalg.inv(N[0])
    comp = np.zeros((*batch, 60, 60), dtype=complex)
    for i in range(3):
        comp[..., 15 * i : 15 * i + 15, 15 * (i + 1) : 15 * (i + 2)] = np.eye(15)
    for p in range(1, 5):  # mu^4 I + sum_p N0^-1 N_p mu^(4 - p)
        comp[..., 45:, 15 * (4 - p) : 15 * (5 - p)] = -n0i @ N[p]
    mu = np.linalg.eigvals(comp)
    finite = np.abs(mu) > 1e-8
    z = _Z0 + 1.0 / np.where(finite, mu, 1.0)
    _, sv, vh = np.linalg.svd(_eval(Md, z))
    defect = np.where(finite, sv[..., -1] / sv[..., 0], np.inf)
    return z, defect, np.conj(vh[..., -2:, :][..., ::-1, :])


def _recover(gs: Geometry, w: np.ndarray, k: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(alpha, beta) ``(*batch, m)`` of the solutions at heights ``z (*batch, m)`` from the
    null vectors ``w (*batch, m, 15)`` of M(z), the degree-4 monomials of
    tau = (1, sa, ca sb); at z = 0, (T2) is linear in (ca, cb, sa sb) and gives them."""
    i0, i1, i2 = _MON4.index((4, 0, 0)), _MON4.index((3, 1, 0)), _MON4.index((3, 0, 1))
    w0 = np.where(np.abs(w[..., i0]) > 1e-300, w[..., i0], 1e-300)
    tau = np.stack([np.ones_like(w0), w[..., i1] / w0, w[..., i2] / w0], -1)
    K = _null_basis(gs, np.broadcast_to(k[..., None, :], (*z.shape, 3)), z)
    m = np.einsum("...ij,...j->...i", K, tau)
    ca, sa, cb, casb, sasb = m[..., 1], m[..., 2], m[..., 3], m[..., 4], m[..., 5]
    mb, _ = flat_solution(gs, k)
    mb = mb[..., None, :] + 0j
    # (rounding-small 1 - c^2 is a flat angle, exactly 0 or pi: the special singularities)
    sa0 = np.sqrt(_snap(1 - mb[..., 0] ** 2))
    big = np.abs(sa0) > 1e-7
    sb0 = np.where(big, mb[..., 2] / np.where(big, sa0, 1.0), np.sqrt(_snap(1 - mb[..., 1] ** 2)))
    flat = z == 0
    sb = np.where(flat, sb0, ca * casb + sa * sasb)
    ca, sa, cb = np.where(flat, mb[..., 0], ca), np.where(flat, sa0, sa), np.where(flat, mb[..., 1], cb)
    return _angle(ca, sa), _angle(cb, sb)


def k_values(g: Geometry, l: np.ndarray) -> np.ndarray:
    """k_i = l_i^2 - |A_i|^2 - |B_i|^2 ``(*batch, 3)``."""
    A, B = g
    return np.asarray(l, dtype=float) ** 2 - np.sum(A**2, -1) - np.sum(B**2, -1)


def flat_solution(gs: Geometry, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At z = 0, (T2) is linear in (ca, cb, sa sb): their values ``(..., 3)`` = C_b^-1 k
    and the defect w^2 - (1 - ca^2)(1 - cb^2) ``(...)`` of (sa sb)^2 = sa^2 sb^2, zero
    exactly when z = 0 is a solution (a root t = 0 of P)."""
    _, Cbi = _coefficients(gs)
    mb = np.einsum("ij,...j->...i", Cbi, np.asarray(k, dtype=float))
    defect = mb[..., 2] ** 2 - (1 - mb[..., 0] ** 2) * (1 - mb[..., 1] ** 2)
    return mb, defect


def zero_roots(gs: Geometry, k: np.ndarray) -> np.ndarray:
    """Order ``(...)`` of the root t = 0 of P(t): 0, 1 when the platform can lie with P in
    the base plane, 4 at a special singularity (ca^2 = cb^2 = 1 there: a flat platform)."""
    mb, defect = flat_solution(gs, k)
    on = np.abs(defect) <= ZERO_ROOT_TOL
    flat = (np.abs(mb[..., 0] ** 2 - 1) <= ZERO_ROOT_TOL) & (np.abs(mb[..., 1] ** 2 - 1) <= ZERO_ROOT_TOL)
    return np.where(on & flat, 4, np.where(on, 1, 0))


def _snap(v: np.ndarray) -> np.ndarray:
    """``v`` with magnitudes below ZERO_ROOT_TOL set to exactly 0."""
    return np.where(np.abs(v) <= ZERO_ROOT_TOL, 0.0, v)


def _angle(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The complex angle with cos = c, sin = s (their squares summing to about 1)."""
    e = c + 1j * s
    return -1j * np.log(np.where(np.abs(e) < 1e-300, 1e-300, e))


def _newton(g: Geometry, l: np.ndarray, pose: np.ndarray, steps: int = 6) -> np.ndarray:
    """Complex Newton steps on (T1) that are kept only where they lower the residual."""
    with np.errstate(all="ignore"):  # far complex roots may overflow cosh: they are kept
        for _ in range(steps):
            r = constraint_residuals(g, l[..., None, :], pose)
            J = jacobian(g, pose)
            ok = np.isfinite(J).all(axis=(-1, -2)) & np.isfinite(r).all(axis=-1)
            J = np.where(ok[..., None, None], J, np.eye(3))
            ok &= np.abs(np.linalg.det(J)) > 1e-300
            J = np.where(ok[..., None, None], J, np.eye(3))
            step = np.linalg.solve(J, np.where(ok[..., None], r, 0.0)[..., None])[..., 0]
            new = pose - step
            r_new = constraint_residuals(g, l[..., None, :], new)
            better = ok & np.isfinite(r_new).all(-1) & (np.abs(r_new).max(-1) < np.abs(r).max(-1))
            pose = np.where(better[..., None], new, pose)
    return pose


def forward(g: Geometry, l: np.ndarray, chunk: int = 128) -> TriceptForward:
    """FK: all 28 (z, alpha, beta) for leg lengths ``l (*batch, 3)`` (module docstring),
    ``chunk`` rows at a time (the candidate SVDs take ~0.3 MB per row)."""
    l = np.asarray(l, dtype=float)
    batch = l.shape[:-1]
    rows = l.reshape(-1, 3)
    parts = [_forward_rows(g, rows[i : i + chunk]) for i in range(0, len(rows), chunk)]
    n = GENERIC_COUNT
    pose = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, n, 3), complex)
    residual = np.concatenate([p[1] for p in parts]) if parts else np.zeros((0, n))
    s = scale_of(g)
    real = np.all(np.abs(pose.imag) <= REAL_TOL * np.array([s, 1.0, 1.0]), axis=-1)
    pose = np.where(real[..., None], pose.real + 0j, pose)
    wrapped = np.concatenate([pose[..., :1], np.angle(np.exp(1j * pose[..., 1:])) + 0j], -1)
    pose = np.where(real[..., None], wrapped, pose)
    # real solutions first, highest platform leading; then the complex ones
    key = np.where(real, -pose[..., 0].real, 1e30 + np.abs(pose.imag).sum(-1))
    order = np.argsort(key, axis=-1, kind="stable")
    pose = np.take_along_axis(pose, order[..., None], axis=-2).reshape(*batch, n, 3)
    real = np.take_along_axis(real, order, axis=-1).reshape(*batch, n)
    residual = np.take_along_axis(residual, order, axis=-1).reshape(*batch, n)
    return TriceptForward(pose=pose, real=real, multiplicity=_multiplicity(pose, s), residual=residual)


def _forward_rows(g: Geometry, l: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses ``(b, 28, 3)`` (unsorted) and relative residuals ``(b, 28)`` for ``l (b, 3)``:
    every candidate height is recovered and polished; the 28 with the smallest
    max(rank defect, residual) are the solutions."""
    s = scale_of(g)
    gs = (g[0] / s, g[1] / s)
    ks = k_values(gs, l / s)
    z, defect, w2 = height_candidates(macaulay_coefficients(gs, ks))
    # exactly z = 0 for the 2 r0 smallest (r0 = 1: a mirror pair; 4: a special singularity)
    r0 = zero_roots(gs, ks)
    by_size = np.argsort(np.abs(z), axis=-1)
    z = np.take_along_axis(z, by_size, axis=-1)
    defect = np.take_along_axis(defect, by_size, axis=-1)
    w2 = np.take_along_axis(w2, by_size[..., None, None], axis=-3)
    idx = np.arange(z.shape[-1])
    z = np.where(idx < 2 * r0[..., None], 0.0, z)
    mirror = (z == 0) & (idx % 2 == 1)  # (0, -alpha, -beta)
    alpha, beta = _recover(gs, w2[..., 0, :], ks, z)
    alpha, beta = np.where(mirror, -alpha, alpha), np.where(mirror, -beta, beta)
    start = np.stack([z, alpha, beta], -1)
    # the zero heights are exact (closed form); Newton is blind where J = 0
    pose = np.where((z == 0)[..., None], start, _newton(gs, l / s, start))
    res = relative_residuals(gs, (l / s)[..., None, :], pose).max(-1)
    res = np.where(np.isfinite(res), res, np.inf)
    score = np.maximum(res, defect)
    # the true heights come in pairs z, -z (the mirror): where the partner's recovery is
    # better (a far complex solution, whose recovery loses digits), take its mirror
    partner = np.argmin(np.abs(z[..., :, None] + z[..., None, :]), axis=-1)
    z_p = np.take_along_axis(z, partner, axis=-1)
    score_p = np.take_along_axis(score, partner, axis=-1)
    use = (np.abs(z + z_p) <= 1e-6 * (1 + np.abs(z))) & (score_p < score) & (z != 0)
    pose = np.where(use[..., None], -np.take_along_axis(pose, partner[..., None], axis=-2), pose)
    res = np.where(use, np.take_along_axis(res, partner, axis=-1), res)
    score = np.where(use, score_p, score)
    far = np.abs(z) > Z_FAR * (1.0 + np.max(l, axis=-1, keepdims=True) / s)
    rank = np.where(z == 0, -1.0, score + far)
    best = np.argsort(rank, axis=-1, kind="stable")[..., :GENERIC_COUNT]
    pose = np.take_along_axis(pose, best[..., None], axis=-2)
    res = np.take_along_axis(res, best, axis=-1)
    dup = _multiplicity(pose, 1.0) > 1
    for i in np.flatnonzero((res > COMPLETE_TOL).any(axis=-1) | dup.any(axis=-1)):
        pose[i], res[i] = _complete_by_symmetry(gs, l[i] / s, pose[i], res[i])
    return pose * np.array([s, 1.0, 1.0]), res


#: a solution whose relative residual exceeds this is replaced, where the symmetries of
#: the good ones give a missing solution (:func:`_complete_by_symmetry`)
COMPLETE_TOL = 1e-9


def _same(p: np.ndarray, q: np.ndarray) -> bool:
    """Two solutions (z, alpha, beta) coincide (angles modulo 2 pi, complex-safe)."""
    with np.errstate(all="ignore"):
        d = np.concatenate(
            [
                p[:1] - q[:1],
                np.exp(1j * p[1:]) - np.exp(1j * q[1:]),
                np.exp(-1j * p[1:]) - np.exp(-1j * q[1:]),
            ]
        )
    return bool(np.abs(d).max() <= SOLUTION_MERGE_TOL)


def _complete_by_symmetry(
    gs: Geometry, l: np.ndarray, pose: np.ndarray, res: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One joint vector's 28 solutions ``pose (28, 3)`` with some failed recoveries (two
    solutions at nearly the same height, e.g. a purely imaginary z shared by (iy, a, b)
    and (iy, -conj a, -conj b)): for real joints the solution set is closed under the
    mirror (z, a, b) -> (-z, -a, -b) and complex conjugation, so the images of the good
    solutions that are not yet among them replace the failed ones (nearest height first).
    A repeated solution counts as failed; a genuine double one stays (its images are all
    present already)."""
    good = res <= COMPLETE_TOL
    for j in range(len(pose)):  # a repeat of an earlier good solution is a failed one too
        if good[j] and any(_same(pose[j], pose[i]) for i in range(j) if good[i]):
            good[j] = False
    keep = pose[good]
    images = np.concatenate([keep, -keep, np.conj(keep), -np.conj(keep)])
    found = list(keep)

    new = []
    for p in images:
        if not any(_same(p, q) for q in found):
            found.append(p)
            new.append(p)
    out, out_res = pose.copy(), res.copy()
    for j in (int(b) for b in np.flatnonzero(~good)):
        if not new:
            break
        k = int(np.argmin([abs(p[0] - pose[j, 0]) for p in new]))
        out[j] = new.pop(k)
        out_res[j] = float(relative_residuals(gs, l, out[j]).max())
    return out, out_res


def _multiplicity(pose: np.ndarray, s: float) -> np.ndarray:
    f = np.concatenate(
        [
            pose[..., :1].real / s,
            np.cos(pose[..., 1:].real),
            np.sin(pose[..., 1:].real),
            pose.imag / [s, 1, 1],
        ],
        axis=-1,
    )
    with np.errstate(all="ignore"):
        diff = f[..., :, None, :] - f[..., None, :, :]
        close = np.sum(np.abs(diff) ** 2, axis=-1) <= SOLUTION_MERGE_TOL**2
    return close.sum(axis=-1)


# ----------------------------------------------------------------------------- singular


def special_points(g: Geometry) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The four eightfold special singularities (module docstring): names, joints
    ``(4, 3)`` and poses ``(4, 3)`` (z = 0, alpha, beta in {0, pi})."""
    names = tuple(n for n, _, _ in SPECIAL_ORIENTATIONS)
    pose = np.array([[0.0, a, b] for _, a, b in SPECIAL_ORIENTATIONS])
    return names, inverse(g, pose), pose


def height_branches(g: Geometry, alpha: np.ndarray, beta: np.ndarray, leg: int, l: float) -> np.ndarray:
    """The two z ``(..., 2)`` (complex) with leg ``leg`` of length ``l`` at orientation
    (alpha, beta): (T1) is the quadratic z^2 + 2 w z + c = 0 with w = (R B_i)_z,
    c = |R B_i - A_i|^2 - l^2."""
    A, B = g
    R = rotation(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
    b3 = np.array([B[leg, 0], B[leg, 1], 0.0])
    a3 = np.array([A[leg, 0], A[leg, 1], 0.0])
    rb = np.einsum("...jk,k->...j", R, b3)
    w = rb[..., 2]
    c = np.sum((rb - a3) ** 2, -1) - l**2
    root = np.sqrt(w.astype(complex) ** 2 - c)
    return np.stack([-w + root, -w - root], -1)


def relative_residuals(g: Geometry, l: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """|(T1) residual| / (|P + R B_i - A_i|^2 + l_i^2), ``(*batch, 3)``: the residual on
    the scale of the terms it cancels (far complex solutions have huge terms)."""
    v = leg_vectors(g, np.asarray(pose, dtype=complex))
    with np.errstate(all="ignore"):
        r = np.abs(np.sum(v**2, -1) - np.asarray(l) ** 2)
        return r / (np.sum(np.abs(v) ** 2, -1) + np.asarray(l) ** 2)
