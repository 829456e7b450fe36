"""The planar 3RRR parallel robot (thesis 7.3.3, fig. 7.13, eqs. 7.17-7.19; PaRoLa 4.3.1).

Frames and units: fixed joints O1 = (0, 0), O2 = (c2x, 0), O3 = (c3x, c3y); actuated angles
alpha_j (rad, from +x) of the proximal links a_j: A_j = O_j + a_j (cos alpha_j, sin alpha_j);
distal links b_j = |A_j B_j|; the platform is the equilateral triangle B1 B2 B3 of side h with
centre P = (x, y) and orientation phi: B_j = P - (h / sqrt 3) (cos(phi + t_j), sin(phi + t_j)),
t = (pi/6, 5 pi/6, -pi/2), exactly as in eqs. (7.17)-(7.19). Lengths in metres for the thesis
design.

Geometry is ``g = (a (3,), b (3,), h, c2x, c3x, c3y)`` (arrays of floats), validated by the
caller (``robots.threerrr``).

FK: with the A_j known it is the three-circle problem of the 3RPR (legs of length b_j), so up
to six assembly modes from the sextic of :func:`kinematics.threerpr.sextic`. IK: two elbows per
leg, eight working modes. Parallel singularities: the three distal lines A_j B_j concurrent
or parallel; serial: a leg stretched or folded (A_j on the line O_j B_j).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from kinematics._contour import refine_lines, zero_contours
from kinematics._cusps import is_triple, newton_cusp, reversals
from kinematics.cancel import checkpoint
from kinematics.fivebar import leg_angles
from kinematics.threerpr import ThreeCircleForward, circle_fk, pose_jacobian, pose_jacobian_det, rotate

#: one singularity polyline of a slice: (type, joints (k, 3), pose (k, 3))
SliceCurve = tuple[Literal["parallel", "serial"], np.ndarray, np.ndarray]

#: Directions t_j of the platform joints (7.17)-(7.19), B_j = P - (h/sqrt 3) e(phi + t_j).
PLATFORM_ANGLES = (np.pi / 6, 5 * np.pi / 6, -np.pi / 2)

Geometry = tuple[np.ndarray, np.ndarray, float, float, float, float]


def base_points(g: Geometry) -> np.ndarray:
    """O1, O2, O3 as ``(3, 2)``."""
    _, _, _, c2x, c3x, c3y = g
    return np.array([[0.0, 0.0], [c2x, 0.0], [c3x, c3y]])


def platform_points(g: Geometry) -> np.ndarray:
    """B_j - P at phi = 0, ``(3, 2)``."""
    h = g[2]
    t = np.array(PLATFORM_ANGLES)
    return -(h / np.sqrt(3.0)) * np.stack([np.cos(t), np.sin(t)], axis=-1)


def scale_of(g: Geometry) -> float:
    a, b, h, c2x, c3x, c3y = g
    return float(max(np.max(a), np.max(b), h, abs(c2x), abs(c3x), abs(c3y)))


def elbows(g: Geometry, alpha: np.ndarray) -> np.ndarray:
    """A_j ``(*batch, 3, 2)`` for joints ``alpha (*batch, 3)``."""
    a = np.asarray(g[0])
    e = np.stack([np.cos(alpha), np.sin(alpha)], axis=-1)
    return base_points(g) + a[:, None] * e


def platform_joints(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """B_j ``(*batch, 3, 2)`` for ``pose (*batch, 3)`` = (x, y, phi)."""
    return pose[..., None, :2] + rotate(platform_points(g), pose[..., None, 2])


def forward(g: Geometry, alpha: np.ndarray, ordered: bool = True) -> ThreeCircleForward:
    """FK: all six assembly modes (x, y, phi) for ``alpha (*batch, 3)``, complex included
    (``ordered=False``: any solution order, see :func:`kinematics.threerpr.circle_fk`)."""
    b = np.asarray(g[1], dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    rho = np.broadcast_to(b, alpha.shape)
    return circle_fk(elbows(g, alpha), rho, platform_points(g), ordered)


def inverse(g: Geometry, pose: np.ndarray) -> np.ndarray:
    """IK: the eight working modes, joints complex ``(*batch, 8, 3)``. Mode
    ``4 i1 + 2 i2 + i3`` takes elbow ``i_j`` of leg j (0: "+", 1: "-" of
    :func:`kinematics.fivebar.leg_angles`); complex where a leg cannot reach."""
    a, b = np.asarray(g[0]), np.asarray(g[1])
    o = base_points(g)
    bj = platform_joints(g, pose)
    legs = np.stack([leg_angles(o[j], float(a[j]), float(b[j]), bj[..., j, :]) for j in range(3)], axis=-2)
    return legs[..., np.arange(3), _ELBOWS]  # (*batch, 3, 2) -> (*batch, 8, 3)


#: elbow (i1, i2, i3) of each leg in working mode 4 i1 + 2 i2 + i3, ``(8, 3)``
_ELBOWS = np.array([[i, j, k] for i in range(2) for j in range(2) for k in range(2)])


def constraint_residuals(g: Geometry, alpha: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Left-hand sides of (7.17)-(7.19): |B_j - A_j|^2 - b_j^2 (complex-safe), ``(*batch, 3)``."""
    b = np.asarray(g[1])
    d = platform_joints(g, pose) - elbows(g, alpha)
    return np.sum(d**2, axis=-1) - b**2


def det_parallel(g: Geometry, alpha: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """det of the pose Jacobian of (7.17)-(7.19); zero at parallel singularities."""
    return pose_jacobian_det(elbows(g, alpha), platform_points(g), pose)


def det_serial(g: Geometry, alpha: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """cross(A_j - O_j, B_j - A_j) per leg, ``(*batch, 3)``: zero at a serial singularity."""
    aj = elbows(g, alpha)
    u = aj - base_points(g)
    v = platform_joints(g, pose) - aj
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


# ----------------------------------------------------------------------------- slices


def slice_configurations(g: Geometry, fixed: int, value: float, tp: np.ndarray) -> np.ndarray:
    """Poses ``(*batch, 3)`` with alpha_fixed = value, parameterised by ``tp (*batch, 2)`` =
    (theta, phi): B_fixed = A_fixed + b_fixed (cos theta, sin theta)."""
    a, b = np.asarray(g[0]), np.asarray(g[1])
    ak = base_points(g)[fixed] + a[fixed] * np.array([np.cos(value), np.sin(value)])
    theta, phi = tp[..., 0], tp[..., 1]
    bk = ak + b[fixed] * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    xy = bk - rotate(platform_points(g)[fixed], phi)
    return np.concatenate([xy, phi[..., None]], axis=-1)


def _slice_joints(
    g: Geometry, fixed: int, value: float, pose: np.ndarray, mode: tuple[int, int]
) -> np.ndarray:
    """Joints ``(*batch, 3)`` (complex) of the configurations ``pose`` for the elbows
    ``mode`` of the two free legs."""
    q = inverse(g, pose)
    others = [j for j in range(3) if j != fixed]
    bits = [0, 0, 0]
    bits[others[0]], bits[others[1]] = mode
    # the fixed leg's own elbow bit is irrelevant: put its value in directly
    idx = 4 * bits[0] + 2 * bits[1] + bits[2]
    out = q[..., idx, :].copy()
    out[..., fixed] = value
    return out


def _split_wraps(
    joints: np.ndarray, pose: np.ndarray, cols: list[int]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a polyline where a joint angle wraps around +-pi."""
    if len(joints) < 2:
        return []
    jump = np.any(np.abs(np.diff(joints[:, cols], axis=0)) > np.pi, axis=-1)
    cuts = np.nonzero(jump)[0] + 1
    return [(j, p) for j, p in zip(np.split(joints, cuts), np.split(pose, cuts), strict=True) if len(j) > 1]


def slice_curves(g: Geometry, fixed: int, value: float, n: int = 181) -> list[SliceCurve]:
    """Singularity curves in the joint-plane slice alpha_fixed = value (fig. 4.10c):
    ``(type, joints (k, 3), pose (k, 3))`` with type "parallel" or "serial".

    Configurations with alpha_fixed = value form the torus (theta, phi) of
    :func:`slice_configurations`. Parallel: det J_pose = 0, contoured separately for each of
    the four elbow choices of the free legs (defined where both reach). Serial: a free leg
    stretched or folded (|B_j - O_j| = a_j +- b_j, both elbows coincide) or the fixed leg
    aligned (theta = value or value + pi)."""
    a, b = np.asarray(g[0]), np.asarray(g[1])
    t = np.linspace(-np.pi, np.pi, n, endpoint=False)
    T, P = np.meshgrid(t, t, indexing="ij")
    tp = np.stack([T, P], axis=-1)
    others = [j for j in range(3) if j != fixed]
    step = 2 * np.pi / n
    out: list[SliceCurve] = []

    for mode in ((0, 0), (0, 1), (1, 0), (1, 1)):

        def f(tpp: np.ndarray, mode: tuple[int, int] = mode) -> np.ndarray:
            pose = slice_configurations(g, fixed, value, tpp)
            q = _slice_joints(g, fixed, value, pose, mode)
            reach = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
            d = det_parallel(g, q.real, pose)
            return np.where(reach, d, np.nan)

        def finite(x: np.ndarray, f: Callable[[np.ndarray], np.ndarray] = f) -> np.ndarray:
            return np.nan_to_num(f(x))

        lines = zero_contours(f(tp), t, t, (True, True))
        for line in refine_lines(lines, finite, step):
            pose = slice_configurations(g, fixed, value, line)
            q = _slice_joints(g, fixed, value, pose, mode)
            ok = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
            pose[:, 2] = _wrap(pose[:, 2])
            for run in _runs(ok):
                out += [("parallel", j, p) for j, p in _split_wraps(q.real[run], pose[run], others)]

    o = base_points(g)
    for j in others:
        for r in (a[j] + b[j], abs(a[j] - b[j])):

            def fs(tpp: np.ndarray, j: int = j, r: float = r) -> np.ndarray:
                bj = slice_configurations(g, fixed, value, tpp)
                pj = bj[..., :2] + rotate(platform_points(g)[j], bj[..., 2])
                return np.sum((pj - o[j]) ** 2, axis=-1) - r**2

            for line in refine_lines(zero_contours(fs(tp), t, t, (True, True)), fs, step):
                pose = slice_configurations(g, fixed, value, line)
                k = [m for m in others if m != j][0]
                for bit in (0, 1):
                    mode = (0, bit) if others[0] == j else (bit, 0)
                    q = _slice_joints(g, fixed, value, pose, mode)
                    ok = np.all(np.abs(q.imag) <= 1e-6, axis=-1)
                    pose_w = pose.copy()
                    pose_w[:, 2] = _wrap(pose_w[:, 2])
                    for run in _runs(ok):
                        out += [
                            ("serial", jj, pp) for jj, pp in _split_wraps(q.real[run], pose_w[run], [j, k])
                        ]
    return out


def _runs(mask: np.ndarray) -> list[np.ndarray]:
    idx = np.nonzero(mask)[0]
    if idx.size == 0:
        return []
    return [r for r in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1) if len(r) > 1]


def cusps(
    g: Geometry,
    fixed: int,
    value: float,
    curves: list[SliceCurve],
    keep: Callable[[np.ndarray], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Verified cusps of the slice alpha_fixed = value (triple FK solutions, where
    nonsingular assembly-mode changes are possible): joints ``(m, 3)`` and poses ``(m, 3)``.
    ``keep(joints (3,))``: refine only the candidates (reversals of the curves) it accepts."""
    qs: list[np.ndarray] = []
    ps: list[np.ndarray] = []
    parallel = [(q, p) for kind, q, p in curves if kind == "parallel"]
    for q0, p0 in reversals(parallel, [j for j in range(3) if j != fixed]):
        if keep is not None and not keep(q0):
            continue
        checkpoint()  # each candidate is a least-squares refinement
        # start from the vertex and, failing that, from its most singular real FK solution
        f = forward(g, q0)
        sing = np.abs(det_parallel(g, np.broadcast_to(q0, (6, 3)), f.pose.real))
        p1 = f.pose[np.argmin(sing + 1e3 * np.abs(f.pose.imag).sum(axis=-1))].real
        res = refine_cusp(g, fixed, value, q0, p0) or refine_cusp(g, fixed, value, q0, p1)
        if res is not None and all(np.abs(res[0] - q).max() > 1e-6 for q in qs):
            qs.append(res[0])
            ps.append(res[1])
    return np.array(qs).reshape(-1, 3), np.array(ps).reshape(-1, 3)


def refine_cusp(
    g: Geometry, fixed: int, value: float, alpha: np.ndarray, pose: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Newton (:func:`kinematics._cusps.newton_cusp`) from a singular configuration near a
    cusp, on the sheet of its working mode; returns the cusp ``(joints (3,), pose (3,))``
    once the FK there has three solutions within 1e-3 of the cusp pose, else None."""
    q = inverse(g, pose)
    d = np.abs(np.angle(np.exp(1j * (q.real - alpha)))).max(axis=-1) + np.abs(q.imag).max(axis=-1)
    m = int(np.argmin(d))
    bits = (m >> 2 & 1, m >> 1 & 1, m & 1)
    others = [j for j in range(3) if j != fixed]
    mode = (bits[others[0]], bits[others[1]])

    def config(tp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = slice_configurations(g, fixed, value, tp)
        return p, pose_jacobian(
            elbows(g, _slice_joints(g, fixed, value, p, mode).real), platform_points(g), p
        )

    a = np.asarray(g[0])
    ak = base_points(g)[fixed] + a[fixed] * np.array([np.cos(value), np.sin(value)])
    bk = pose[:2] + rotate(platform_points(g)[fixed], pose[2])
    tp = newton_cusp(config, fixed, np.array([np.arctan2(bk[1] - ak[1], bk[0] - ak[0]), pose[2]]))
    if tp is None:
        return None
    pose_c = slice_configurations(g, fixed, value, tp)
    q_c = _slice_joints(g, fixed, value, pose_c, mode)
    if np.any(np.abs(q_c.imag) > 1e-9) or not is_triple(forward(g, q_c.real).pose, pose_c):
        return None
    pose_c[2] = _wrap(pose_c[2])
    return q_c.real, pose_c


def circle_path(centre: np.ndarray, fixed: int, radius: float, steps: int, start: float = 0.0) -> np.ndarray:
    """Joints ``(steps, 3)`` of a circle of ``radius`` around ``centre (3,)`` in the slice
    plane (the joint ``fixed`` stays), closed (last = first), starting at angle ``start``."""
    others = [j for j in range(3) if j != fixed]
    s = start + np.linspace(0.0, 2 * np.pi, steps)
    q = np.repeat(np.asarray(centre, dtype=float)[None, :], steps, axis=0)
    q[:, others[0]] += radius * np.cos(s)
    q[:, others[1]] += radius * np.sin(s)
    return q


# ----------------------------------------------------------------------------- workspace


def workspace_grid(
    g: Geometry, phi: float | None = None, n: int = 121, n_phi: int = 72
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Constant-orientation workspace of P at ``phi`` (fig. 4.10a) or, for ``phi=None``, the
    reachable workspace (some of ``n_phi`` sampled orientations, fig. 4.10b, fig. 7.14
    without interior barriers): P is in it iff every leg reaches its B_j,
    |a_j - b_j| <= |B_j - O_j| <= a_j + b_j. Returns ``(x (n,), y (n,), mask (n, n))``."""
    a, b = np.asarray(g[0]), np.asarray(g[1])
    o = base_points(g)
    reach = float(np.max(a + b))
    x = np.linspace(o[:, 0].min() - reach, o[:, 0].max() + reach, n)
    y = np.linspace(o[:, 1].min() - reach, o[:, 1].max() + reach, n)
    X, Y = np.meshgrid(x, y, indexing="ij")
    phis = np.array([phi]) if phi is not None else np.linspace(-np.pi, np.pi, n_phi, endpoint=False)
    mask = np.zeros(X.shape, dtype=bool)
    plat = platform_points(g)
    for ph in phis:
        rq = rotate(plat, np.array(ph))
        ok = np.ones(X.shape, dtype=bool)
        for j in range(3):
            r = np.hypot(X + rq[j, 0] - o[j, 0], Y + rq[j, 1] - o[j, 1])
            ok &= (r <= a[j] + b[j]) & (r >= abs(a[j] - b[j]))
        mask |= ok
    return x, y, mask


def constant_orientation_singularities(
    g: Geometry, phi: float, mode: int, box: tuple[float, float, float, float], n: int = 161
) -> list[np.ndarray]:
    """Parallel singularities of working mode ``mode`` (0..7) at orientation ``phi`` in the
    task plane: polylines ``(k, 2)`` of P inside ``box``."""
    x = np.linspace(box[0], box[1], n)
    y = np.linspace(box[2], box[3], n)
    X, Y = np.meshgrid(x, y, indexing="ij")

    def f(p: np.ndarray) -> np.ndarray:
        pose = np.concatenate([p, np.full((*p.shape[:-1], 1), phi)], axis=-1)
        q = inverse(g, pose)[..., mode, :]
        ok = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
        return np.where(ok, det_parallel(g, q.real, pose), np.nan)

    step = max(x[1] - x[0], y[1] - y[0])
    lines = zero_contours(f(np.stack([X, Y], axis=-1)), x, y)
    return refine_lines(lines, lambda p: np.nan_to_num(f(p)), step)


def cusp_loop(
    g: Geometry, fixed: int, cusp: np.ndarray, radius: float, steps: int, probe: int = 4000
) -> np.ndarray:
    """A closed circle of ``radius`` around a cusp of the slice, joints ``(steps, 3)``,
    starting inside the thin region with two more real FK solutions (the cusp's wedge,
    found by probing ``probe`` points of the circle). Started there, one of the three
    local solutions comes back as another one after a turn without meeting a singularity
    (the cusp encircling transition)."""
    ring = circle_path(cusp, fixed, radius, probe + 1)[:-1]
    count = forward(g, ring).real.sum(axis=-1)
    wedge = np.nonzero(count == count.max())[0]
    # middle of the longest run of the maximum count (cyclically)
    runs = np.split(wedge, np.nonzero(np.diff(wedge) > 1)[0] + 1)
    if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == probe - 1:
        runs = [np.concatenate([runs[-1] - probe, runs[0]]), *runs[1:-1]]
    run = max(runs, key=len)
    start = 2 * np.pi * run[len(run) // 2] / probe
    return circle_path(cusp, fixed, radius, steps, start=start)
