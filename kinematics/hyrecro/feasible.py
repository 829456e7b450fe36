"""The feasible regions R_f of Algorithm 1 (thesis 5.4.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.hyrecro.common import (
    RF_CHUNK,
    Geometry,
)
from kinematics.hyrecro.ik import _hip_and_leg_A, is_case2, phi_difference_B
from kinematics.hyrecro.modules import (
    phi_limit,
)


@dataclass(frozen=True)
class FeasibleRegion:
    """R_f of one branch: ``points`` ``(k, 2)`` (phi1B, yB) in Case 1 or ``(k, 3)``
    (phi1B, phi2B, yB) in Case 2; ``sigma1`` (0 in Case 2, where it is unused) and
    ``sigma2``; ``samples``: how many points Algorithm 1 drew."""

    sigma1: int
    sigma2: int
    points: np.ndarray
    samples: int


#: the (sigma1, sigma2) branches of the IK in Case 1 and in Case 2 (sigma1 = 0, unused)
CASE1_BRANCHES = ((-1, -1), (-1, 1), (1, -1), (1, 1))
CASE2_BRANCHES = ((0, -1), (0, 1))


def branches(T: np.ndarray) -> list[tuple[int, int]]:
    """The (sigma1, sigma2) branches of the IK at one pose: four in Case 1, two (sigma1 = 0)
    in Case 2 (thesis 5.4.5)."""
    return list(CASE2_BRANCHES if is_case2(T) else CASE1_BRANCHES)


def _y_bounds_cs(g: Geometry, c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`y_bounds` from cos(phi), sin(phi) (no trigonometry on the hot path)."""
    b, p, rho0, drho = g[0], g[1], g[2], g[3]
    rho1 = rho0 + drho
    c2 = (p * c - b) ** 2
    ps = p * np.abs(s)
    return np.sqrt(rho0**2 - c2) + ps, np.sqrt(rho1**2 - c2) - ps


def feasible_region(
    g: Geometry, T: np.ndarray, samples: int, rng: np.random.Generator
) -> list[FeasibleRegion]:
    """Algorithm 1 of thesis 5.4.5, vectorized over the samples, for every branch.

    For one pose ``T`` (4, 4): ``samples`` draws of phi_1B uniform on [phi_min, phi_max]
    (and phi_2B too in Case 2) and of the y_B fraction, shared by the branches (each branch
    is still Algorithm 1 on ``samples`` uniform draws; the trigonometry is done once). Per
    branch: phi_2B by (5.57) in Case 1 (line 4) and the check of line 5, y_B uniform on
    [y_1B(phi_1B) + y_2B(phi_2B) - h, y^_1B + y^_2B - h] (lines 6-8), then phi_1A (5.70),
    phi_2A (5.58), y_A (5.68) and the checks of lines 10-16; sin(theta_A) outside [-1, 1]
    (5.59) is rejected too. Like the sequential algorithm, rejected samples drop out early
    (array compaction). Angle checks |phi| <= phi_max are done as cos(phi) >= cos(phi_max),
    exact because phi_max < pi. The draws are processed in blocks of ``RF_CHUNK``. Every
    stored point admits non-empty y_1A, y_1B ranges (5.78)-(5.79).
    """
    pm = phi_limit(g)
    case2 = bool(is_case2(T))
    brs = branches(T)
    phi1B = rng.uniform(-pm, pm, samples)
    phi2B = rng.uniform(-pm, pm, samples) if case2 else None
    u = rng.random(samples)
    found: list[list[np.ndarray]] = [[] for _ in brs]
    for start in range(0, samples, RF_CHUNK):
        sl = slice(start, min(start + RF_CHUNK, samples))
        p2 = None if phi2B is None else phi2B[sl]
        for i, pts in enumerate(_feasible_block(g, T, pm, brs, phi1B[sl], p2, u[sl])):
            found[i].append(pts)
    dim = 3 if case2 else 2
    return [
        FeasibleRegion(s1, s2, np.concatenate(f) if f else np.zeros((0, dim)), samples)
        for (s1, s2), f in zip(brs, found, strict=True)
    ]


def _feasible_block(
    g: Geometry,
    T: np.ndarray,
    pm: float,
    brs: list[tuple[int, int]],
    phi1B: np.ndarray,
    phi2B: np.ndarray | None,
    u: np.ndarray,
) -> list[np.ndarray]:
    """Algorithm 1 on one block of draws, every branch; the stored points per branch."""
    h = g[5]
    cpm = np.cos(pm)
    S1, C1 = np.sin(phi1B), np.cos(phi1B)
    lo1, hi1 = _y_bounds_cs(g, C1, S1)
    if phi2B is not None:
        Sq, Cq = np.sin(phi2B), np.cos(phi2B)
        sB_all, cB_all = S1 * Cq - C1 * Sq, C1 * Cq + S1 * Sq  # of phi1B - phi2B
        lo2, hi2 = _y_bounds_cs(g, Cq, Sq)
        yB_all = (lo1 + lo2 - h) + u * ((hi1 + hi2) - (lo1 + lo2))  # lines 6-8
    out = []
    for sigma1, sigma2 in brs:
        if phi2B is not None:
            idx = np.arange(phi1B.size)
            s1, c1, sB, cB, yB = S1, C1, sB_all, cB_all, yB_all
        else:
            sB0, cB0 = phi_difference_B(T, float(sigma1))  # (5.55)-(5.56)
            sB, cB = float(sB0), float(cB0)
            cq = C1 * cB + S1 * sB  # cos(phi2B), phi2B = phi1B - atan2(sB, cB) (5.57)
            idx = np.nonzero(cq >= cpm)[0]  # line 5
            s1, c1, cq = S1[idx], C1[idx], cq[idx]
            sq = s1 * cB - c1 * sB
            lo2, hi2 = _y_bounds_cs(g, cq, sq)
            l1, h1 = lo1[idx], hi1[idx]
            yB = (l1 + lo2 - h) + u[idx] * ((h1 + hi2) - (l1 + lo2))  # lines 6-8
        k = _hip_and_leg_A(g, T, s1, c1, yB, sB, cB, float(sigma2), complex_continuation=False)
        keep = np.nonzero(k["real"])[0]
        Ox, Oy = k["Ox"][keep], k["Oy"][keep]
        sA, cA = k["sA"], k["cA"]
        if np.ndim(sA):
            sA, cA = sA[keep], cA[keep]
        yA = np.sqrt(Ox * Ox + Oy * Oy)  # (5.68)
        inv = 1.0 / np.where(yA > 0, yA, np.inf)
        sa1, ca1 = Ox * inv, Oy * inv  # phi1A = atan2(Ox, Oy) (5.70)
        sa2, ca2 = sa1 * cA - ca1 * sA, ca1 * cA + sa1 * sA  # phi2A = phi1A - atan2(sA, cA)
        ok = (yA > 0) & (ca1 >= cpm) & (ca2 >= cpm)  # lines 10, 12
        la1, ha1 = _y_bounds_cs(g, ca1, sa1)
        la2, ha2 = _y_bounds_cs(g, ca2, sa2)
        ok &= (yA >= la1 + la2 - h) & (yA <= ha1 + ha2 - h)  # lines 14-16
        sel = idx[keep[ok]]
        cols = [phi1B[sel]] + ([phi2B[sel]] if phi2B is not None else []) + [yB[keep[ok]]]
        out.append(np.stack(cols, axis=-1))
    return out
