"""Interior-barrier problems of the robots (thesis 7.3) and the thesis's examples (table 7.1).

:func:`barrier_problem` builds the :class:`kinematics.barriers.RedundantProblem` of a robot
kind from its geometry, the fixed task coordinates and the collision flag; :data:`EXAMPLES`
holds the six experiments of table 7.1, with their task box, grid, sweep resolution and
factors (experiments 3-4: the Stewart platform with 2D manifolds, ``r = 2``, beta passive).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_finite
from kinematics.barriers import BarrierParams, RedundantProblem, TaskGrid, node_manifolds
from kinematics.barriers.follow import ManifoldPath, follow_manifold
from kinematics.barriers.stewart import StewartBarriers
from kinematics.barriers.stewart2d import StewartBarriers2D
from kinematics.barriers.threerrr import ThreeRRRBarriers
from robots.stewart import StewartGeometry
from robots.threerrr import ThreeRRRGeometry

#: task variables of the barrier slice per robot kind, and the fixed coordinates with defaults
TASK_AXES: dict[str, tuple[str, str]] = {"stewart": ("y", "z"), "3rrr": ("x", "y")}
FIXED: dict[str, dict[str, float]] = {"stewart": {"x": 0.3, "alpha": 0.63, "beta": 0.0}, "3rrr": {}}


def barrier_kinds() -> tuple[str, ...]:
    return tuple(TASK_AXES)


#: manifold dimensions r per robot kind (Stewart: 1 with beta fixed, 7.3.1; 2 with beta
#: passive, 7.3.2)
DIMENSIONS: dict[str, tuple[int, ...]] = {"stewart": (1, 2), "3rrr": (1,)}


def fixed_names(kind: str, r: int = 1) -> tuple[str, ...]:
    """The fixed task coordinates of ``kind`` with r-dimensional manifolds."""
    names = tuple(FIXED[kind])
    return tuple(n for n in names if n != "beta") if (kind, r) == ("stewart", 2) else names


def barrier_problem(
    kind: str,
    geometry: Any,
    fixed: Mapping[str, float] | None = None,
    collisions: bool = False,
    r: int = 1,
) -> RedundantProblem:
    """The system (7.2) of robot ``kind`` (geometry dataclass of ``robots``) with the fixed
    coordinates ``fixed`` (defaults of 7.3.1 for the Stewart platform) and r-dimensional
    self-motion manifolds (``r = 2``: the Stewart platform of 7.3.2, beta passive)."""
    if kind not in TASK_AXES:
        raise FieldError("kind", f"no interior-barrier analysis for {kind!r} (have {', '.join(TASK_AXES)})")
    if r not in DIMENSIONS[kind]:
        raise FieldError("r", f"{kind} has manifold dimensions {', '.join(map(str, DIMENSIONS[kind]))}")
    names = fixed_names(kind, r)
    values = {n: v for n, v in FIXED[kind].items() if n in names}
    for name, v in (fixed or {}).items():
        if name not in values:
            raise FieldError(
                f"fixed.{name}", f"not a fixed coordinate of {kind} (have {', '.join(values) or 'none'})"
            )
        values[name] = check_finite(v, f"fixed.{name}")
    if kind == "3rrr":
        g3 = geometry if isinstance(geometry, ThreeRRRGeometry) else ThreeRRRGeometry()
        return ThreeRRRBarriers(g3.g, collisions=bool(collisions))
    g = geometry if isinstance(geometry, StewartGeometry) else StewartGeometry()
    if r == 2:
        return StewartBarriers2D(
            np.array(g.a, dtype=float),
            np.array(g.b, dtype=float),
            x=values["x"],
            alpha=values["alpha"],
            theta_min=float(g.rho_min),
            theta_max=float(g.rho_max),
            collisions=bool(collisions),
        )
    return StewartBarriers(
        np.array(g.a, dtype=float),
        np.array(g.b, dtype=float),
        x=values["x"],
        alpha=values["alpha"],
        beta=values["beta"],
        theta_min=float(g.rho_min),
        theta_max=float(g.rho_max),
        collisions=bool(collisions),
    )


@dataclass(frozen=True)
class NodeDetail:
    """The self-motion manifolds at one task point ``t``: the robot's joints of every sample
    ``joints (N, n_joints)``, its manifold ``labels (N,)`` and one configuration per manifold
    ``representatives (count, n_joints)`` (the sample nearest the manifold's mean)."""

    t: np.ndarray
    joints: np.ndarray
    labels: np.ndarray
    count: int
    representatives: np.ndarray


def manifolds_at(kind: str, problem: RedundantProblem, t: np.ndarray, params: BarrierParams) -> NodeDetail:
    """The manifolds of robot ``kind`` at task point ``t (2,)`` (Algorithms 5-6), in the
    robot's joints: the 3RRR's augmented coordinates (7.13) are turned back into alpha_j."""
    m = node_manifolds(problem, t, params)
    theta = m.clustered.samples.theta
    joints = robot_joints(kind, theta)
    labels = m.clustered.labels
    reps = []
    for k in range(m.count):
        th = theta[labels == k]
        reps.append(joints[labels == k][int(np.argmin(np.linalg.norm(th - th.mean(axis=0), axis=1)))])
    rep = np.array(reps).reshape(m.count, joints.shape[1])
    return NodeDetail(t, joints, labels, m.count, rep)


def robot_joints(kind: str, theta: np.ndarray) -> np.ndarray:
    """The robot's joints of the augmented coordinates ``theta (..., n)`` (3RRR: (7.13) turned
    back into alpha_j; the Stewart leg lengths are the joints)."""
    return np.arctan2(theta[..., 1::2], theta[..., 0::2]) if kind == "3rrr" else theta


@dataclass(frozen=True)
class DragResult:
    """A walk of the task point on one manifold (fig. 7.18): the path and the robot's joints
    at its last node."""

    path: ManifoldPath
    joints: np.ndarray


def drag(
    kind: str,
    problem: RedundantProblem,
    grid: TaskGrid,
    params: BarrierParams,
    start: np.ndarray,
    manifold: int,
    target: np.ndarray,
) -> DragResult:
    """Move the task point of robot ``kind`` from ``start`` on manifold ``manifold`` towards
    ``target`` until it arrives or its manifold vanishes."""
    path = follow_manifold(problem, grid, params, start, manifold, target)
    return DragResult(path, robot_joints(kind, path.theta))


@dataclass(frozen=True)
class Example:
    """One experiment of table 7.1."""

    number: int
    kind: str
    collisions: bool
    grid: TaskGrid
    params: BarrierParams
    thesis_minutes: float
    figure: str
    r: int = 1

    def problem(self) -> RedundantProblem:
        return barrier_problem(self.kind, None, None, self.collisions, self.r)

    def scaled(self, fraction: float) -> TaskGrid:
        """The same task box with about ``fraction`` of the nodes per axis."""
        counts = tuple(max(3, round(c * fraction)) for c in self.grid.counts)
        return TaskGrid(self.grid.lower, self.grid.upper, counts)


_STEWART_1D = TaskGrid((-0.41, 0.41), (0.15, 0.81), (400, 400))
_STEWART_2D = TaskGrid((-0.46, 0.28), (0.38, 0.83), (160, 160))
_RRR = TaskGrid((0.0, -0.19), (0.5, 0.41), (200, 200))
EXAMPLES: dict[str, Example] = {
    "stewart-1d": Example(1, "stewart", False, _STEWART_1D, BarrierParams(400, 1.5, 15.0), 9.5, "7.9"),
    "stewart-1d-collisions": Example(
        2, "stewart", True, _STEWART_1D, BarrierParams(400, 1.5, 15.0), 10.1, "7.10"
    ),
    "stewart-2d": Example(3, "stewart", False, _STEWART_2D, BarrierParams(60, 1.5, 15.0), 116.0, "7.11", 2),
    "stewart-2d-collisions": Example(
        4, "stewart", True, _STEWART_2D, BarrierParams(60, 1.5, 15.0), 110.0, "7.12", 2
    ),
    "3rrr": Example(5, "3rrr", False, _RRR, BarrierParams(200, 1.5, 2.0), 27.0, "7.14"),
    "3rrr-collisions": Example(6, "3rrr", True, _RRR, BarrierParams(200, 1.5, 2.0), 17.0, "7.15"),
}
