"""Default workspace problems of a robot (thesis ch. 6), built on its FK and IK.

:meth:`Robot.workspace_problem` turns a :class:`WorkspaceSpec` into a robot-agnostic
:class:`kinematics.workspace.Problem` (what to sample, and the batch map to task-space points):

* ``reachable``: sample the actuated joints inside their limits (unbounded revolute joints
  uniform, :meth:`Robot.unbounded_joints`), keep every real FK solution (each assembly mode is
  a point) that does not collide; points are the pose coordinates :meth:`Robot.workspace_axes`.
* ``constant-orientation`` with ``constraint="inequalities"`` (6.5.2.1): the same samples,
  keeping solutions whose orientation coordinates lie within ``tolerance`` of the desired
  ones (angles compared modulo 2 pi).
* ``constant-orientation`` with ``constraint="solve"`` (6.5.2.2): the independent coordinates
  q_ind are the task-space axes, sampled in the box; the dependent ones (all joints) are
  solved by IK at the desired orientation and must be real, within limits and collision-free.

A robot overrides :meth:`Robot.workspace_map` (or the whole :meth:`Robot.workspace_problem`)
when it has a better parametrisation, e.g. HyReCRo's intermediate coordinates (6.2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from kinematics import FieldError, check_finite
from kinematics import workspace as W

if TYPE_CHECKING:
    from robots._base import G, Robot

WorkspaceType = Literal["reachable", "constant-orientation"]
ConstraintMode = Literal["inequalities", "solve"]

#: Default half-width of the narrow inequalities (6.16), in the units of each coordinate.
DEFAULT_TOLERANCE = 0.01


@dataclass(frozen=True)
class WorkspaceSpec:
    """What workspace to compute. ``orientation``: ``{pose name: value}`` for every pose
    coordinate outside the workspace axes (constant-orientation only); ``tolerance``: the
    epsilon of (6.16) (None: :data:`DEFAULT_TOLERANCE`); ``box_lo``/``box_hi``: the box B
    (needed by ``solve``); ``coordinates``: what is sampled, "actuated" joints by default
    (robots may offer others, e.g. HyReCRo's "intermediate", 6.2)."""

    type: WorkspaceType = "reachable"
    orientation: Mapping[str, Any] | None = None
    tolerance: float | None = None
    constraint: ConstraintMode = "inequalities"
    collisions: bool = True
    box_lo: tuple[float, ...] | None = None
    box_hi: tuple[float, ...] | None = None
    coordinates: str = "actuated"


def default_axes(robot: Robot[Any]) -> tuple[str, ...]:
    """The non-angular pose coordinates when there are 2 or 3 of them, else the whole pose
    (e.g. the 2RPR-PR's (phi, y) plane)."""
    lin = tuple(n for n, a in zip(robot.pose_names, robot.pose_angular, strict=True) if not a)
    if 2 <= len(lin) <= 3:
        return lin
    return tuple(robot.pose_names)


def orientation_names(robot: Robot[Any]) -> tuple[str, ...]:
    axes = set(robot.workspace_axes())
    return tuple(n for n in robot.pose_names if n not in axes)


def _orientation_vector(robot: Robot[Any], orientation: Mapping[str, Any] | None) -> np.ndarray:
    names = orientation_names(robot)
    if not names:
        raise FieldError("type", f"{robot.kind} has no orientation coordinates outside its workspace axes")
    if orientation is None or not isinstance(orientation, Mapping):
        raise FieldError("orientation", f"required: an object with {list(names)}")
    for n in names:
        if n not in orientation:
            raise FieldError(f"orientation.{n}", "missing")
    unknown = sorted(set(orientation) - set(names))
    if unknown:
        raise FieldError(f"orientation.{unknown[0]}", f"unknown; expected {list(names)}")
    out = []
    for n in names:
        v = orientation[n]
        out.append(check_finite(v, f"orientation.{n}"))
    return np.array(out)


def fk_map(
    robot: Robot[G],
    g: G,
    q: np.ndarray,
    orientation: Mapping[str, float] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    collisions: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(*batch, m, d)`` and validity ``(*batch, m)`` of every FK solution of joints
    ``q (*batch, n)``: real, within orientation tolerance (when given), collision-free."""
    sols = robot.fk(g, q)
    x = np.real(sols.pose)
    names = robot.pose_names
    ax = [names.index(a) for a in robot.workspace_axes()]
    valid = np.asarray(sols.real, dtype=bool).copy()
    if orientation is not None:
        target = _orientation_vector(robot, orientation)
        oi = [names.index(n) for n in orientation_names(robot)]
        diff = x[..., oi] - target
        ang = np.array([robot.pose_angular[i] for i in oi])
        diff = np.where(ang, np.angle(np.exp(1j * diff)), diff)
        valid &= np.all(np.abs(diff) <= tolerance, axis=-1)
    if collisions:
        qb = np.broadcast_to(np.real(q)[..., None, :], (*x.shape[:-1], q.shape[-1]))
        valid &= ~np.asarray(robot.collides(g, qb, x), dtype=bool)
    return x[..., ax], valid


def ik_map(
    robot: Robot[G], g: G, p: np.ndarray, orientation: Mapping[str, float], collisions: bool
) -> tuple[np.ndarray, np.ndarray]:
    """6.5.2.2 with q_ind = the task-space point ``p (N, d)``: solve every joint by IK at the
    desired orientation; valid where some working mode is real, in limits, collision-free.
    Returns ``(N, 1, d)`` points and ``(N, 1)`` validity."""
    names = robot.pose_names
    target = _orientation_vector(robot, orientation)
    x = np.empty((p.shape[0], len(names)))
    for j, a in enumerate(robot.workspace_axes()):
        x[:, names.index(a)] = p[:, j]
    for j, n in enumerate(orientation_names(robot)):
        x[:, names.index(n)] = target[j]
    sols = robot.workspace_ik(g, x)
    ok = np.asarray(sols.real, bool) & np.asarray(sols.within_limits, bool)
    if collisions:  # only where a working mode is otherwise valid (collision checks are costly)
        s, m = np.nonzero(ok)
        if s.size:
            hit = np.asarray(robot.collides(g, np.real(sols.joints[s, m]), x[s]), dtype=bool)
            ok[s[hit], m[hit]] = False
    return p[:, None, :].copy(), np.any(ok, axis=-1)[:, None]


def problem(robot: Robot[G], g: G, spec: WorkspaceSpec) -> W.Problem:
    """The default :class:`~kinematics.workspace.Problem` for ``spec`` (module docstring)."""
    axes = robot.workspace_axes()
    if spec.type not in ("reachable", "constant-orientation"):
        raise FieldError("type", "must be 'reachable' or 'constant-orientation'")
    if spec.constraint not in ("inequalities", "solve"):
        raise FieldError("constraint", "must be 'inequalities' or 'solve'")
    if spec.coordinates != "actuated":
        raise FieldError("coordinates", f"{robot.kind} samples only its 'actuated' joints")
    tol = DEFAULT_TOLERANCE if spec.tolerance is None else spec.tolerance
    if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0 < tol < 1e6:
        raise FieldError("tolerance", "must be a positive number")
    lo, hi = robot.joint_limits(g)
    joints = W.SamplingSpace(lo, hi, robot.unbounded_joints(g), tuple(robot.joint_names))
    collisions = bool(spec.collisions)
    if spec.type == "reachable":
        if spec.orientation is not None:
            raise FieldError("orientation", "only for type 'constant-orientation'")

        def reach(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return _flat(robot.workspace_map(g, q, None, tol, collisions), q.shape[0], len(axes))

        return W.Problem(joints, reach, axes)
    _orientation_vector(robot, spec.orientation)  # validate now, not inside a job
    orientation = dict(spec.orientation or {})
    if spec.constraint == "inequalities":

        def narrow(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            out = robot.workspace_map(g, q, orientation, tol, collisions)
            return _flat(out, q.shape[0], len(axes))

        return W.Problem(joints, narrow, axes)
    if spec.box_lo is None or spec.box_hi is None:
        raise FieldError("box", "required by constraint 'solve' (the independent coordinates)")
    for name, v in (("min", spec.box_lo), ("max", spec.box_hi)):
        if len(v) != len(axes):
            raise FieldError(f"box.{name}", f"needs {len(axes)} entries, one per axis {list(axes)}")
    b_lo, b_hi = np.asarray(spec.box_lo, float), np.asarray(spec.box_hi, float)
    box = W.SamplingSpace(b_lo, b_hi, np.zeros(b_lo.shape, bool), axes)

    def solve(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return ik_map(robot, g, p, orientation, collisions)

    return W.Problem(box, solve, axes)


def _flat(out: tuple[np.ndarray, np.ndarray], n: int, d: int) -> tuple[np.ndarray, np.ndarray]:
    """Accept ``(N, d)``/``(N,)`` (one point per sample) or ``(N, m, d)``/``(N, m)``."""
    pts, valid = np.asarray(out[0]), np.asarray(out[1], dtype=bool)
    if pts.shape == (n, d) and valid.shape == (n,):
        return pts[:, None, :], valid[:, None]
    if pts.ndim == 3 and pts.shape[0] == n and pts.shape[2] == d and valid.shape == pts.shape[:2]:
        return pts, valid
    raise ValueError(f"workspace_map returned {pts.shape} / {valid.shape}; expected (N, [m,] {d})")
