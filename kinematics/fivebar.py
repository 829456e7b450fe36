"""The planar 5R (five-bar) parallel robot of PaRoLa (thesis 4.3.1, figs. 4.3b, 4.11-4.14).

Frames and units: fixed joints A1 = (0, 0), A2 = (d, 0); actuated angles theta1, theta2 (rad,
from +x) of the proximal links l1 (at A1) and l4 (at A2): B1 = l1 (cos theta1, sin theta1),
B2 = A2 + l4 (cos theta2, sin theta2); distal links l2 = |B1 P|, l3 = |B2 P|; pose (x, y) of
the end effector P. Lengths in the units of the geometry.

Geometry is the 5-tuple ``g = (l1, l2, l3, l4, d)`` of positive floats, validated by the
caller (``robots.fivebar``).

FK (intersection of the circles (B1, l2) and (B2, l3), the "real plane" of thesis 4.4.3.2):
two assembly modes, complex where the circles do not meet. IK: each leg is a 2R chain with
two elbows, so four working modes. Parallel singularities: P, B1, B2 aligned
(|B1 B2| = l2 + l3 or |l2 - l3|, which is also the border of the region of the joint plane
where the robot cannot be assembled, fig. 4.13). Serial singularities: a leg stretched or
folded (|P - A1| = l1 +- l2, |P - A2| = l4 +- l3): the circles bounding the workspace.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from kinematics._contour import refine_lines, zero_contours

#: Relative tolerance under which two FK solutions count as one (multiplicity 2).
MERGE_TOL = 1e-7
#: |B1 B2| below this (relative to the design scale) makes the FK non-isolated (B1 = B2).
DEGENERATE_TOL = 1e-12

Geometry = tuple[float, float, float, float, float]


def scale_of(g: Geometry) -> float:
    """A length scale of the design (tolerances, plot ranges)."""
    return float(max(g))


@dataclass(frozen=True)
class FiveBarForward:
    """Both FK solutions of a batch: ``pose`` complex ``(*batch, 2, 2)`` (x, y);
    ``real``, bool ``(*batch, 2)``; ``multiplicity`` int ``(*batch, 2)``; ``degenerate`` bool
    ``(*batch,)`` where B1 = B2 (circles concentric: no isolated solution)."""

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    degenerate: np.ndarray


def elbows(g: Geometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """B1 and B2, each ``(*batch, 2)``, for joints ``q (*batch, 2)`` (complex-safe)."""
    l1, _, _, l4, d = g
    t1, t2 = q[..., 0], q[..., 1]
    b1 = np.stack([l1 * np.cos(t1), l1 * np.sin(t1)], axis=-1)
    b2 = np.stack([d + l4 * np.cos(t2), l4 * np.sin(t2)], axis=-1)
    return b1, b2


def circle_intersections(
    c1: np.ndarray, r1: float, c2: np.ndarray, r2: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both intersections of circles (c1, r1), (c2, r2): complex ``(*batch, 2, 2)``.

    Solution 0 lies to the left of c1 -> c2. Returns ``(points, h2, dist)`` where ``h2`` is the
    squared half chord (< 0: complex pair, 0: tangent) and ``dist = |c2 - c1|``.
    """
    w = c2 - c1
    dist = np.hypot(w[..., 0], w[..., 1])
    safe = np.where(dist > 0, dist, 1.0)
    a = (r1**2 - r2**2 + dist**2) / (2 * safe)
    h2 = r1**2 - a**2
    h = np.sqrt(h2.astype(complex))
    ux, uy = w[..., 0] / safe, w[..., 1] / safe
    mx, my = c1[..., 0] + a * ux, c1[..., 1] + a * uy
    p_left = np.stack([mx - h * uy, my + h * ux], axis=-1)
    p_right = np.stack([mx + h * uy, my - h * ux], axis=-1)
    return np.stack([p_left, p_right], axis=-2), h2, dist


def forward(g: Geometry, q: np.ndarray) -> FiveBarForward:
    """FK: both assembly modes for joints ``q (*batch, 2)``. Mode 0 has P to the left of
    B1 -> B2 (the "up" mode for the default design). At a parallel singularity both modes
    coincide (multiplicity 2)."""
    _, l2, l3, _, _ = g
    s = scale_of(g)
    b1, b2 = elbows(g, q)
    p, h2, dist = circle_intersections(b1, l2, b2, l3)
    degenerate = dist <= DEGENERATE_TOL * s
    tangent = np.abs(h2) <= (MERGE_TOL * s) ** 2
    p = np.where(tangent[..., None, None], 0.5 * (p[..., :1, :] + p[..., 1:, :]), p)
    real = np.repeat(((h2 >= 0) | tangent)[..., None], 2, axis=-1)
    p = np.where(real[..., None], p.real + 0j, p)
    mult = np.where(tangent, 2, 1)[..., None] * np.ones(2, dtype=int)
    return FiveBarForward(pose=p, real=real, multiplicity=mult, degenerate=degenerate)


def leg_angles(centre: np.ndarray, a: float, b: float, p: np.ndarray) -> np.ndarray:
    """Both angles of the proximal link of a 2R leg (centre, a, b) reaching ``p``:
    complex ``(*batch, 2)`` = atan2(p - centre) +- acos((a^2 + r^2 - b^2) / (2 a r)).
    Complex where p is out of reach; index 0 is the "+" elbow."""
    dx, dy = p[..., 0] - centre[0], p[..., 1] - centre[1]
    r = np.hypot(dx, dy)
    c = (a**2 + r**2 - b**2) / (2 * a * np.where(r > 0, r, 1.0))
    half = np.arccos(c.astype(complex))
    base = np.arctan2(dy, dx)
    out = np.stack([base + half, base - half], axis=-1)
    real = np.abs(out.imag) <= 1e-12
    out = np.where(real, _wrap(out.real) + 0j, out.real + 1j * out.imag)
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def inverse(g: Geometry, p: np.ndarray) -> np.ndarray:
    """IK: the four working modes, joints complex ``(*batch, 4, 2)`` for ``p (*batch, 2)``.

    Mode ``2 i + j`` uses elbow ``i`` of leg 1 and elbow ``j`` of leg 2 (0: "+", 1: "-" in
    :func:`leg_angles`)."""
    l1, l2, l3, l4, d = g
    t1 = leg_angles(np.array([0.0, 0.0]), l1, l2, p)
    t2 = leg_angles(np.array([d, 0.0]), l4, l3, p)
    return np.stack(
        [np.stack([t1[..., i], t2[..., j]], axis=-1) for i in range(2) for j in range(2)],
        axis=-2,
    )


def constraint_residuals(g: Geometry, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """|P - B1|^2 - l2^2 and |P - B2|^2 - l3^2 (complex-safe), ``(*batch, 2)``."""
    _, l2, l3, _, _ = g
    b1, b2 = elbows(g, q)
    r1 = np.sum((p - b1) ** 2, axis=-1) - l2**2
    r2 = np.sum((p - b2) ** 2, axis=-1) - l3**2
    return np.stack([r1, r2], axis=-1)


def det_parallel(g: Geometry, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """det of the pose Jacobian: cross(P - B1, P - B2); zero at parallel singularities."""
    b1, b2 = elbows(g, q)
    u, v = p - b1, p - b2
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def det_serial(g: Geometry, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Diagonal of the joint Jacobian, ``(*batch, 2)``: cross(B1 - A1, P - B1) and
    cross(B2 - A2, P - B2); a zero entry is a serial singularity of that leg."""
    _, _, _, _, d = g
    b1, b2 = elbows(g, q)
    u1, v1 = b1, p - b1
    u2, v2 = b2 - np.array([d, 0.0]), p - b2
    return np.stack(
        [
            u1[..., 0] * v1[..., 1] - u1[..., 1] * v1[..., 0],
            u2[..., 0] * v2[..., 1] - u2[..., 1] * v2[..., 0],
        ],
        axis=-1,
    )


# ----------------------------------------------------------------------------- singularities


def _torus(n: int) -> np.ndarray:
    return np.linspace(-np.pi, np.pi, n, endpoint=False)


def parallel_curves(g: Geometry, n: int = 181) -> list[tuple[np.ndarray, np.ndarray]]:
    """Parallel singularities in the joint plane, fig. 4.13: polylines of (theta1, theta2)
    where |B1 B2| = l2 + l3 or |l2 - l3|, each with the pose of P there. Returns a list of
    ``(joints (k, 2), pose (k, 2))``. These curves bound the region of the joint plane where
    the robot cannot be assembled."""
    _, l2, l3, _, _ = g
    t = _torus(n)
    T1, T2 = np.meshgrid(t, t, indexing="ij")
    q = np.stack([T1, T2], axis=-1)
    out = []
    for r in (l2 + l3, abs(l2 - l3)):
        if r == 0.0:
            continue  # |B1 B2| = 0 only at isolated points (FK not isolated there)

        def f(qq: np.ndarray, r: float = r) -> np.ndarray:
            b1, b2 = elbows(g, qq)
            return np.sum((b2 - b1) ** 2, axis=-1) - r**2

        for line in refine_lines(zero_contours(f(q), t, t, (True, True)), f, 2 * np.pi / n):
            # contours on the torus come unwrapped: back to [-pi, pi)^2, split where they wrap
            line = _wrap(line)
            jumps = np.flatnonzero(np.abs(np.diff(line, axis=0)).max(axis=-1) > np.pi) + 1
            for piece in np.split(line, jumps):
                if len(piece) < 2:
                    continue
                b1, b2 = elbows(g, piece)
                p, _, _ = circle_intersections(b1, l2, b2, l3)
                out.append((piece, p[..., 0, :].real))
    return out


def serial_curves(g: Geometry, n: int = 361) -> list[tuple[np.ndarray, np.ndarray, str]]:
    """Serial singularities: leg 1 or 2 stretched/folded. For each leg and each of
    |P - A_i| = l_prox + l_dist and |l_prox - l_dist| (a circle of P), returns, per working
    mode of the other leg, ``(joints (k, 2), pose (k, 2), label)`` over the arcs where the
    other leg reaches P."""
    l1, l2, l3, l4, d = g
    t = np.linspace(-np.pi, np.pi, n)
    out = []
    for leg, (centre, prox, dist) in enumerate(((0.0, l1, l2), (d, l4, l3))):
        for name, r, sign in (("stretched", prox + dist, 1.0), ("folded", abs(prox - dist), -1.0)):
            if r == 0.0:
                continue
            p = np.stack([centre + r * np.cos(t), r * np.sin(t)], axis=-1)
            # The proximal angle of the singular leg: along P (stretched) or, folded, along
            # P when prox > dist and opposite otherwise.
            own = t if (sign > 0 or prox > dist) else _wrap(t + np.pi)
            other = (
                leg_angles(np.array([d, 0.0]), l4, l3, p)
                if leg == 0
                else leg_angles(np.array([0.0, 0.0]), l1, l2, p)
            )
            for k in range(2):
                ok = np.abs(other[:, k].imag) <= 1e-12
                q_other = other[:, k].real
                q = np.stack([own, q_other] if leg == 0 else [q_other, own], axis=-1)
                for run in _runs(ok):
                    if len(run) > 1:
                        out.append((q[run], p[run], f"leg {leg + 1} {name}"))
    return out


def _runs(mask: np.ndarray) -> list[np.ndarray]:
    idx = np.nonzero(mask)[0]
    if idx.size == 0:
        return []
    breaks = np.nonzero(np.diff(idx) > 1)[0]
    return np.split(idx, breaks + 1)


def assembly_grid(g: Geometry, n: int = 121) -> tuple[np.ndarray, np.ndarray]:
    """Number of real assembly modes (0 or 2) on an ``n x n`` grid of the joint plane
    [-pi, pi)^2 (fig. 4.13: 0 is the region where the robot cannot be assembled).
    Returns ``(theta (n,), count (n, n))`` with ``count[i, j]`` at (theta[i], theta[j])."""
    _, l2, l3, _, _ = g
    t = _torus(n)
    T1, T2 = np.meshgrid(t, t, indexing="ij")
    b1, b2 = elbows(g, np.stack([T1, T2], axis=-1))
    dist = np.hypot(*(b2 - b1).transpose(2, 0, 1))
    ok = (dist <= l2 + l3) & (dist >= abs(l2 - l3))
    return t, np.where(ok, 2, 0)


# ----------------------------------------------------------------------------- workspace


def workspace_grid(g: Geometry, n: int = 161) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reachable workspace on a square grid around the robot (fig. 4.11): P is reachable iff
    both legs reach it, l1 - l2 <= |P - A1| <= l1 + l2 and likewise for leg 2.
    Returns ``(x (n,), y (n,), mask (n, n))`` with ``mask[i, j]`` at (x[i], y[j])."""
    l1, l2, l3, l4, d = g
    reach = max(l1 + l2, l3 + l4)
    x = np.linspace(min(0.0, d) - reach, max(0.0, d) + reach, n)
    y = np.linspace(-reach, reach, n)
    X, Y = np.meshgrid(x, y, indexing="ij")
    r1 = np.hypot(X, Y)
    r2 = np.hypot(X - d, Y)
    mask = (r1 <= l1 + l2) & (r1 >= abs(l1 - l2)) & (r2 <= l4 + l3) & (r2 >= abs(l4 - l3))
    return x, y, mask


def workspace_components(g: Geometry, n: int = 161) -> int:
    """Number of connected components of the workspace (fig. 4.11b: two once the proximal
    links are short enough), by 8-connected labelling of :func:`workspace_grid`."""
    _, _, mask = workspace_grid(g, n)
    _, count = ndimage.label(mask, structure=np.ones((3, 3), dtype=int))
    return int(count)


def workspace_boundary(g: Geometry, n: int = 361) -> list[np.ndarray]:
    """The workspace border: arcs of the four circles |P - A1| = l1 +- l2, |P - A2| = l4 +- l3
    that lie in the workspace (serial singularities). Polylines ``(k, 2)``."""
    l1, l2, l3, l4, d = g
    t = np.linspace(-np.pi, np.pi, n)
    tol = 1e-9 * scale_of(g)
    out = []
    for cx, r in ((0.0, l1 + l2), (0.0, abs(l1 - l2)), (d, l4 + l3), (d, abs(l4 - l3))):
        if r == 0.0:
            continue
        p = np.stack([cx + r * np.cos(t), r * np.sin(t)], axis=-1)
        r1 = np.hypot(p[:, 0], p[:, 1])
        r2 = np.hypot(p[:, 0] - d, p[:, 1])
        ok = (
            (r1 <= l1 + l2 + tol)
            & (r1 >= abs(l1 - l2) - tol)
            & (r2 <= l4 + l3 + tol)
            & (r2 >= abs(l4 - l3) - tol)
        )
        out.extend(p[run] for run in _runs(ok) if len(run) > 1)
    return out


def real_plane(g: Geometry, q: np.ndarray, n: int = 121) -> dict[str, np.ndarray]:
    """The two circles of the real plane for joints ``q (2,)``: centre B1 radius l2 and
    centre B2 radius l3 (polylines ``(n, 2)``), and their real intersections ``(m, 2)``."""
    _, l2, l3, _, _ = g
    b1, b2 = elbows(g, np.asarray(q, dtype=float))
    t = np.linspace(0, 2 * np.pi, n)
    e = np.stack([np.cos(t), np.sin(t)], axis=-1)
    f = forward(g, np.asarray(q, dtype=float))
    pts = f.pose[f.real].real
    return {"circle1": b1 + l2 * e, "circle2": b2 + l3 * e, "B1": b1, "B2": b2, "intersections": pts}
