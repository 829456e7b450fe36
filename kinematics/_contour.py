"""Zero-level curves of a sampled function of two variables (marching squares), shared by
the planar robots (singularity slices, workspace boundaries).

:func:`zero_contours` returns polylines on a grid; callers refine the points onto the exact
curve with :func:`refine` (Newton steps along the gradient) so the grid only decides the
topology, not the accuracy.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def zero_contours(
    f: np.ndarray, u: np.ndarray, v: np.ndarray, periodic: tuple[bool, bool] = (False, False)
) -> list[np.ndarray]:
    """Polylines ``(k, 2)`` of (u, v) where the sampled ``f (len(u), len(v))`` changes sign.

    ``periodic[0]`` (``[1]``): the grid wraps along u (v); then ``u`` (``v``) must not repeat
    its first sample at the end and the spacing across the seam is taken equal to the last
    step. Points on a periodic seam get the unwrapped coordinate, so a closed curve around
    the torus comes back shifted by the period. Saddle cells are resolved by the cell mean.
    """
    f = np.asarray(f, dtype=float)
    nu, nv = f.shape
    pu, pv = periodic
    uu = np.append(u, u[-1] + (u[-1] - u[-2])) if pu else np.asarray(u, dtype=float)
    vv = np.append(v, v[-1] + (v[-1] - v[-2])) if pv else np.asarray(v, dtype=float)
    fe = f
    if pu:
        fe = np.concatenate([fe, fe[:1]], axis=0)
    if pv:
        fe = np.concatenate([fe, fe[:, :1]], axis=1)
    mu, mv = fe.shape
    fin = np.isfinite(fe)
    pos = fe > 0

    # Edge ids: horizontal edges (i, j)-(i, j+1) -> i * (mv - 1) + j; vertical edges
    # (i, j)-(i+1, j) -> nh + i * mv + j. Periodic seams map to the first row/column.
    nh = mu * (mv - 1)

    def hid(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        if pu:
            i = np.where(i == mu - 1, 0, i)
        return i * (mv - 1) + j

    def vid(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        if pv:
            j = np.where(j == mv - 1, 0, j)
        return nh + i * mv + j

    # Crossing point of every edge that changes sign.
    with np.errstate(divide="ignore", invalid="ignore"):
        th = fe[:, :-1] / (fe[:, :-1] - fe[:, 1:])
        tv = fe[:-1, :] / (fe[:-1, :] - fe[1:, :])
    cross_h = (pos[:, :-1] != pos[:, 1:]) & fin[:, :-1] & fin[:, 1:]
    cross_v = (pos[:-1, :] != pos[1:, :]) & fin[:-1, :] & fin[1:, :]
    point: dict[int, tuple[float, float]] = {}
    ii, jj = np.nonzero(cross_h)
    for i, j, e in zip(ii, jj, hid(ii, jj), strict=True):
        t = th[i, j]
        point.setdefault(int(e), (uu[i], vv[j] + t * (vv[j + 1] - vv[j])))
    ii, jj = np.nonzero(cross_v)
    for i, j, e in zip(ii, jj, vid(ii, jj), strict=True):
        t = tv[i, j]
        point.setdefault(int(e), (uu[i] + t * (uu[i + 1] - uu[i]), vv[j]))

    # Segments per cell (corners 0:(i,j) 1:(i,j+1) 2:(i+1,j+1) 3:(i+1,j)).
    gi, gj = np.meshgrid(np.arange(mu - 1), np.arange(mv - 1), indexing="ij")
    ci, cj = gi.ravel(), gj.ravel()
    edges = np.stack(
        [hid(ci, cj), vid(ci, cj + 1), hid(ci + 1, cj), vid(ci, cj)], axis=-1
    )  # bottom(0-1), right(1-2), top(3-2), left(0-3)
    crosses = np.stack([cross_h[ci, cj], cross_v[ci, cj + 1], cross_h[ci + 1, cj], cross_v[ci, cj]], axis=-1)
    # Cells with an undefined corner (NaN: outside the domain of f) draw nothing.
    ncross = np.where(
        fin[ci, cj] & fin[ci, cj + 1] & fin[ci + 1, cj + 1] & fin[ci + 1, cj], crosses.sum(axis=-1), 0
    )
    centre = 0.25 * (fe[ci, cj] + fe[ci, cj + 1] + fe[ci + 1, cj + 1] + fe[ci + 1, cj])
    segments: list[tuple[int, int]] = []
    for k in np.nonzero(ncross == 2)[0]:
        a, b = edges[k][crosses[k]]
        segments.append((int(a), int(b)))
    for k in np.nonzero(ncross == 4)[0]:
        e = edges[k]
        # Corner 0 sign equal to the centre sign: 0 is connected to the centre, so cut the
        # corners 1 and 3 off; else cut corners 0 and 2 off.
        if (fe[ci[k], cj[k]] > 0) == (centre[k] > 0):
            segments += [(int(e[0]), int(e[1])), (int(e[2]), int(e[3]))]
        else:
            segments += [(int(e[3]), int(e[0])), (int(e[1]), int(e[2]))]

    # Link segments sharing an edge into polylines.
    touching: dict[int, list[int]] = {}
    for s, (a, b) in enumerate(segments):
        touching.setdefault(a, []).append(s)
        touching.setdefault(b, []).append(s)
    used = np.zeros(len(segments), dtype=bool)
    lines: list[np.ndarray] = []

    def walk(start_seg: int, start_edge: int) -> list[int]:
        chain = [start_edge]
        s, e = start_seg, start_edge
        while True:
            used[s] = True
            a, b = segments[s]
            e = b if a == e else a
            chain.append(e)
            nxt = [t for t in touching[e] if not used[t]]
            if not nxt:
                return chain
            s = nxt[0]

    # Open chains first (they start at an edge touched by one segment), then loops.
    for e, segs in touching.items():
        if len(segs) == 1 and not used[segs[0]]:
            lines.append(_coords(walk(segs[0], e), point, uu, vv, pu, pv))
    for s in range(len(segments)):
        if not used[s]:
            chain = walk(s, segments[s][0])
            lines.append(_coords(chain, point, uu, vv, pu, pv))
    return [ln for ln in lines if len(ln) >= 2]


def _coords(
    chain: list[int],
    point: dict[int, tuple[float, float]],
    uu: np.ndarray,
    vv: np.ndarray,
    pu: bool,
    pv: bool,
) -> np.ndarray:
    pts = np.array([point[e] for e in chain], dtype=float)
    # Unwrap across periodic seams so the polyline is continuous.
    for axis, periodic, grid in ((0, pu, uu), (1, pv, vv)):
        if periodic and len(pts) > 1:
            period = grid[-1] - grid[0]
            d = np.diff(pts[:, axis])
            jumps = np.round(d / period)
            pts[1:, axis] -= np.cumsum(jumps) * period
    return pts


def refine(
    points: np.ndarray,
    fun: Callable[[np.ndarray], np.ndarray],
    step: float,
    iterations: int = 4,
) -> np.ndarray:
    """Newton steps along the gradient moving ``points (k, 2)`` onto ``fun(points) = 0``.

    ``fun`` maps ``(k, 2)`` to ``(k,)``; the gradient is a central difference with spacing
    ``step * 1e-4``. A step larger than ``step`` is rejected (the point stays), so points never
    jump to another branch. Returns a new array.
    """
    p = np.array(points, dtype=float)
    h = step * 1e-4
    for _ in range(iterations):
        f0 = fun(p)
        gu = (fun(p + [h, 0.0]) - fun(p - [h, 0.0])) / (2 * h)
        gv = (fun(p + [0.0, h]) - fun(p - [0.0, h])) / (2 * h)
        g2 = gu**2 + gv**2
        with np.errstate(divide="ignore", invalid="ignore"):
            du = np.where(g2 > 0, -f0 * gu / g2, 0.0)
            dv = np.where(g2 > 0, -f0 * gv / g2, 0.0)
        ok = np.hypot(du, dv) <= step
        p[ok, 0] += du[ok]
        p[ok, 1] += dv[ok]
    return p


def refine_lines(
    lines: list[np.ndarray], fun: Callable[[np.ndarray], np.ndarray], step: float, iterations: int = 4
) -> list[np.ndarray]:
    """:func:`refine` applied to all polylines at once (one batched call per iteration)."""
    if not lines:
        return []
    sizes = np.cumsum([len(ln) for ln in lines])[:-1]
    return np.split(refine(np.concatenate(lines), fun, step, iterations), sizes)
