"""Compiled path tracker for the Stewart FK's parameter homotopy (numba).

Unknowns: soma coordinates ``z = (e, g)`` in ``C^8`` on the affine patch ``h . z = 1``.
Equations: six leg quadrics ``e^T E_k(tau) e + 2 g^T G_k(tau) e + 4 g.g`` with
``E(tau) = E[0] + tau E[1] + tau^2 E[2]`` (symmetric 4 x 4) and ``G(tau) = G[0] + tau G[1]``
(the blocks of :func:`kinematics.stewart._soma._leg_quadrics` along a straight path in
the design (a, b, c)), the Study quadric ``e.g`` and the patch. The block form costs half
of a dense 8 x 8 quadric evaluation. The path parameter is real, ``t`` in [0, 1], and ``tau``
follows the "gamma trick" arc

    tau(t) = gamma t / (1 + (gamma - 1) t),     tau(0) = 0, tau(1) = 1,

so a random complex ``gamma`` moves every intermediate system off the real discriminant
along a different route (``gamma = 1`` is the straight segment). Per path, serially: a
fourth-order Runge-Kutta predictor on ``dz/dt = -H_z^{-1} H_t`` (its first stage from the
previous corrector's Jacobian), up to three Newton corrections,
and an adaptive step (accepted when the first correction is below ``pred_tol`` relative to
``|z|`` and the last below ``corr_tol``; x1.6 after two successes, /2 on a failure). Paths
that stall (step below ``dt_min``) or use ``max_steps`` stop where they are.

End game: with ``endgame`` set, each path also lands on the checkpoints ``t = 1 - 10^-k``
(k = 1 .. :data:`CHECKPOINTS`) and records there the projective measure of finiteness
``mu = |e . e| / |z|^2`` (``e`` the first four coordinates: the homogenising coordinate of a
Stewart pose, zero exactly at poses at infinity and on the excess set e = 0). Finite end
points have ``mu`` converging to a non-zero value; paths to infinity have ``mu ~ (1-t)^w``.

Pure functions of arrays; machine code cached next to this file (``cache=True``). They touch
no Python object, so they run without the GIL (``nogil=True``): the lab's background Stewart
FK (a refresh after a slider move) then does not stall the other tabs' threads of its process
while the tracker runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: LLVM fast-math flags without "nnan"/"ninf" (the tracker tests finiteness).
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}
#: Status codes of :func:`track_paths`.
ARRIVED, STALLED, MAX_STEPS, SINGULAR_END = 0, 1, 2, 3
#: End-game checkpoints t = 1 - 10^-k, k = 1..CHECKPOINTS (plus mu at t = 1 in the last column).
CHECKPOINTS = 7
#: The first checkpoint, 1 - 10^-1: every path lands on it and returns its point there, so
#: the end game of a path can resume from it.
T_RESUME = 0.9


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _tau(gamma: complex, t: float) -> tuple[complex, complex]:
    """tau(t) and dtau/dt of the gamma arc."""
    d = 1.0 + (gamma - 1.0) * t
    return gamma * t / d, gamma / (d * d)


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _evaluate(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    z: np.ndarray,
    tau: complex,
    dtau: complex,
    H: np.ndarray,
    J: np.ndarray,
    Ht: np.ndarray,
) -> None:
    """H (8,), H_z (8, 8) and H_t (8,) at z = (e, g) for one group's soma quadrics, in place.

    Leg k: ``e^T E_k(tau) e + 2 g^T G_k(tau) e + 4 g.g`` with ``E = E[0] + tau E[1] +
    tau^2 E[2]`` (symmetric 4 x 4) and ``G = G[0] + tau G[1]``; then the Study quadric
    ``e.g`` and the patch ``h.z - 1``."""
    gg = 0j
    eg = 0j
    for i in range(4):
        gg += z[4 + i] * z[4 + i]
        eg += z[i] * z[4 + i]
    for k in range(6):
        hk = 0j
        htk = 0j
        for i in range(4):
            ee0 = 0j
            ee1 = 0j
            ee2 = 0j
            ge0 = 0j
            ge1 = 0j
            gt0 = 0j
            gt1 = 0j
            for j in range(4):
                ej = z[j]
                gj = z[4 + j]
                ee0 += E[0, k, i, j] * ej
                ee1 += E[1, k, i, j] * ej
                ee2 += E[2, k, i, j] * ej
                ge0 += G[0, k, i, j] * ej
                ge1 += G[1, k, i, j] * ej
                gt0 += G[0, k, j, i] * gj
                gt1 += G[1, k, j, i] * gj
            ee = ee0 + tau * (ee1 + tau * ee2)
            ge = ge0 + tau * ge1
            J[k, i] = 2.0 * (ee + gt0 + tau * gt1)
            J[k, 4 + i] = 2.0 * ge + 8.0 * z[4 + i]
            hk += z[i] * ee + 2.0 * z[4 + i] * ge
            htk += z[i] * (ee1 + 2.0 * tau * ee2) + 2.0 * z[4 + i] * ge1
        H[k] = hk + 4.0 * gg
        Ht[k] = htk * dtau
    H[6] = eg
    Ht[6] = 0.0
    hz = 0j
    for i in range(4):
        J[6, i] = z[4 + i]
        J[6, 4 + i] = z[i]
    for i in range(8):
        J[7, i] = h[i]
        hz += h[i] * z[i]
    H[7] = hz - 1.0
    Ht[7] = 0.0


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _solve(A: np.ndarray, b: np.ndarray, x: np.ndarray, W: np.ndarray) -> bool:
    """x = A^-1 b by LU with partial pivoting (A copied to the work array W); False when
    a pivot vanishes."""
    n = A.shape[0]
    for i in range(n):
        x[i] = b[i]
        for j in range(n):
            W[i, j] = A[i, j]
    for c in range(n):
        p = c
        best = abs(W[c, c])
        for r in range(c + 1, n):
            v = abs(W[r, c])
            if v > best:
                best, p = v, r
        if best < 1e-300 or not np.isfinite(best):
            return False
        if p != c:
            for j in range(n):
                W[c, j], W[p, j] = W[p, j], W[c, j]
            x[c], x[p] = x[p], x[c]
        inv = 1.0 / W[c, c]
        for r in range(c + 1, n):
            f = W[r, c] * inv
            if f != 0:
                for j in range(c + 1, n):
                    W[r, j] -= f * W[c, j]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for j in range(c + 1, n):
            s -= W[c, j] * x[j]
        x[c] = s / W[c, c]
    return True


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _norm(z: np.ndarray) -> float:
    s = 0.0
    for i in range(z.shape[0]):
        s += z[i].real ** 2 + z[i].imag ** 2
    return np.sqrt(s)


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _mu(z: np.ndarray) -> float:
    ee = 0j
    for i in range(4):
        ee += z[i] * z[i]
    nz = _norm(z)
    return abs(ee) / (nz * nz)


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _tangent(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    z: np.ndarray,
    t: float,
    gamma: complex,
    k: np.ndarray,
    H: np.ndarray,
    J: np.ndarray,
    Ht: np.ndarray,
    W: np.ndarray,
) -> bool:
    tau, dtau = _tau(gamma, t)
    _evaluate(E, G, h, z, tau, dtau, H, J, Ht)
    for i in range(Ht.shape[0]):
        Ht[i] = -Ht[i]
    return _solve(J, Ht, k, W)


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def _newton_at(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    z: np.ndarray,
    t: float,
    gamma: complex,
    iters: int,
    tol: float,
    first_max: float,
    H: np.ndarray,
    J: np.ndarray,
    Ht: np.ndarray,
    dz: np.ndarray,
    W: np.ndarray,
) -> tuple[bool, float, float]:
    """Up to ``iters`` Newton steps at t in place, stopping after a step below ``tol`` or a
    first step above ``first_max`` (both relative to 1 + |z|); returns (ok, |first step|,
    |last step|). ``J`` and ``Ht`` are left at the last evaluation (for the next tangent)."""
    tau, dtau = _tau(gamma, t)
    first = 0.0
    last = 0.0
    for it in range(iters):
        _evaluate(E, G, h, z, tau, dtau, H, J, Ht)
        if not _solve(J, H, dz, W):
            return False, first, last
        for i in range(z.shape[0]):
            z[i] -= dz[i]
        last = _norm(dz)
        if it == 0:
            first = last
        if not np.isfinite(last):
            return False, first, last
        if last <= tol * (1.0 + _norm(z)) or (it == 0 and first > first_max * (1.0 + _norm(z))):
            break
    return True, first, last


@njit(cache=True, nogil=True)
def _work(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Work arrays: H, H_t, dz (n,) and J, W (n, n), complex."""
    return (
        np.empty(n, dtype=np.complex128),
        np.empty(n, dtype=np.complex128),
        np.empty(n, dtype=np.complex128),
        np.empty((n, n), dtype=np.complex128),
        np.empty((n, n), dtype=np.complex128),
    )


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def track_paths(
    E: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    group: np.ndarray,
    z0: np.ndarray,
    t0: np.ndarray,
    gamma: np.ndarray,
    dt0: float,
    dt_max: float,
    dt_min: float,
    pred_tol: float,
    corr_tol: float,
    max_steps: int,
    endgame: bool,
    mu_stop: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Track paths ``p`` from ``z0[p]`` at ``t0[p]`` (0, or :data:`T_RESUME` to resume a
    path) to t = 1 in the system ``group[p]`` of ``E (B, 3, 6, 4, 4)``, ``G (B, 2, 6, 4,
    4)`` with arc constant ``gamma[p]``.

    Returns ``z_resume (P, n)`` (each path's point at t = :data:`T_RESUME`, where the
    tracker lands on its way), ``z (P, n)`` (end points, refined by Newton at t = 1 when arrived), ``t (P,)``
    (where each path stopped), ``steps (P,)`` (accepted steps), ``status (P,)``
    (:data:`ARRIVED`, :data:`STALLED`, :data:`MAX_STEPS`, :data:`SINGULAR_END`: Newton at
    t = 1 neither converges nor reaches a residual at rounding level, as at a singular or
    infinite end point), ``residual (P,)`` (max |H| at the end) and ``mu (P,
    CHECKPOINTS + 1)`` (the finiteness measure at the checkpoints, NaN where not reached,
    and at the end point). Without the end game, a path beyond :data:`T_RESUME` whose mu
    falls below ``mu_stop`` stops there (:data:`STALLED`: heading to infinity, left to the
    end game, which resumes at T_RESUME).
    """
    P, n = z0.shape
    z_out = np.empty((P, n), dtype=np.complex128)
    z_resume = np.zeros((P, n), dtype=np.complex128)
    t_out = np.zeros(P)
    steps = np.zeros(P, dtype=np.int64)
    status = np.zeros(P, dtype=np.int64)
    residual = np.zeros(P)
    mu = np.full((P, CHECKPOINTS + 1), np.nan)
    H, Ht, dz, J, W = _work(n)
    k1 = np.empty(n, dtype=np.complex128)
    k2 = np.empty(n, dtype=np.complex128)
    k3 = np.empty(n, dtype=np.complex128)
    k4 = np.empty(n, dtype=np.complex128)
    zs = np.empty(n, dtype=np.complex128)
    zp = np.empty(n, dtype=np.complex128)
    z = np.empty(n, dtype=np.complex128)
    for p in range(P):
        g = group[p]
        Eg, Gg = E[g], G[g]
        gm = gamma[p]
        for i in range(n):
            z[i] = z0[p, i]
        t = t0[p]
        dt = dt0
        nsteps = 0
        chk = 0
        saved = t >= T_RESUME
        if saved:
            for i in range(n):
                z_resume[p, i] = z[i]
            mu[p, 0] = _mu(z)
            chk = 1
        have_k1 = False
        st = ARRIVED
        while t < 1.0:
            if nsteps >= max_steps:
                st = MAX_STEPS
                break
            if dt < dt_min * (1.0 - t if endgame else 1.0):
                st = STALLED
                break
            hh = min(dt, 1.0 - t)
            target = 1.0
            if endgame and chk < CHECKPOINTS:
                target = 1.0 - 10.0 ** (-(chk + 1))
                hh = min(hh, target - t)
            elif t < T_RESUME:
                target = T_RESUME
                hh = min(hh, target - t)
            if have_k1:
                ok = True
            else:
                ok = _tangent(Eg, Gg, h, z, t, gm, k1, H, J, Ht, W)
                have_k1 = ok
            if ok:
                for i in range(n):
                    zs[i] = z[i] + 0.5 * hh * k1[i]
                ok = _tangent(Eg, Gg, h, zs, t + 0.5 * hh, gm, k2, H, J, Ht, W)
            if ok:
                for i in range(n):
                    zs[i] = z[i] + 0.5 * hh * k2[i]
                ok = _tangent(Eg, Gg, h, zs, t + 0.5 * hh, gm, k3, H, J, Ht, W)
            if ok:
                for i in range(n):
                    zs[i] = z[i] + hh * k3[i]
                ok = _tangent(Eg, Gg, h, zs, t + hh, gm, k4, H, J, Ht, W)
            tn = t + hh
            ratio = 2.0
            factor = 0.5
            if tn > 1.0 - 1e-14:
                tn = 1.0
            if ok:
                for i in range(n):
                    zp[i] = z[i] + (hh / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                ok, first, last = _newton_at(Eg, Gg, h, zp, tn, gm, 3, corr_tol, pred_tol, H, J, Ht, dz, W)
                scale = 1.0 + _norm(zp)
                ok = ok and last <= corr_tol * scale
                # RK4: the predictor error (the first correction) scales as h^5.
                ratio = first / (pred_tol * scale)
                factor = 0.8 * max(ratio, 1e-10) ** -0.2
                ok = ok and ratio <= 1.0
            if ok:
                for i in range(n):
                    z[i] = zp[i]
                # The next tangent from the corrector's last Jacobian (|dz| below corr_tol).
                for i in range(n):
                    Ht[i] = -Ht[i]
                have_k1 = _solve(J, Ht, k1, W)
                t = tn
                nsteps += 1
                if not saved and t >= T_RESUME - 1e-15:
                    for i in range(n):
                        z_resume[p, i] = z[i]
                    saved = True
                if saved and not endgame and t < 1.0 and _mu(z) < mu_stop:
                    st = STALLED
                    break
                if endgame and chk < CHECKPOINTS and t >= target - 1e-15:
                    mu[p, chk] = _mu(z)
                    chk += 1
                dt = min(hh * min(factor, 2.0), dt_max) if hh >= 0.5 * dt else dt
            elif ratio > 1.0:
                dt = hh * max(factor, 0.25)
            else:
                dt = 0.5 * hh
        if st == ARRIVED:
            for i in range(n):
                zs[i] = z[i]
            ok, first, last = _newton_at(Eg, Gg, h, z, 1.0, gm, 4, 1e-13, np.inf, H, J, Ht, dz, W)
            nz = 1.0 + _norm(z)
            r = 0.0
            for i in range(n):
                r = max(r, abs(H[i]))
            # Converged, or an ill-conditioned end point (a large finite pose) that already
            # satisfies the equations to rounding.
            if not ok or (last > 1e-11 * nz and r > 1e-13 * nz * nz):
                st = SINGULAR_END
                for i in range(n):
                    z[i] = zs[i]
        tau, dtau = _tau(gm, t)
        _evaluate(Eg, Gg, h, z, tau, dtau, H, J, Ht)
        r = 0.0
        for i in range(n):
            r = max(r, abs(H[i]))
        residual[p] = r if np.isfinite(r) else 1e300
        mu[p, CHECKPOINTS] = _mu(z)
        for i in range(n):
            z_out[p, i] = z[i]
        t_out[p] = t
        steps[p] = nsteps
        status[p] = st
    return z_resume, z_out, t_out, steps, status, residual, mu


@njit(cache=True, nogil=True, fastmath=_FAST, error_model="numpy")
def refine(
    E: np.ndarray, G: np.ndarray, h: np.ndarray, group: np.ndarray, z0: np.ndarray, iters: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Newton on the target systems (tau = 1) from ``z0 (P, 8)`` in the systems ``group[p]``:
    returns ``z (P, 8)``, ``converged (P,)`` (last step below 1e-11 |z|), ``residual (P,)``
    (max |H|) and ``condition (P,)``: the 1-norm condition number of H_z at the end point
    (inf when singular)."""
    P, n = z0.shape
    z_out = np.empty((P, n), dtype=np.complex128)
    cond = np.full(P, np.inf)
    e = np.empty(n, dtype=np.complex128)
    col = np.empty(n, dtype=np.complex128)
    conv = np.zeros(P, dtype=np.bool_)
    residual = np.zeros(P)
    H, Ht, dz, J, W = _work(n)
    z = np.empty(n, dtype=np.complex128)
    for p in range(P):
        for i in range(n):
            z[i] = z0[p, i]
        g = group[p]
        ok, first, last = _newton_at(E[g], G[g], h, z, 1.0, 1.0 + 0j, iters, 1e-13, np.inf, H, J, Ht, dz, W)
        conv[p] = ok and last <= 1e-11 * (1.0 + _norm(z))
        _evaluate(E[g], G[g], h, z, 1.0 + 0j, 1.0 + 0j, H, J, Ht)
        r = 0.0
        for i in range(n):
            r = max(r, abs(H[i]))
        residual[p] = r if np.isfinite(r) else 1e300
        # ||J||_1 ||J^-1||_1, the inverse column by column.
        nJ = 0.0
        nI = 0.0
        ok = True
        for j in range(n):
            sJ = 0.0
            for i in range(n):
                sJ += abs(J[i, j])
                e[i] = 1.0 if i == j else 0.0
            nJ = max(nJ, sJ)
            if ok and _solve(J, e, col, W):
                sI = 0.0
                for i in range(n):
                    sI += abs(col[i])
                nI = max(nI, sI)
            else:
                ok = False
        if ok and np.isfinite(nI):
            cond[p] = nJ * nI
        for i in range(n):
            z_out[p, i] = z[i]
    return z_out, conv, residual, cond
