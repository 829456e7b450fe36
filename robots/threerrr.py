"""The planar 3RRR robot (thesis 7.3.3, fig. 7.13, eqs. 7.17-7.19; PaRoLa 4.3.1), kind ``3rrr``.

Maths in :mod:`kinematics.threerrr`. Joints ``(alpha1, alpha2, alpha3)``, pose ``(x, y, phi)``
of the platform centre; up to six assembly modes (complex included) and eight working modes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_finite, check_positive
from kinematics import threerrr as K
from robots._base import (
    SCALE_FLOOR,
    FKSolutions,
    IKSolutions,
    JointSpec,
    Polygon,
    PoseSpec,
    Primitive,
    Segment,
    SingularityCurve,
    Sphere,
    design_scale,
    vec3,
)
from robots._contracts import CuspFinder, PlanarWorkspace, PlanarWorkspaceMap, SliceSingularities
from robots._params import param
from robots._planar import PlatformFrameXYPhi, check_options, choice, float_value, int_value, polylines
from robots._planning import PlanningRobot, UnorderedLatticeFK


def _triple(value: Any, name: str) -> tuple[float, float, float]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 3:
        raise FieldError(f"geometry.{name}", "must be a list of 3 positive numbers")
    a, b, c = (check_positive(v, f"geometry.{name}") for v in value)
    return a, b, c


@dataclass(frozen=True)
class ThreeRRRGeometry:
    """Design of fig. 7.13 (metres): a, b: proximal and distal link lengths of the three
    legs; h: side of the platform triangle; O2 = (c2x, 0), O3 = (c3x, c3y) (O1 = (0, 0)).
    Thesis values a_j = 0.18, b_j = 0.22, h = 0.15, c2x = 0.5, c3x = c3y = 0.3."""

    a: tuple[float, float, float] = param((0.18, 0.18, 0.18), "m", "proximal link length a_j of leg j")
    b: tuple[float, float, float] = param((0.22, 0.22, 0.22), "m", "distal link length b_j of leg j")
    h: float = param(0.15, "m", "side of the platform triangle")
    c2x: float = param(0.5, "m", "x of the base joint O2 = (c2x, 0)")
    c3x: float = param(0.3, "m", "x of the base joint O3 = (c3x, c3y)")
    c3y: float = param(0.3, "m", "y of the base joint O3 = (c3x, c3y)")

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _triple(self.a, "a"))
        object.__setattr__(self, "b", _triple(self.b, "b"))
        check_positive(self.h, "geometry.h")
        # the link lengths are lengths, not coordinates: the ratio guard applies to each
        floor = SCALE_FLOOR * design_scale(self)
        for name in ("a", "b"):
            if min(getattr(self, name)) < floor:
                raise FieldError(
                    f"geometry.{name}", f"each length must be at least {floor:.6g} (1e-9 x the design scale)"
                )
        c2x = check_finite(self.c2x, "geometry.c2x")
        c3x = check_finite(self.c3x, "geometry.c3x")
        c3y = check_finite(self.c3y, "geometry.c3y")
        if c2x == 0.0:
            raise FieldError("geometry.c2x", "must not be 0 (O2 would coincide with O1)")
        if c3y == 0.0 and c3x in (0.0, c2x):
            raise FieldError("geometry.c3y", "O3 must differ from O1 and O2")

    @property
    def g(self) -> K.Geometry:
        return (
            np.array(self.a, dtype=float),
            np.array(self.b, dtype=float),
            float(self.h),
            float(self.c2x),
            float(self.c3x),
            float(self.c3y),
        )


class ThreeRRR(
    PlatformFrameXYPhi,
    UnorderedLatticeFK,
    PlanningRobot[ThreeRRRGeometry],
    SliceSingularities[ThreeRRRGeometry],
    CuspFinder[ThreeRRRGeometry],
    PlanarWorkspace[ThreeRRRGeometry],
):
    kind = "3rrr"
    name = "3RRR planar robot"
    Geometry = ThreeRRRGeometry
    presets = {
        "thesis-7.3.3": ThreeRRRGeometry(),
        "long-distal": ThreeRRRGeometry(a=(0.15, 0.15, 0.15), b=(0.3, 0.3, 0.3)),
    }
    joint_names = ("alpha1", "alpha2", "alpha3")
    pose_specs = (
        PoseSpec("x", False, "m"),
        PoseSpec("y", False, "m"),
        PoseSpec("phi", True, "rad"),
    )
    complex_coordinate = "phi"
    planar = True
    length_unit = "m"

    #: working-mode labels (elbow of legs 1, 2, 3), index 4 i1 + 2 i2 + i3
    working_modes = ("+++", "++-", "+-+", "+--", "-++", "-+-", "--+", "---")

    def joint_specs(self, g: ThreeRRRGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, -np.pi, np.pi, "rad") for n in self.joint_names)

    def unbounded_joints(self, g: ThreeRRRGeometry) -> np.ndarray:
        """The three revolute joints turn freely (no limits in thesis 7.3.3)."""
        return np.ones(3, dtype=bool)

    def home(self, g: ThreeRRRGeometry) -> np.ndarray:
        """IK of the platform at the centroid of O1 O2 O3 with phi = 0, first real mode."""
        o = K.base_points(g.g)
        pose = np.array([*o.mean(axis=0), 0.0])
        q = K.inverse(g.g, pose)
        real = np.nonzero(np.all(np.abs(q.imag) <= 1e-12, axis=-1))[0]
        return q[real[0]].real if real.size else np.zeros(3)

    def fk(self, g: ThreeRRRGeometry, q: np.ndarray, ordered: bool = True) -> FKSolutions:
        """Up to six assembly modes (the three-circle sextic), complex included.
        ``ordered=False`` (the planning lattice): the sextic's roots from the compiled
        Aberth-Ehrlich continuation, the same solutions in another order per cell.
        FieldError naming the joint for a non-finite angle."""
        for j, name in enumerate(self.joint_names):
            if not np.all(np.isfinite(np.asarray(q, dtype=float)[..., j])):
                raise FieldError(f"joints.{name}", "must be a finite angle")
        f = K.forward(g.g, q, ordered)
        if np.any(f.degenerate):
            raise FieldError("joints", "the FK polynomial vanishes: self-motion, no isolated solutions")
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: ThreeRRRGeometry, x: np.ndarray) -> IKSolutions:
        """The eight working modes ``working_modes``; complex where a leg cannot reach."""
        return self.ik_solutions(g, K.inverse(g.g, x))

    #: a slice of the 3-circle sextic costs ~80 us per cell: 128^2 cells per slice
    planning_grid = 128
    planning_grid_3d = 24

    def parallel_det(self, g: ThreeRRRGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """det J_pose of (7.17)-(7.19) (rows (u_j, cross(R q_j, u_j)), |u_j| = b_j, the
        cross product at most b_j h) divided by mean(b)^3 h: dimensionless, zero at
        parallel singularities."""
        return K.det_parallel(g.g, q, x) / (np.mean(g.b) ** 3 * g.h)

    def slice_options(self, g: ThreeRRRGeometry, options: Mapping[str, Any]) -> tuple[int, float, int]:
        """Parse ``fixed`` (default alpha1), ``value`` (rad, default: home) and ``samples``
        (48..241, default 121)."""
        check_options(options, {"fixed", "value", "samples"})
        fixed = self.joint_names.index(choice(options, "fixed", "alpha1", self.joint_names))
        value = float_value(options, "value", float(self.home(g)[fixed]), -np.pi, np.pi)
        return fixed, float(value), int_value(options, "samples", 121, 48, 241)

    def singularities(self, g: ThreeRRRGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel and serial singularities in the slice alpha_fixed = value of the joint
        space (fig. 4.10c); options ``fixed``, ``value``, ``samples``."""
        fixed, value, n = self.slice_options(g, options)
        return [
            SingularityCurve(kind, q, p, label=f"{kind}, {self.joint_names[fixed]} fixed")
            for kind, q, p in K.slice_curves(g.g, fixed, value, n)
        ]

    def scene(self, g: ThreeRRRGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        alpha = np.real(np.asarray(q, dtype=complex)).astype(float)
        pose = np.real(np.asarray(x, dtype=complex)).astype(float)
        o = K.base_points(g.g)
        a = K.elbows(g.g, alpha)
        b = K.platform_joints(g.g, pose)
        r = 0.02 * K.scale_of(g.g)
        prims: list[Primitive] = [Polygon("platform", tuple(vec3(p) for p in b), "platform")]
        for j in range(3):
            prims += [
                Segment(f"proximal{j + 1}", vec3(o[j]), vec3(a[j]), r, "actuator"),
                Segment(f"distal{j + 1}", vec3(a[j]), vec3(b[j]), r, "link"),
                Sphere(f"O{j + 1}", vec3(o[j]), 1.6 * r, "base"),
                Sphere(f"A{j + 1}", vec3(a[j]), 1.3 * r),
                Sphere(f"B{j + 1}", vec3(b[j]), 1.3 * r),
            ]
        prims.append(Sphere("P", vec3(pose[:2]), 1.2 * r, "tool"))
        return prims

    # -- data of the 3RRR lab panels -----------------------------------------------------

    def cusps(
        self,
        g: ThreeRRRGeometry,
        fixed: int,
        value: float,
        n: int = 81,
        keep: Callable[[np.ndarray], bool] | None = None,
    ) -> np.ndarray:
        """Verified cusps ``(m, 3)`` (joints) of the slice alpha_fixed = value;
        ``keep(joints)`` picks the candidates worth refining (a planner asks only for the
        ones its path may wind around)."""
        return K.cusps(g.g, fixed, value, K.slice_curves(g.g, fixed, value, n), keep)[0]

    def cusp_path(
        self, g: ThreeRRRGeometry, cusp: np.ndarray, fixed: int, radius: float = 0.03, steps: int = 2000
    ) -> np.ndarray:
        """Joints ``(steps, 3)`` of a closed circle around ``cusp`` in the slice plane,
        starting inside the cusp's three-solution wedge (:func:`kinematics.threerrr.cusp_loop`)."""
        return K.cusp_loop(g.g, fixed, np.asarray(cusp, dtype=float), radius, steps)

    def planar_workspace(self, g: ThreeRRRGeometry, phi: float | None, n: int = 121) -> PlanarWorkspaceMap:
        """Constant-orientation (``phi``) or reachable (``phi=None``) workspace of P
        (figs. 4.10a-b) and its border."""
        x, y, mask = K.workspace_grid(g.g, phi, n)
        from kinematics.threerpr import workspace_boundary

        return PlanarWorkspaceMap(x, y, mask, workspace_boundary(mask, x, y))

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"planar-workspace": self._verb_planar_workspace, "cusps": self._verb_cusps}

    def _verb_planar_workspace(self, g: ThreeRRRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"phi", "samples"})
        phi = float_value(body, "phi", None, -2 * np.pi, 2 * np.pi)
        w = self.planar_workspace(g, phi, int_value(body, "samples", 121, 32, 301))
        return {
            "phi": phi,
            "boundary": polylines(w.boundary),
            "area": w.area,
        }

    def _verb_cusps(self, g: ThreeRRRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        fixed, value, n = self.slice_options(g, body)
        return {"cusps": [self.joints_dict(c) for c in self.cusps(g, fixed, value, n)]}
