"""The homotopy start: all 40 solutions of a generic complex Stewart platform (computed once).

A total-degree homotopy in P^7 (2^7 = 128 paths, :mod:`kinematics.homotopy`) solves a
random complex design once per process; every FK solve then tracks only its 40 solutions
(a parameter homotopy, Sommese & Wampler 2005, ch. 7).
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import numpy as np

from kinematics import homotopy
from kinematics.stewart._soma import _leg_quadrics, pose_from_soma

#: Seed of the generic start system (reproducible results).
START_SEED = 20180705
#: Number of complex solutions of the general Stewart platform (Raghavan 1993).
GENERIC_COUNT = 40


@dataclass(frozen=True)
class StartSystem:
    """A generic complex Stewart platform and its 40 solutions (the homotopy start).

    ``a, b (6, 3)``, ``c (6,)`` complex parameters; ``h (8,)`` the affine patch;
    ``z (40, 8)`` the solutions on the patch; ``total_degree_paths``: paths tracked to get them.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    h: np.ndarray
    z: np.ndarray
    total_degree_paths: int


def _dedupe(z: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """The rows of ``z`` (P, n) farther than ``tol (1 + |z_i|)`` from every earlier kept row
    (pairwise distances computed at once)."""
    d = np.linalg.norm(z[:, None, :] - z[None, :, :], axis=-1)
    lim = tol * (1 + np.linalg.norm(z, axis=-1))
    keep: list[int] = []
    for i in range(len(z)):
        if not keep or bool(np.all(d[i, keep] > lim[i])):
            keep.append(i)
    return z[keep]


def _at_infinity(z: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Paths heading, near the end, to e = 0 (s > 0.9; the excess component of the soma
    formulation, where the 88 non-solution paths of the total-degree homotopy end) or to
    e.e = 0 (s > 0.99; poses at infinity, where the missing solutions of non-generic designs
    such as the 6-3 go). The e.e threshold, 1e-9 of |z|^2, is a platform ~3e4 times the
    design away: general designs do have complex solutions with |p| in the thousands
    (measured), which a looser threshold would drop. Returns bool (P,)."""
    nz2 = np.sum(np.abs(z) ** 2, axis=-1)
    ne2 = np.sum(np.abs(z[:, :4]) ** 2, axis=-1)
    ee = np.abs(np.sum(z[:, :4] ** 2, axis=-1))
    return ((s > 0.9) & (ne2 < 1e-8 * nz2)) | ((s > 0.99) & (ee < 1e-9 * nz2))


_START_LOCK = threading.Lock()


def start_system(seed: int = START_SEED) -> StartSystem:
    """All 40 solutions of a random complex Stewart platform, computed on first use (~1 s;
    a second thread asking meanwhile waits for that result instead of computing it again).
    See :func:`_start_system`."""
    with _START_LOCK:
        return _start_system(seed)


@functools.cache
def _start_system(seed: int) -> StartSystem:
    """All 40 solutions of a random complex Stewart platform.

    Total-degree homotopy in P^7: start system ``z_k^2 - z_7^2 = 0`` (k = 0..6, 2^7 = 128
    paths) times a random gamma, to the seven quadrics of the random platform. 40 paths end
    at finite nonsingular solutions; the other 88 go to the excess component e = 0,
    g.g = 0 and are discarded. Retries with new random data if a count other than 40 comes
    out (never observed), so the result is certified by the known Bezout-like count.
    """
    rng = np.random.default_rng(seed)
    for _ in range(8):
        a = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        b = rng.normal(size=(6, 3)) + 1j * rng.normal(size=(6, 3))
        c = rng.normal(size=6) + 1j * rng.normal(size=6)
        h = rng.normal(size=8) + 1j * rng.normal(size=8)
        gamma = np.exp(2j * np.pi * rng.uniform())
        Qt, _, _ = _leg_quadrics(a, b, c, a, b, c)
        D = np.zeros((7, 8, 8), dtype=complex)
        for k in range(7):
            D[k, k, k] = 1.0
            D[k, 7, 7] = -1.0
        signs = np.array(np.meshgrid(*([[1.0, -1.0]] * 7), indexing="ij")).reshape(7, -1).T
        v = np.concatenate([signs, np.ones((len(signs), 1))], axis=-1).astype(complex)
        z0 = v / (v @ h)[:, None]
        P = len(z0)
        # Groups of 16 paths keep each matrix product below OpenBLAS's threading threshold
        # (threaded small GEMMs are ~30x slower on a loaded 2-core machine).
        G = P // 16
        system = homotopy.QuadricHomotopy(
            Q0=np.repeat((gamma * D)[None], G, axis=0),
            Q1=np.repeat((Qt - gamma * D)[None], G, axis=0),
            Q2=np.zeros((G, 7, 8, 8)),
            h=h,
            paths_per_group=16,
        )
        res = homotopy.track(system, z0, step_min=1e-6, max_steps=1500, diverging=_at_infinity)
        ok = res.success & (res.cond < 1e8)
        _, _, finite = pose_from_soma(res.z)
        sols = _dedupe(res.z[ok & finite])
        if len(sols) == GENERIC_COUNT:
            return StartSystem(a=a, b=b, c=c, h=h, z=sols, total_degree_paths=P)
    raise RuntimeError("total-degree homotopy did not give 40 solutions")  # pragma: no cover
