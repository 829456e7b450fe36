"""Second-order Taylor stability analysis of isolated singularities (thesis 3.6.1, 3.5.2).

A 2-DOF mechanism with inputs x, outputs y = (y1, y2) and geometric parameters g has the
constraints f(x, y, g) = 0 (3.55) and the parallel-singularity locus S(y, g) = det df/dy = 0
(3.56)-(3.57). At an isolated point y0 of the locus for the non-generic geometry g0 the
gradient dS/dy vanishes (3.59), and S near (y0, g0) is approximated by its second-order
Taylor expansion (3.58). With the Hessian H partitioned as (3.61), the perturbed locus near
y0 is the conic (3.62)

    [dy, 1] C [dy, 1]^T = 0,   C = [[H11/2, K], [K^T, u]],
    K = H12 dg / 2,   u = (dg^T H22 / 2 + S_g) dg                       (3.63)

For det H11 > 0 it is an ellipse, real when omega = c11 det C < 0 (the isolated point opens
into a small closed curve, whose image in the input plane is a multi-cusped curve: two
cusps for a lips, three for a deltoid) and imaginary when omega > 0 (the point disappears).
omega is a quadratic polynomial in the perturbation: omega(dp) = dp^T Q dp + L . dp.

A :class:`Model` gives the 2 x 2 matrix df/dy(y, g) as a complex-analytic function, so that
first derivatives are exact by the complex step and second ones combine it with a central
difference (about 10 significant digits). Everything else here is model-independent.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kinematics._contour import zero_contours

#: complex step and central-difference step (relative to the scale of each variable)
COMPLEX_STEP = 1e-30
CENTRAL_STEP = 1e-5


@dataclass(frozen=True)
class Model:
    """A 2-DOF mechanism in the form of 3.6.1.

    ``y_names``: the two outputs; ``g_names``: the geometric parameters g (thesis order);
    ``jacobian(y, g)``: df/dy ``(..., 2, 2)`` for ``y (..., 2)``, ``g (..., d)``, written with
    operations that accept complex arrays (no abs, no conj); ``inverse(y, g)``: the inputs x
    ``(..., 2)`` of outputs y (to map curves to the input plane); ``x_names``: the inputs.
    """

    y_names: tuple[str, str]
    g_names: tuple[str, ...]
    x_names: tuple[str, str]
    jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray]
    inverse: Callable[[np.ndarray, np.ndarray], np.ndarray]

    def S(self, y: np.ndarray, g: np.ndarray) -> np.ndarray:
        """S(y, g) = det df/dy (3.57), ``(...,)``."""
        j = self.jacobian(y, g)
        return j[..., 0, 0] * j[..., 1, 1] - j[..., 0, 1] * j[..., 1, 0]


@dataclass(frozen=True)
class Expansion:
    """S and its derivatives at (y0, g0) over z = (y, g): value ``S0``, gradient ``grad``
    ``(2 + d,)`` and symmetric Hessian ``H`` ``(2 + d, 2 + d)``."""

    S0: float
    grad: np.ndarray
    H: np.ndarray


@dataclass(frozen=True)
class Analysis:
    """The Taylor analysis of 3.6.1 for the perturbed parameters ``perturb`` (indices into g).

    ``y0``: the critical point used (refined); ``grad_y``: dS/dy at y0 (zero at an isolated
    point, 3.59); ``S0``: S(y0, g0); ``H11_half`` (2, 2); ``K`` (2, p): K = K dp; ``u_linear``
    (p,) = S_g; ``u_quadratic`` (p, p) = H22/2; ``omega_quadratic`` Q (p, p) and
    ``omega_linear`` L (p,); ``status``: "isolated" (det H11 > 0, the method applies),
    "crossing" (det H11 < 0: two branches cross at y0, the conic is a hyperbola), "degenerate"
    (det H11 = 0, e.g. a line of critical points) or "not-critical" (dS/dy != 0: y0 lies on
    a regular curve of the locus, the exception of 3.6.4).
    """

    y0: np.ndarray
    grad_y: np.ndarray
    S0: float
    H11_half: np.ndarray
    K: np.ndarray
    u_linear: np.ndarray
    u_quadratic: np.ndarray
    omega_quadratic: np.ndarray
    omega_linear: np.ndarray
    status: str
    perturb: tuple[int, ...]

    def omega(self, dp: np.ndarray) -> np.ndarray:
        """omega = c11 det C for perturbations ``dp (..., p)``."""
        dp = np.asarray(dp, dtype=float)
        return np.einsum("...i,ij,...j->...", dp, self.omega_quadratic, dp) + dp @ self.omega_linear

    def conic(self, dp: np.ndarray) -> np.ndarray:
        """The 3 x 3 matrix C of (3.62) for one perturbation ``dp (p,)``."""
        k = self.K @ np.asarray(dp, dtype=float)
        u = float(dp @ self.u_quadratic @ dp + self.u_linear @ dp)
        C = np.zeros((3, 3))
        C[:2, :2] = self.H11_half
        C[:2, 2] = C[2, :2] = k
        C[2, 2] = u
        return C


def _scales(z: np.ndarray) -> np.ndarray:
    return np.maximum(np.abs(z), 1.0)


def expand(model: Model, y0: np.ndarray, g0: np.ndarray) -> Expansion:
    """Value, gradient (complex step) and Hessian (complex step of a central difference) of S
    over z = (y, g) at (y0, g0)."""
    z0 = np.concatenate([np.asarray(y0, float), np.asarray(g0, float)])
    n = len(z0)

    def S(z: np.ndarray) -> np.ndarray:
        return model.S(z[..., :2], z[..., 2:])

    eye = np.eye(n)
    hs = COMPLEX_STEP * _scales(z0)
    grad = np.imag(S(z0 + 1j * hs[:, None] * eye)) / hs
    hc = CENTRAL_STEP * _scales(z0)
    # H[i, j]: dS/dz_j by the complex step at z0 +- hc_i e_i, then a central difference in z_i
    plus = z0[None, None, :] + hc[:, None, None] * eye[:, None, :] + 1j * hs[None, :, None] * eye[None, :, :]
    minus = z0[None, None, :] - hc[:, None, None] * eye[:, None, :] + 1j * hs[None, :, None] * eye[None, :, :]
    dplus = np.imag(S(plus)) / hs[None, :]
    dminus = np.imag(S(minus)) / hs[None, :]
    H = (dplus - dminus) / (2 * hc[:, None])
    H = 0.5 * (H + H.T)
    return Expansion(S0=float(np.real(S(z0))), grad=grad, H=H)


def refine_critical(model: Model, y0: np.ndarray, g: np.ndarray, steps: int = 8) -> tuple[np.ndarray, bool]:
    """Newton on dS/dy = 0 from ``y0`` (the isolated point of the locus for geometry ``g``);
    returns the point and whether it converged within 0.05 of ``y0``."""
    y = np.asarray(y0, dtype=float).copy()
    g = np.asarray(g, dtype=float)
    for _ in range(steps):
        e = expand(model, y, g)
        step = np.linalg.lstsq(e.H[:2, :2], e.grad[:2], rcond=None)[0]
        y = y - step
        if np.linalg.norm(step) < 1e-14 * max(1.0, float(np.linalg.norm(y))):
            break
    e = expand(model, y, g)
    scale = max(float(np.abs(e.H[:2, :2]).max()), 1e-300)
    ok = np.linalg.norm(y - y0) < 0.05 and np.linalg.norm(e.grad[:2]) < 1e-7 * scale
    return y, bool(ok)


def analyse(model: Model, y0: np.ndarray, g0: np.ndarray, perturb: tuple[int, ...]) -> Analysis:
    """The conic (3.62)-(3.63) and omega for the parameters ``perturb`` (indices into g)."""
    y0 = np.asarray(y0, dtype=float)
    y_star, converged = refine_critical(model, y0, g0)
    y_use = y_star if converged else y0
    e = expand(model, y_use, g0)
    p = list(perturb)
    idx = [2 + i for i in p]
    H11 = e.H[:2, :2]
    A = 0.5 * H11
    Kmat = 0.5 * e.H[np.ix_([0, 1], idx)]
    u_lin = e.grad[idx]
    u_quad = 0.5 * e.H[np.ix_(idx, idx)]
    detA = float(np.linalg.det(A))
    adj = np.array([[A[1, 1], -A[0, 1]], [-A[1, 0], A[0, 0]]])
    c11 = float(A[0, 0])
    Q = c11 * (detA * u_quad - Kmat.T @ adj @ Kmat)
    L = c11 * detA * u_lin
    scale = max(float(np.abs(H11).max()), 1e-300)
    grad_y = e.grad[:2]
    if not converged and np.linalg.norm(grad_y) > 1e-7 * max(scale, float(np.abs(e.grad).max())):
        status = "not-critical"
    elif abs(detA) <= 1e-8 * scale**2:
        status = "degenerate"
    elif detA < 0:
        status = "crossing"
    else:
        status = "isolated"
    return Analysis(
        y0=y_use,
        grad_y=grad_y,
        S0=e.S0,
        H11_half=A,
        K=Kmat,
        u_linear=u_lin,
        u_quadratic=u_quad,
        omega_quadratic=0.5 * (Q + Q.T),
        omega_linear=L,
        status=status,
        perturb=tuple(p),
    )


def perturbed(g0: np.ndarray, perturb: tuple[int, ...], dp: np.ndarray) -> np.ndarray:
    """g0 + dg with dg zero except at ``perturb``."""
    g = np.asarray(g0, dtype=float).copy()
    g[list(perturb)] += np.asarray(dp, dtype=float)
    return g


def exact_extremum(model: Model, y0: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, float, bool]:
    """Brute force on the exact locus: the critical point y* of S(., g) near y0 and S(y*, g).
    A closed curve of the exact locus surrounds y* iff S(y*) has the sign opposite to the
    curvature (H11) there."""
    y, ok = refine_critical(model, y0, g, steps=20)
    return y, float(np.real(model.S(y, np.asarray(g, float)))), ok


def exact_has_loop(model: Model, analysis: Analysis, g0: np.ndarray, dp: np.ndarray) -> bool | None:
    """Brute force: does the exact locus for g0 + dp have a small closed curve around y0?
    None when no critical point of S is found near y0 (the expansion is out of range)."""
    g = perturbed(g0, analysis.perturb, dp)
    y, s, ok = exact_extremum(model, analysis.y0, g)
    if not ok:
        return None
    return bool(s * analysis.H11_half[0, 0] < 0)


def ellipse_points(analysis: Analysis, dp: np.ndarray, n: int = 181) -> np.ndarray:
    """Points ``(n, 2)`` of the predicted real ellipse (3.62) in the output plane, empty
    ``(0, 2)`` when it is imaginary or not an ellipse."""
    A = analysis.H11_half
    k = analysis.K @ np.asarray(dp, float)
    u = float(dp @ analysis.u_quadratic @ dp + analysis.u_linear @ dp)
    if np.linalg.det(A) <= 0:
        return np.zeros((0, 2))
    c = -np.linalg.solve(A, k)
    r = float(k @ np.linalg.solve(A, k) - u)  # (dy - c)^T A (dy - c) = r
    w, v = np.linalg.eigh(A)
    if r / w[0] <= 0:
        return np.zeros((0, 2))
    t = np.linspace(0, 2 * np.pi, n)
    axes = np.sqrt(r / w)
    pts = v @ np.stack([axes[0] * np.cos(t), axes[1] * np.sin(t)])  # (2, n)
    return analysis.y0 + c + pts.T


def exact_loop(model: Model, analysis: Analysis, g0: np.ndarray, dp: np.ndarray, n: int = 161) -> np.ndarray:
    """The exact perturbed locus near y0 (brute force, marching squares on S(., g0 + dp)):
    the closed polyline ``(k, 2)`` around the critical point, empty if none. The box is
    three times the predicted ellipse (or 1e-2 when it is imaginary)."""
    g = perturbed(g0, analysis.perturb, dp)
    pred = ellipse_points(analysis, dp)
    half = 3.0 * float(np.abs(pred - analysis.y0).max()) if len(pred) else 1e-2
    y, _, _ = exact_extremum(model, analysis.y0, g)
    u = np.linspace(y[0] - half, y[0] + half, n)
    v = np.linspace(y[1] - half, y[1] + half, n)
    U, V = np.meshgrid(u, v, indexing="ij")
    s = np.real(model.S(np.stack([U, V], -1), g))
    lines = [
        ln
        for ln in zero_contours(s, u, v)
        if len(ln) > 8 and np.allclose(ln[0], ln[-1], atol=1e-9 * half + 1e-15)
    ]
    if not lines:
        return np.zeros((0, 2))
    return min(lines, key=lambda ln: float(np.linalg.norm(ln.mean(axis=0) - y)))


def cusp_count(model: Model, g: np.ndarray, loop: np.ndarray) -> int:
    """Cusps of the image of a closed singular curve ``loop (k, 2)`` in the input plane: the
    points where its tangent lies in the kernel of df/dy (the input velocity vanishes),
    counted as sign changes of det[tangent, kernel] around the loop. The kernel is a line
    field: its direction is kept continuous along the loop, and the wrap-around compares
    with the first point through that continuation (a half turn of the field flips it)."""
    if len(loop) < 8:
        return 0
    pts = loop[:-1] if np.allclose(loop[0], loop[-1]) else loop
    tangent = np.roll(pts, -1, axis=0) - np.roll(pts, 1, axis=0)
    J = np.real(model.jacobian(pts, np.broadcast_to(np.asarray(g, float), (len(pts), len(g)))))
    # the right singular vector of the smallest singular value spans the kernel
    _, _, vt = np.linalg.svd(J)
    kernel = vt[:, 1, :].copy()
    for i in range(1, len(kernel)):
        if kernel[i] @ kernel[i - 1] < 0:
            kernel[i] = -kernel[i]
    d = tangent[:, 0] * kernel[:, 1] - tangent[:, 1] * kernel[:, 0]
    flip = -1.0 if kernel[-1] @ kernel[0] < 0 else 1.0
    changes = int(np.sum(np.sign(d[1:]) != np.sign(d[:-1])))
    changes += int(np.sign(d[-1]) != np.sign(flip * d[0]))
    return changes
