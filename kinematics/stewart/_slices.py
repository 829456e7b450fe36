"""Planar slices of the Stewart parallel-singularity locus, in pose space and in joint space."""

from __future__ import annotations

import numpy as np

from kinematics.cancel import checkpoint
from kinematics.stewart import _slice_kernels as _compiled
from kinematics.stewart._legs import det_jpose, inverse, pose_jacobian

#: |det_jpose| below this on a whole slice: the plane is singular everywhere (no curves).
IDENTICALLY_SINGULAR = 1e-10


def singularity_slice_pose(
    a: np.ndarray,
    b: np.ndarray,
    pose: np.ndarray,
    axes: tuple[int, int],
    lo: tuple[float, float],
    hi: tuple[float, float],
    samples: int = 120,
) -> list[np.ndarray]:
    """Planar slice of the parallel-singularity locus det_jpose = 0 in pose space: the two
    coordinates ``axes`` vary over ``[lo, hi]`` (a ``samples x samples`` grid, marching
    squares, then Newton refinement onto the curve), the others stay at ``pose (6,)``.
    Returns polylines ``(k, 6)`` of full poses; none when det_jpose vanishes identically on
    the plane (:data:`IDENTICALLY_SINGULAR`)."""
    from kinematics._contour import refine, zero_contours

    i, k = axes
    u = np.linspace(lo[0], hi[0], samples)
    v = np.linspace(lo[1], hi[1], samples)

    def fun(uv: np.ndarray) -> np.ndarray:
        x = np.broadcast_to(np.asarray(pose, dtype=float), (*uv.shape[:-1], 6)).copy()
        x[..., i] = uv[..., 0]
        x[..., k] = uv[..., 1]
        return det_jpose(a, b, x)

    U, V = np.meshgrid(u, v, indexing="ij")
    f = fun(np.stack([U, V], axis=-1))
    if np.max(np.abs(f)) < IDENTICALLY_SINGULAR:
        # det vanishes on the whole plane (e.g. the double ring with R = I): no curve to draw.
        return []
    step = min(u[1] - u[0], v[1] - v[0])
    out = []
    for line in zero_contours(f, u, v):
        pts = refine(line, fun, step)
        x = np.broadcast_to(np.asarray(pose, dtype=float), (len(pts), 6)).copy()
        x[:, i], x[:, k] = pts[:, 0], pts[:, 1]
        out.append(x)
    return out


def _slice_system(
    a: np.ndarray, b: np.ndarray, rho0: np.ndarray, fixed: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """G(x) = [rho_fixed(x) - rho0_fixed, det_jpose(x)] and its 5 x 6 Jacobian (the det row
    by central differences), for poses ``x (6,)``. The reference of the compiled
    :func:`kinematics.stewart._slice_kernels.slice_system`, which the slice uses."""
    Jr = pose_jacobian(a, b, x)[fixed]
    h = 1e-6
    xs = np.concatenate([x + h * np.eye(6), x - h * np.eye(6), x[None]], axis=0)
    d = det_jpose(a, b, xs)
    grad = (d[:6] - d[6:12]) / (2 * h)
    G = np.concatenate([inverse(a, b, x)[fixed] - rho0[fixed], [d[12]]])
    return G, np.vstack([Jr, grad[None]])


def singularity_slice_joints(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    axes: tuple[int, int],
    seeds: np.ndarray,
    lo: float,
    hi: float,
    step: float = 0.01,
    max_points: int = 1500,
) -> list[np.ndarray]:
    """Slice of the singularity hypersurface in joint space: the curve of joints with
    rho_m = rho0_m for m not in ``axes`` where some assembly mode is singular.

    In pose space the curve is {x : rho_m(x) = rho0_m (4 legs), det_jpose(x) = 0}; from each
    seed pose ``seeds (s, 6)`` (e.g. the real assembly modes at rho0) a min-norm Newton walk
    reaches it and pseudo-arclength continuation (step ``step`` in pose space) traces it in
    both directions until it closes, leaves the joint box ``[lo, hi]^2`` (with a margin) or
    uses ``max_points``. Returns pose polylines ``(k, 6)`` (map them to joints with
    :func:`inverse`). Seeds whose walk lands outside the joint box are skipped; components
    not reachable from a seed are not found. The walk and the continuation run compiled
    (:mod:`kinematics.stewart._slice_kernels`, without the GIL); cancellation
    (:func:`kinematics.cancel.checkpoint`) is looked at between seeds.
    """
    a, b, rho0 = (np.ascontiguousarray(v, dtype=float) for v in (a, b, rho0))
    fixed = np.array([m for m in range(6) if m not in axes])
    axes_arr = np.array(axes, dtype=np.int64)
    curves: list[np.ndarray] = []
    margin = 0.25 * (hi - lo)
    for seed in np.asarray(seeds, dtype=float):
        checkpoint()
        x = seed.copy()
        ok = False
        for _ in range(60):
            G, J = _compiled.slice_system(a, b, rho0, fixed, x)
            if np.max(np.abs(G)) < 1e-11:
                ok = True
                break
            dx = np.linalg.lstsq(J, G, rcond=None)[0]
            n = np.linalg.norm(dx)
            if n > 0.05:
                dx *= 0.05 / n
            x = x - dx
        if not ok or not np.all(np.isfinite(x)):
            continue
        r = inverse(a, b, x)[list(axes)]
        if np.any(r < lo) or np.any(r > hi):
            continue  # landed outside the joint box: a curve there is not drawn
        if any(np.min(np.linalg.norm(c - x, axis=-1)) < 3 * step for c in curves):
            continue
        curves.append(
            _compiled.trace(a, b, rho0, fixed, axes_arr, x, lo - margin, hi + margin, step, max_points)
        )
    return [c for c in curves if len(c) >= 2]


def _trace_reference(
    a: np.ndarray,
    b: np.ndarray,
    rho0: np.ndarray,
    fixed: np.ndarray,
    axes: tuple[int, int],
    x0: np.ndarray,
    lo: float,
    hi: float,
    step: float,
    max_points: int,
) -> np.ndarray:
    """Pseudo-arclength continuation of the 1-D solution set of :func:`_slice_system`: the
    Python reference of :func:`kinematics.stewart._slice_kernels.trace` (a test compares
    them; 1.1-1.5 s of Python per lab slice, which is why the slice runs compiled)."""
    branches = []
    for direction in (1.0, -1.0):
        pts = [x0]
        x = x0.copy()
        _, J = _slice_system(a, b, rho0, fixed, x)
        t = np.linalg.svd(J)[2][-1] * direction
        h = step
        closed = False
        while len(pts) < max_points // 2 and h > step * 1e-3:
            checkpoint()
            xp = x + h * t
            y = xp.copy()
            conv = False
            for _ in range(8):
                G, J = _slice_system(a, b, rho0, fixed, y)
                A = np.vstack([J, t[None]])
                rhs = np.concatenate([G, [t @ (y - xp)]])
                dy = np.linalg.solve(A, rhs) if abs(np.linalg.det(A)) > 1e-300 else np.full(6, np.nan)
                y = y - dy
                if not np.all(np.isfinite(y)):
                    break
                if np.linalg.norm(dy) < 1e-11:
                    conv = True
                    break
            if not conv or np.linalg.norm(y - x) > 2 * h:
                h *= 0.5
                continue
            tn = np.linalg.svd(J)[2][-1]
            t = tn if tn @ t > 0 else -tn
            x = y
            pts.append(x.copy())
            h = min(h * 1.3, step)
            r = inverse(a, b, x)[list(axes)]
            if np.any(r < lo) or np.any(r > hi):
                break
            if len(pts) > 10 and np.linalg.norm(x - x0) < 0.8 * step:
                pts.append(x0.copy())
                closed = True
                break
        branches.append(np.array(pts))
        if closed:
            return branches[0]
    return np.concatenate([branches[1][::-1], branches[0][1:]], axis=0)
