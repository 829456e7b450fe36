"""HyReCRo workspace problems (thesis 6.2 and 6.5) for :meth:`HyReCRo.workspace_problem`.

The maps are in :mod:`kinematics.hyrecro.workspace`. Choices (``WorkspaceSpec``):

* ``reachable`` with ``coordinates="actuated"`` (6.5.1, the benchmark): q = the 10 joints,
  lengths in [rho0, rho0 + drho], thetaA/thetaB unbounded; points = foot B in foot A, the
  axes :data:`AXES` (p_x, p_y, p_z).
* ``reachable`` with ``coordinates="intermediate"`` (6.2, Algorithm 2): q = (phi1A, phi2A,
  phi1B, phi2B, sA, sB, thetaA, thetaB), y_j = bounds (6.6) interpolated by s_j.
* ``constant-orientation`` at the plane-transition orientation R = Rz(pi/2) of (6.14):
  ``constraint="solve"`` (6.5.2.2) samples q_ind = (l1A, l2A, r2A, l1B, r1B, l2B, r2B) and
  solves q_dep = (thetaA, thetaB, r1A), points (x, y) in z = 0 (a 2D box);
  ``constraint="inequalities"`` (6.5.2.1) samples all joints and keeps the narrow
  inequalities (6.16) with the thesis thresholds (0.5 cm, 0.05, 0.001), points (x, y, z).
  Other orientations are not implemented (FieldError).

Legs must not interfere (``collisions``), as in every example of 6.5.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from kinematics import FieldError
from kinematics import workspace as W
from kinematics.hyrecro import workspace as H
from robots._workspace import WorkspaceSpec

if TYPE_CHECKING:
    from robots.hyrecro import HyReCRo

#: Task-space axes: p_x, p_y, p_z of foot B in foot A, entries (1,4), (2,4), (3,4) of T_B/A.
AXES = ("T14", "T24", "T34")
#: R_{B/A} of (6.14): a rotation of pi/2 about Z.
R_TRANSITION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


def _check_orientation(orientation: Any) -> None:
    """``{"T": 4x4 or 3x3}`` or the pose entries ``{"T11": ..., ..., "T33": ...}`` (extra
    entries of T such as the position are ignored: only R_B/A is constant)."""
    if not isinstance(orientation, dict):
        raise FieldError("orientation", 'must be {"T": 4x4 rotation of foot B in foot A}')
    if "T" in orientation:
        try:
            R = np.asarray(orientation["T"], dtype=float)
        except (TypeError, ValueError):
            raise FieldError("orientation.T", "must be a numeric 4x4 or 3x3 matrix") from None
        if R.shape not in ((4, 4), (3, 3)) or not np.all(np.isfinite(R)):
            raise FieldError("orientation.T", "must be a finite 4x4 or 3x3 matrix")
        R, field = R[:3, :3], "orientation.T"
    else:
        names = [f"T{i}{j}" for i in range(1, 4) for j in range(1, 4)]
        missing = [n for n in names if n not in orientation]
        if missing:
            raise FieldError(f"orientation.{missing[0]}", 'missing (or give {"T": 4x4})')
        try:
            R = np.array([float(orientation[n]) for n in names]).reshape(3, 3)
        except (TypeError, ValueError):
            raise FieldError("orientation", "entries must be numbers") from None
        field = "orientation"
    if not np.allclose(R, R_TRANSITION, atol=1e-6):
        raise FieldError(field, "only the plane-transition orientation Rz(pi/2) of eq. (6.14) is implemented")


def problem(robot: HyReCRo, geometry: Any, spec: WorkspaceSpec) -> W.Problem:
    g = geometry.g
    axes = AXES
    collisions = bool(spec.collisions)
    if spec.type == "reachable":
        if spec.orientation is not None:
            raise FieldError("orientation", "only for type 'constant-orientation'")
        if spec.tolerance is not None:
            raise FieldError("tolerance", "only for constant orientation by inequalities")
        if spec.coordinates == "actuated":
            lo, hi = robot.joint_limits(geometry)
            space = W.SamplingSpace(lo, hi, robot.unbounded_joints(geometry), tuple(robot.joint_names))

            def reach(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                pos, ok = H.actuated_map(g, q, collisions)
                return pos[:, None, :], ok[:, None]

            return W.Problem(space, reach, axes)
        if spec.coordinates == "intermediate":
            lo, hi = H.intermediate_bounds(g)
            space = W.SamplingSpace(lo, hi, [False] * 6 + [True] * 2, H.INTERMEDIATE_Q)

            def inter(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                pos, ok = H.intermediate_map(g, q, collisions)
                return pos[:, None, :], ok[:, None]

            return W.Problem(space, inter, axes)
        raise FieldError("coordinates", "must be 'actuated' or 'intermediate'")
    if spec.type != "constant-orientation":
        raise FieldError("type", "must be 'reachable' or 'constant-orientation'")
    if spec.coordinates != "actuated":
        raise FieldError("coordinates", "constant orientation samples actuated joints (6.5.2)")
    if spec.tolerance is not None:
        raise FieldError("tolerance", "HyReCRo uses the thresholds of the thesis (6.16)")
    _check_orientation(spec.orientation)
    rho0, rho1 = geometry.rho0, geometry.rho0 + geometry.drho
    if spec.constraint == "solve":
        space = W.SamplingSpace([rho0] * 7, [rho1] * 7, None, H.PLANAR_Q)

        def planar(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return H.planar_map(g, q, collisions)

        return W.Problem(space, planar, axes[:2])
    if spec.constraint == "inequalities":
        lo, hi = robot.joint_limits(geometry)
        space = W.SamplingSpace(lo, hi, robot.unbounded_joints(geometry), tuple(robot.joint_names))

        def narrow(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pos, ok = H.narrow_map(g, q, collisions=collisions)
            return pos[:, None, :], ok[:, None]

        return W.Problem(space, narrow, axes)
    raise FieldError("constraint", "must be 'inequalities' or 'solve'")
