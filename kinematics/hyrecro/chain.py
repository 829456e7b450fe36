"""The kinematic chain of the biped (thesis 5.3): the frames of each leg, the transform
T_B_A of foot B in foot A (eq. 5.41) and the chain FK."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.hyrecro.common import (
    RF_CHUNK,
    Geometry,
)
from kinematics.hyrecro.modules import module_forward


def _transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros((*R.shape[:-2], 4, 4), dtype=np.result_type(R, t))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms ``(*batch, 4, 4)``: [R^T, -R^T t]."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return _transform(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def T_F_foot(phi1: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """T_{F_j/j}, thesis eq. (5.14): the core link in the foot frame."""
    c, s = np.cos(phi1), np.sin(phi1)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, s, z, -s, c, z, z, z, o], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([y1 * s, y1 * c, z], axis=-1))


def T_G_F(phi2: np.ndarray, y2: np.ndarray, h: float) -> np.ndarray:
    """T_{G_j/F_j}, thesis eq. (5.15): the platform of module 2 in the core-link frame."""
    c, s = np.cos(phi2), np.sin(phi2)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([z, y2 - h, z], axis=-1))


def T_H_G(theta: np.ndarray) -> np.ndarray:
    """T_{H_j/G_j}, thesis eq. (5.16): the hip rotation theta_j about Y."""
    c, s = np.cos(theta), np.sin(theta)
    z, o = np.zeros_like(c), np.ones_like(c)
    R = np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*c.shape, 3, 3)
    return _transform(R, np.stack([z, z, z], axis=-1))


def T_H_foot(phi1: np.ndarray, phi2: np.ndarray, yj: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """T_{H_j/j} in closed form, thesis eq. (5.43) (= (5.14)(5.15)(5.16), eq. 5.17)."""
    ct, st = np.cos(theta), np.sin(theta)
    cj, sj = np.cos(phi1 - phi2), np.sin(phi1 - phi2)
    z = np.zeros_like(cj + ct)
    R = np.stack([ct * cj, sj + z, st * cj, -ct * sj, cj + z, -st * sj, -st, z, ct], axis=-1).reshape(
        *z.shape, 3, 3
    )
    return _transform(R, np.stack([yj * np.sin(phi1) + z, yj * np.cos(phi1) + z, z], axis=-1))


def T_HB_HA(t: float, batch: tuple[int, ...] = ()) -> np.ndarray:
    """T_{H_B/H_A}, thesis eq. (5.19): a translation (t, 0, 0)."""
    T = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
    T[..., 0, 3] = t
    return T


@dataclass(frozen=True)
class Forward:
    """Chain FK of a batch: ``T_B_A`` ``(*batch, 4, 4)`` (complex where a module has no real
    H+ solution), ``intermediate`` ``(*batch, 10)`` ordered ``INTERMEDIATE`` and ``real``
    bool ``(*batch,)``."""

    T_B_A: np.ndarray
    intermediate: np.ndarray
    real: np.ndarray


def forward(g: Geometry, q: np.ndarray) -> Forward:
    """FK of the complete robot, thesis eqs. (5.13)-(5.19), for joints ``(*batch, 10)``.

    Each module by :func:`module_forward` (H+), y_j = y_1j + y_2j - h (5.40), T_{H_j/j}
    (5.43) and T_{B/A} = T_{H_A/A} T_{H_B/H_A} (T_{H_B/B})^-1 (5.18).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim > 1 and q[..., 0].size > 2 * RF_CHUNK:
        # big batches in cache-sized blocks (temporaries below malloc's mmap threshold)
        flat = q.reshape(-1, 10)
        parts = [_forward(g, flat[i : i + RF_CHUNK]) for i in range(0, len(flat), RF_CHUNK)]
        T = np.concatenate([f.T_B_A for f in parts])
        inter = np.concatenate([f.intermediate for f in parts])
        real = np.concatenate([f.real for f in parts])
        return Forward(
            T_B_A=T.reshape(*q.shape[:-1], 4, 4),
            intermediate=inter.reshape(*q.shape[:-1], 10),
            real=real.reshape(q.shape[:-1]),
        )
    return _forward(g, q)


def _forward(g: Geometry, q: np.ndarray) -> Forward:
    b, p, _, _, t, h = g
    mods = [module_forward(b, p, q[..., [2 * k, 2 * k + 1]]) for k in range(4)]
    (p1A, y1A), (p2A, y2A), (p1B, y1B), (p2B, y2B) = ((m.phi, m.y) for m in mods)
    real = mods[0].real & mods[1].real & mods[2].real & mods[3].real
    yA, yB = y1A + y2A - h, y1B + y2B - h
    TA = T_H_foot(p1A, p2A, yA, q[..., 8])
    TB = T_H_foot(p1B, p2B, yB, q[..., 9])
    T = TA @ T_HB_HA(t, q.shape[:-1]) @ invert_transform(TB)
    inter = np.stack(np.broadcast_arrays(p1A, y1A, p2A, y2A, p1B, y1B, p2B, y2B, yA, yB), -1)
    if np.all(real):
        T, inter = T.real, inter.real
    return Forward(T_B_A=T, intermediate=inter, real=real)


def leg_frames(g: Geometry, inter: np.ndarray, q_theta: np.ndarray) -> dict[str, np.ndarray]:
    """Frames of both legs for one or many real postures, all in the frame of foot A.

    ``inter`` ``(*batch, 10)`` ordered ``INTERMEDIATE``, ``q_theta`` ``(*batch, 2)`` =
    (thetaA, thetaB). Returns ``{"A", "F_A", "G_A", "H_A", "B", "F_B", "G_B", "H_B"}``
    -> ``(*batch, 4, 4)``, built from (5.14)-(5.19).
    """
    _, _, _, _, t, h = g
    v = [inter[..., k] for k in range(10)]
    p1A, y1A, p2A, y2A, p1B, y1B, p2B, y2B = v[:8]
    out: dict[str, np.ndarray] = {}
    A = np.broadcast_to(np.eye(4), (*inter.shape[:-1], 4, 4)).copy()
    FA = T_F_foot(p1A, y1A)
    GA = FA @ T_G_F(p2A, y2A, h)
    HA = GA @ T_H_G(q_theta[..., 0])
    HB = HA @ T_HB_HA(t, inter.shape[:-1])
    # Leg B seen from its own foot, then carried into frame A through the hip.
    FB_B = T_F_foot(p1B, y1B)
    GB_B = FB_B @ T_G_F(p2B, y2B, h)
    HB_B = GB_B @ T_H_G(q_theta[..., 1])
    B = HB @ invert_transform(HB_B)
    out.update(A=A, F_A=FA, G_A=GA, H_A=HA, H_B=HB, B=B, F_B=B @ FB_B, G_B=B @ GB_B)
    return out
