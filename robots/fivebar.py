"""The planar 5R (five-bar) robot of PaRoLa (thesis 4.3.1, figs. 4.3b, 4.11-4.14), kind ``5r``.

Maths in :mod:`kinematics.fivebar`; this module holds the geometry, presets, limits, JSON
names, scene and the data of the 5R lab panels (real plane, joint plane, workspace split).
Joints ``(theta1, theta2)``, pose ``(x, y)`` of P; drawn in the z = 0 plane.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_positive, rotations
from kinematics import fivebar as K
from robots._base import (
    FKSolutions,
    IKSolutions,
    JointSpec,
    Primitive,
    Segment,
    SingularityCurve,
    Sphere,
    vec3,
)
from robots._params import param
from robots._planar import check_options, int_value, polylines
from robots._planning import PlanningRobot


@dataclass(frozen=True)
class FiveBarGeometry:
    """Design of fig. 4.3b (arbitrary length units).

    l1, l4: proximal links at A1 = (0, 0) and A2 = (d, 0); l2, l3: distal links B1-P, B2-P;
    d: distance between the fixed joints. All > 0.
    """

    l1: float = param(1.0, "u", "proximal link A1-B1 (driven by theta1)")
    l2: float = param(1.0, "u", "distal link B1-P")
    l3: float = param(1.0, "u", "distal link B2-P")
    l4: float = param(1.0, "u", "proximal link A2-B2 (driven by theta2)")
    d: float = param(1.0, "u", "distance between the fixed joints A1 = (0, 0) and A2 = (d, 0)")

    def __post_init__(self) -> None:
        for name in ("l1", "l2", "l3", "l4", "d"):
            check_positive(getattr(self, name), f"geometry.{name}")

    @property
    def g(self) -> K.Geometry:
        return float(self.l1), float(self.l2), float(self.l3), float(self.l4), float(self.d)


class FiveBar(PlanningRobot):
    kind = "5r"
    name = "5R planar robot (five-bar)"
    Geometry = FiveBarGeometry
    presets = {
        # Fig. 4.11a: all four links equal, lens-shaped workspace with parallel singularities.
        "equal-links": FiveBarGeometry(),
        # Fig. 4.11b: short proximal links, the workspace splits in two singularity-free parts.
        "short-proximal": FiveBarGeometry(l1=0.3, l4=0.3),
    }
    joint_names = ("theta1", "theta2")
    pose_names = ("x", "y")
    pose_angular = (False, False)
    #: no angular pose coordinate for the modified-polar plot (3.27); the 5R panel lists
    #: both solutions with their imaginary parts instead
    complex_coordinate = "y"
    planar = True
    #: working-mode labels (elbow of leg 1, elbow of leg 2), index as in kinematics.fivebar
    working_modes = ("++", "+-", "-+", "--")
    ee_dofs = ((True, True, False), False)

    def ee_frame(self, g: FiveBarGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The end effector P in the z = 0 plane (no orientation)."""
        return np.array([float(np.real(x[0])), float(np.real(x[1])), 0.0]), rotations.wxyz_from_yaw(0.0)

    def pose_from_frame(self, g: FiveBarGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        return np.array([float(position[0]), float(position[1])])

    def joint_specs(self, g: FiveBarGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, -np.pi, np.pi, "rad") for n in self.joint_names)

    def unbounded_joints(self, g: FiveBarGeometry) -> np.ndarray:
        """Both revolute joints turn freely (the limits are one turn)."""
        return np.ones(2, dtype=bool)

    def home(self, g: FiveBarGeometry) -> np.ndarray:
        """IK of P above the middle of the base, elbows outwards ("+-"), else the first real
        working mode, else theta = (pi/2, pi/2)."""
        reach = min(g.l1 + g.l2, g.l4 + g.l3)
        y = np.sqrt(max(reach**2 - (g.d / 2) ** 2, 0.0)) * 0.75
        q = K.inverse(g.g, np.array([g.d / 2, y]))
        real = np.all(np.abs(q.imag) <= 1e-12, axis=-1)
        for m in (1, 0, 2, 3):
            if real[m]:
                return q[m].real
        return np.array([np.pi / 2, np.pi / 2])

    def fk(self, g: FiveBarGeometry, q: np.ndarray) -> FKSolutions:
        """Both assembly modes (circle-circle intersection); raises FieldError where B1 = B2."""
        f = K.forward(g.g, q)
        if np.any(f.degenerate):
            raise FieldError("joints", "B1 = B2: the distal circles are concentric (no isolated FK)")
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: FiveBarGeometry, x: np.ndarray) -> IKSolutions:
        """The four working modes ``working_modes``; complex where a leg cannot reach."""
        return self.ik_solutions(g, K.inverse(g.g, x))

    def parallel_det(self, g: FiveBarGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """cross(P - B1, P - B2) / (l2 l3): the sine of the angle between the distal links,
        zero when P, B1, B2 align (the parallel singularity); its sign is the assembly mode
        (positive for mode 0, P to the left of B1 -> B2)."""
        return K.det_parallel(g.g, q, x) / (g.l2 * g.l3)

    def singularities(self, g: FiveBarGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel singularities in the joint plane (|B1 B2| = l2 + l3 or |l2 - l3|, the
        border of the non-assemblable region, fig. 4.13) and serial ones (a leg stretched or
        folded). Option ``samples`` (int, 32..721, default 181): grid size per joint."""
        check_options(options, {"samples"})
        n = int_value(options, "samples", 181, 32, 721)
        curves = [
            SingularityCurve("parallel", q, p, label="P, B1, B2 aligned")
            for q, p in K.parallel_curves(g.g, n)
        ]
        curves += [
            SingularityCurve("serial", q, p, label=label) for q, p, label in K.serial_curves(g.g, 2 * n)
        ]
        return curves

    def scene(self, g: FiveBarGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        b1, b2 = K.elbows(g.g, np.real(np.asarray(q, dtype=complex)).astype(float))
        p = np.real(np.asarray(x, dtype=complex)).astype(float)
        r = 0.025 * K.scale_of(g.g)
        a1, a2 = np.array([0.0, 0.0]), np.array([g.d, 0.0])
        return [
            Segment("base", vec3(a1), vec3(a2), r, "base"),
            Segment("proximal1", vec3(a1), vec3(b1), r, "actuator"),
            Segment("proximal2", vec3(a2), vec3(b2), r, "actuator"),
            Segment("distal1", vec3(b1), vec3(p), r, "link"),
            Segment("distal2", vec3(b2), vec3(p), r, "link"),
            Sphere("A1", vec3(a1), 1.6 * r, "base"),
            Sphere("A2", vec3(a2), 1.6 * r, "base"),
            Sphere("B1", vec3(b1), 1.4 * r),
            Sphere("B2", vec3(b2), 1.4 * r),
            Sphere("P", vec3(p), 1.8 * r, "tool"),
        ]

    # -- data of the 5R lab panels -------------------------------------------------------

    def real_plane(self, g: FiveBarGeometry, q: np.ndarray) -> dict[str, np.ndarray]:
        """The two circles (B1, l2), (B2, l3) of the real plane and their real
        intersections (the assembly modes) for joints ``q (2,)``."""
        return K.real_plane(g.g, q)

    def joint_plane(self, g: FiveBarGeometry, n: int = 121) -> dict[str, Any]:
        """Fig. 4.13: the real-assembly-mode count on an ``n x n`` grid of [-pi, pi)^2
        (0 where the robot cannot be assembled) and the parallel-singularity curves."""
        theta, count = K.assembly_grid(g.g, n)
        return {
            "theta": theta,
            "count": count,
            "parallel": [q for q, _ in K.parallel_curves(g.g, n)],
        }

    def task_plane(self, g: FiveBarGeometry, n: int = 161) -> dict[str, Any]:
        """Fig. 4.11: workspace grid, its border arcs (serial singularities), the
        parallel-singularity curves in the task plane and the number of connected parts."""
        x, y, mask = K.workspace_grid(g.g, n)
        return {
            "x": x,
            "y": y,
            "mask": mask,
            "boundary": K.workspace_boundary(g.g),
            "parallel": [p for _, p in K.parallel_curves(g.g, 121)],
            "components": K.workspace_components(g.g, n),
        }

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {
            "task-plane": self._verb_task_plane,
            "real-plane": self._verb_real_plane,
            "joint-plane": self._verb_joint_plane,
        }

    def _verb_task_plane(self, g: FiveBarGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"samples"})
        w = self.task_plane(g, int_value(body, "samples", 161, 32, 401))
        return {
            "components": w["components"],
            "boundary": polylines(w["boundary"]),
            "parallel": polylines(w["parallel"]),
        }

    def _verb_real_plane(self, g: FiveBarGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"joints"})
        if "joints" not in body:
            raise FieldError("joints", "missing")
        q = self.parse_joints(body["joints"])
        if q.ndim != 1:
            raise FieldError("joints", "must be one joint vector, not a batch")
        rp = self.real_plane(g, q)
        return {
            "circle1": polylines([rp["circle1"]])[0],
            "circle2": polylines([rp["circle2"]])[0],
            "intersections": polylines([rp["intersections"]])[0],
        }

    def _verb_joint_plane(self, g: FiveBarGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"samples"})
        jp = self.joint_plane(g, int_value(body, "samples", 121, 16, 361))
        return {
            "theta": jp["theta"].tolist(),
            "count": jp["count"].tolist(),
            "parallel": polylines(jp["parallel"]),
        }
