"""Sampling self-motion manifolds by combinatorial sweeping (thesis 7.2.1, Algorithms 4-5).

A redundant robot is described by the system (7.2) f(theta, t, psi) = 0 of ``n_eq`` scalar
equations in the n joint coordinates theta, the m task variables t and the ``p`` passive
variables psi; at a task point its solutions form the r-dimensional self-motion manifolds
(r = n + p - n_eq). A :class:`RedundantProblem` solves (7.2) with r of the joint coordinates
given (line 11 of Algorithm 5), evaluates the residuals and Jacobians of (7.2) and checks the
inequality constraints that (7.2) leaves out (collisions; joint limits are checked here).

:func:`sample_manifolds` is Algorithm 5: every axis theta_j is discretised into ``N_s^j``
points between its limits (lines 4-6); for every subset of r axes (line 7) the Cartesian
grid of their values (line 9) is solved for the remaining coordinates and psi, and the real
solutions satisfying every constraint are kept (lines 12-14). For r = 1 and n = 2 it is
Algorithm 4 run on both axes (figs. 7.3b-d).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations, product
from typing import Protocol, runtime_checkable

import numpy as np

#: A solution of (7.2) is real when every imaginary part is below this.
REAL_TOL = 1e-9


class RedundantProblem(Protocol):
    """The system (7.2) of one redundant robot at fixed parameters (a planar slice of its
    task space, the fixed coordinates being parameters of the geometry)."""

    # read-only members (properties), so that frozen dataclasses satisfy the protocol

    @property
    def n(self) -> int:
        """Joint coordinates."""
        ...

    @property
    def m(self) -> int:
        """Task variables."""
        ...

    @property
    def r(self) -> int:
        """Self-motion dimension (degree of redundancy)."""
        ...

    @property
    def p(self) -> int:
        """Passive variables."""
        ...

    @property
    def lower(self) -> np.ndarray:
        """Joint limits theta_j^min ``(n,)``."""
        ...

    @property
    def upper(self) -> np.ndarray:
        """Joint limits theta_j^max ``(n,)``."""
        ...

    def solve(
        self, t: np.ndarray, axes: tuple[int, ...], values: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """All solutions of (7.2) at task point ``t (m,)`` with theta[axes] = ``values (K, r)``:
        ``theta (K, S, n)`` and ``psi (K, S, p)``, complex; S candidate solutions per value
        (unreal or spurious ones flagged by a non-zero imaginary part or NaN)."""
        ...

    def residuals(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """f of (7.2), ``(N, n_eq)`` for ``theta (N, n)``, ``psi (N, p)``, ``t (m,)``."""
        ...

    def jacobians(
        self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """df/dtheta ``(N, n_eq, n)``, df/dpsi ``(N, n_eq, p)``, df/dt ``(N, n_eq, m)`` (7.5)."""
        ...

    def admissible(self, theta: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
        """bool ``(N,)``: the configurations satisfy the inequality constraints other than
        the joint limits (e.g. no collision, line 9 of Algorithm 4)."""
        ...


@runtime_checkable
class CompiledSweep(Protocol):
    """A :class:`RedundantProblem` whose Algorithm 5 runs in one compiled loop: ``sweep``
    returns the real samples inside the joint limits, ``theta (N, n)`` and ``psi (N, p)``, in
    the order of :func:`sample_manifolds_reference` (before the inequality constraints)."""

    def sweep(self, t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lines 4-14 of Algorithm 5 (without ``admissible``, unless the problem has a true
        ``sweep_admissible`` attribute: then the samples kept are already those
        ``admissible`` accepts) for ``values (N_s,)``, the swept values of every axis (all
        axes have the same limits and counts)."""
        ...


@dataclass(frozen=True)
class ManifoldSamples:
    """The discrete approximation M(t) of the self-motion manifolds at task point ``t``:
    ``theta (N, n)`` and the passive variables ``psi (N, p)`` of each sample; ``step (n,)``
    is Delta theta_j of line 5 of Algorithm 5."""

    t: np.ndarray
    theta: np.ndarray
    psi: np.ndarray
    step: np.ndarray

    @property
    def empty(self) -> bool:
        return len(self.theta) == 0


def axis_values(
    lower: np.ndarray, upper: np.ndarray, counts: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """I_j and Delta theta_j of lines 4-6 of Algorithm 5: ``counts[j]`` equally spaced
    values between the limits of each axis."""
    values = [np.linspace(lo, hi, int(c)) for lo, hi, c in zip(lower, upper, counts, strict=True)]
    step = (np.asarray(upper, float) - np.asarray(lower, float)) / (np.asarray(counts, float) - 1.0)
    return values, step


def sweep_counts(problem: RedundantProblem, n_s: int | np.ndarray) -> np.ndarray:
    """N_s^j for every axis (one integer for all, or one per axis), each at least 2."""
    counts = np.broadcast_to(np.asarray(n_s, dtype=int), (problem.n,)).copy()
    if np.any(counts < 2):
        raise ValueError("n_s: every axis needs at least 2 sweep points")
    return counts


def sample_manifolds(problem: RedundantProblem, t: np.ndarray, n_s: int | np.ndarray) -> ManifoldSamples:
    """M(t) by combinatorial sweeping (Algorithm 5; Algorithm 4 when n = 2, r = 1): the
    problem's compiled :class:`CompiledSweep` when it has one and every axis has the same
    limits and count, else :func:`sample_manifolds_reference`."""
    t = np.asarray(t, dtype=float)
    counts = sweep_counts(problem, n_s)
    lower, upper = np.asarray(problem.lower, float), np.asarray(problem.upper, float)
    uniform = bool(np.all(counts == counts[0]) and np.all(lower == lower[0]) and np.all(upper == upper[0]))
    # callable(sweep) rather than isinstance(problem, CompiledSweep): the protocol check costs
    # tens of microseconds a node
    sweep = getattr(problem, "sweep", None)
    if not (uniform and callable(sweep)):
        return sample_manifolds_reference(problem, t, n_s)
    step = (upper - lower) / (counts - 1.0)
    theta, psi = sweep(t, np.linspace(lower[0], upper[0], int(counts[0])))
    if len(theta) and not getattr(problem, "sweep_admissible", False):
        ok = problem.admissible(theta, psi, t)
        if not ok.all():
            theta, psi = theta[ok], psi[ok]
    return ManifoldSamples(t=t, theta=theta, psi=psi, step=step)


def sample_manifolds_reference(
    problem: RedundantProblem, t: np.ndarray, n_s: int | np.ndarray
) -> ManifoldSamples:
    """Algorithm 5 with the problem's batch ``solve`` for every subset of swept axes."""
    t = np.asarray(t, dtype=float)
    values, step = axis_values(problem.lower, problem.upper, sweep_counts(problem, n_s))
    thetas: list[np.ndarray] = []
    psis: list[np.ndarray] = []
    for axes in combinations(range(problem.n), problem.r):
        grid = np.array(list(product(*(values[j] for j in axes))), dtype=float).reshape(-1, problem.r)
        theta, psi = problem.solve(t, axes, grid)
        theta = theta.reshape(-1, problem.n)
        psi = psi.reshape(len(theta), problem.p)
        keep = _real(theta) & _real(psi)
        th, ps = theta.real[keep], psi.real[keep]
        th[:, list(axes)] = np.repeat(grid, theta.shape[0] // len(grid), axis=0)[keep]
        inside = np.all((th >= problem.lower - 1e-12) & (th <= problem.upper + 1e-12), axis=-1)
        th, ps = th[inside], ps[inside]
        if len(th):
            ok = getattr(problem, "admissible_reference", problem.admissible)(th, ps, t)
            thetas.append(th[ok])
            psis.append(ps[ok])
    theta_all = np.concatenate(thetas) if thetas else np.zeros((0, problem.n))
    psi_all = np.concatenate(psis) if psis else np.zeros((0, problem.p))
    return ManifoldSamples(t=t, theta=theta_all, psi=psi_all, step=step)


def _real(z: np.ndarray) -> np.ndarray:
    """Rows of ``z (N, k)`` that are finite and real (|imag| <= REAL_TOL)."""
    if z.shape[-1] == 0:
        return np.ones(z.shape[0], dtype=bool)
    return np.all(np.isfinite(z) & (np.abs(np.imag(z)) <= REAL_TOL), axis=-1)
