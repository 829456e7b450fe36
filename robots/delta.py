"""Delta robot (thesis 4.3.1, fig. 4.3e; fig. 4.10c-d), kind ``delta``.

Maths in :mod:`kinematics.delta`; this module holds the geometry, presets, limits, JSON
names, the scene and the data of the lab panels. Joints ``(theta1, theta2, theta3)`` (rad,
0 = arm horizontal pointing outward, positive downward); pose ``(x, y, z)`` of the platform
centre (z < 0 below the base).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_number, check_positive
from kinematics import delta as K
from robots._base import (
    MAX_OPTION,
    FKSolutions,
    IKSolutions,
    JointSpec,
    Polygon,
    PoseSpec,
    Primitive,
    Segment,
    SingularityCurve,
    Sphere,
    option_pair,
    vec3,
)
from robots._contracts import SliceSingularities, WorkspaceSlice
from robots._params import param
from robots._planning import PlanningRobot

#: Joint limits (rad): the arm cannot rise more than 60 deg above horizontal nor fold past
#: 110 deg below it (interference with the base), common for industrial Deltas.
THETA_MIN = -np.pi / 3
THETA_MAX = 11 * np.pi / 18


@dataclass(frozen=True)
class DeltaGeometry:
    """Design of fig. 4.3e (metres).

    R: radius of the arm hinges on the base; r: radius of the forearm joints on the
    platform; la: arm length (hinge to elbow); lb: forearm (parallelogram) length.
    All > 0; la + lb > |R - r| so that the platform can be assembled.
    """

    R: float = param(0.2, "m", "radius of the arm hinges on the base")
    r: float = param(0.05, "m", "radius of the forearm joints on the platform")
    la: float = param(0.25, "m", "arm length (hinge to elbow)")
    lb: float = param(0.5, "m", "forearm (parallelogram) length")

    def __post_init__(self) -> None:
        R = check_positive(self.R, "geometry.R")
        r = check_positive(self.r, "geometry.r")
        la = check_positive(self.la, "geometry.la")
        lb = check_positive(self.lb, "geometry.lb")
        if la + lb <= abs(R - r):
            raise FieldError("geometry.lb", "la + lb must exceed |R - r| (the platform cannot be assembled)")

    @property
    def g(self) -> K.Geometry:
        """The tuple ``(R, r, la, lb)`` taken by :mod:`kinematics.delta`."""
        return float(self.R), float(self.r), float(self.la), float(self.lb)


class Delta(PlanningRobot[DeltaGeometry], SliceSingularities[DeltaGeometry]):
    kind = "delta"
    name = "Delta robot"
    Geometry = DeltaGeometry
    presets = {
        "default": DeltaGeometry(),
        # Long arms relative to the forearms: the parallel-singularity surface enters the
        # joint limits (fig. 4.10c-like slices inside the range).
        "short-forearm": DeltaGeometry(R=0.2, r=0.05, la=0.3, lb=0.42),
    }
    joint_names = ("theta1", "theta2", "theta3")
    pose_specs = (
        PoseSpec("x", False, "m"),
        PoseSpec("y", False, "m"),
        PoseSpec("z", False, "m"),
    )
    complex_coordinate = "z"
    planar = False
    length_unit = "m"
    ee_dofs = ((True, True, True), False)

    planning_grid_3d = 48

    def parallel_det(self, g: DeltaGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """det[P - C_i] / lb^3 (rows: the three forearms as unit vectors): dimensionless,
        |det| <= 1, zero when the forearms are coplanar (parallel singularity)."""
        return K.det_jpose(g.g, q, x) / (8 * g.lb**3)

    def joint_specs(self, g: DeltaGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, THETA_MIN, THETA_MAX, "rad") for n in self.joint_names)

    def home(self, g: DeltaGeometry) -> np.ndarray:
        """theta = 0.5 rad on every arm (arms 29 deg below horizontal)."""
        return np.full(3, 0.5)

    def fk(self, g: DeltaGeometry, q: np.ndarray) -> FKSolutions:
        """Both assembly modes (three-sphere intersection); solution 0 is the lower one."""
        f = K.forward(g.g, np.asarray(q, dtype=float))
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: DeltaGeometry, x: np.ndarray) -> IKSolutions:
        """The 8 working modes: mode k takes branch ``(k >> i) & 1`` on arm i (0 = elbow
        out, theta = psi + acos, see :func:`kinematics.delta.inverse`)."""
        q, real = K.inverse_modes(g.g, np.asarray(x, dtype=float))
        return IKSolutions(joints=q, real=real, within_limits=real & self.within_limits(g, q))

    def singularities(self, g: DeltaGeometry, **options: Any) -> list[SingularityCurve]:
        """Planar slices of the singularity loci.

        ``slice="joints"`` (default, fig. 4.10c): the parallel-singularity surface h^2 = 0
        with ``fixed`` (a joint name, default ``"theta3"``) at ``value`` (default its home
        value), the other two over [``lo``, ``hi``] (default [-pi, pi]).
        ``slice="pose"``: the plane of ``axes`` (default ``["x", "z"]``) with the third
        coordinate at ``value`` (default 0) over ``lo``/``hi`` (default [-0.8, -0.9] to
        [0.8, 0.1] times la + lb); returns parallel curves (det J_pose = 0) per working mode
        and the serial curves (det J_joints = 0, the workspace boundary).
        ``samples``: grid size, 16..600 (default 181).
        """
        allowed = {"slice", "fixed", "value", "axes", "lo", "hi", "samples"}
        unknown = sorted(set(options) - allowed)
        if unknown:
            raise FieldError(unknown[0], f"unknown option; expected one of {sorted(allowed)}")
        kind = options.get("slice", "joints")
        samples = options.get("samples", 181)
        if isinstance(samples, bool) or not isinstance(samples, int) or not 16 <= samples <= 600:
            raise FieldError("samples", "must be an integer in [16, 600]")
        if kind == "joints":
            fixed_name = options.get("fixed", "theta3")
            if fixed_name not in self.joint_names:
                raise FieldError("fixed", f"must be one of {list(self.joint_names)}")
            fixed = self.joint_names.index(fixed_name)
            value = _number(options.get("value", float(self.home(g)[fixed])), "value")
            lo = _number(options.get("lo", -np.pi), "lo")
            hi = _number(options.get("hi", np.pi), "hi")
            if hi <= lo:
                raise FieldError("hi", "must be greater than lo")
            curves = []
            for q in K.joint_slice(g.g, fixed, value, lo, hi, samples):
                f = K.forward(g.g, q)
                curves.append(
                    SingularityCurve(
                        "parallel", q, f.pose[:, 0].real, label=f"h^2 = 0, {fixed_name} = {value:.3f}"
                    )
                )
            return curves
        if kind != "pose":
            raise FieldError("slice", 'must be "joints" or "pose"')
        axes_v = options.get("axes", ["x", "z"])
        if (
            not isinstance(axes_v, list | tuple)
            or len(axes_v) != 2
            or any(a not in self.pose_names for a in axes_v)
            or axes_v[0] == axes_v[1]
        ):
            raise FieldError("axes", f"must be two different names of {list(self.pose_names)}")
        axes = (self.pose_names.index(axes_v[0]), self.pose_names.index(axes_v[1]))
        ext = g.la + g.lb
        lo2 = option_pair(options.get("lo", [-0.8 * ext, -0.9 * ext]), "lo")
        hi2 = option_pair(options.get("hi", [0.8 * ext, 0.1 * ext]), "hi")
        value = _number(options.get("value", 0.0), "value")
        parallel, serial = K.pose_slice(g.g, axes, value, lo2, hi2, samples)
        curves = []
        for mode, lines in enumerate(parallel):
            for x in lines:
                q = K.inverse_modes(g.g, x)[0][:, mode].real
                curves.append(
                    SingularityCurve("parallel", q, x, label=f"det J_pose = 0, working mode {mode}")
                )
        for x in serial:
            q = K.inverse_modes(g.g, x)[0][:, 0].real
            curves.append(SingularityCurve("serial", q, x, label="det J_joints = 0 (workspace boundary)"))
        return curves

    def scene(self, g: DeltaGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        q = np.real(np.asarray(q, dtype=complex))
        P = np.real(np.asarray(x, dtype=complex))
        E = K.elbows(g.g, q)
        w = 0.25 * g.r  # half-width of the forearm parallelograms
        rad = 0.03 * max(g.la, g.lb)
        # Triangles with corners between the arms (at 60, 180, 300 deg).
        t = np.linspace(0, 2 * np.pi, 3, endpoint=False) + np.pi / 3
        tri = np.stack([np.cos(t), np.sin(t), np.zeros(3)], axis=-1)
        prims: list[Primitive] = [
            Polygon("base", tuple(vec3(2.2 * g.R * p) for p in tri), role="base"),
            Polygon("platform", tuple(vec3(P + 2.2 * g.r * p) for p in tri), role="platform"),
        ]
        for i in range(3):
            H = g.R * K.U[i]
            Pi = P + g.r * K.U[i]
            prims.append(Segment(f"arm{i + 1}", vec3(H), vec3(E[i]), rad, "actuator"))
            for s, side in ((1, "a"), (-1, "b")):
                prims.append(
                    Segment(
                        f"forearm{i + 1}{side}",
                        vec3(E[i] + s * w * K.V[i]),
                        vec3(Pi + s * w * K.V[i]),
                        0.5 * rad,
                    )
                )
            prims.append(Sphere(f"hinge{i + 1}", vec3(H), 1.5 * rad))
            prims.append(Sphere(f"elbow{i + 1}", vec3(E[i]), 1.3 * rad))
            prims.append(Sphere(f"wrist{i + 1}", vec3(Pi), 1.1 * rad))
        prims.append(Sphere("tcp", vec3(P), 1.2 * rad, role="tool"))
        return prims

    def ee_frame(self, g: DeltaGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.real(np.asarray(x, dtype=complex)).copy(), np.array([1.0, 0.0, 0.0, 0.0])

    def pose_from_frame(self, g: DeltaGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        return np.asarray(position, dtype=float).copy()

    # -- data for the lab panels (no maths in the GUI) ---------------------------------

    def joint_slice(self, g: DeltaGeometry, fixed: int, value: float, samples: int = 121) -> list[np.ndarray]:
        """Polylines ``(k, 3)`` of the parallel-singularity slice with ``theta[fixed] =
        value`` over the joint limits (fig. 4.10c-d)."""
        return K.joint_slice(g.g, fixed, value, THETA_MIN, THETA_MAX, samples)

    def assemblable(self, g: DeltaGeometry, q: np.ndarray) -> np.ndarray:
        """bool ``(*batch,)``: the three spheres meet (real assembly modes exist)."""
        return K.forward(g.g, np.asarray(q, dtype=float)).h2 >= 0

    def workspace_slice(
        self,
        g: DeltaGeometry,
        pose: np.ndarray,
        axes: tuple[int, int],
        lo: tuple[float, float],
        hi: tuple[float, float],
        samples: int = 81,
    ) -> WorkspaceSlice:
        """Workspace slice (the Delta's orientation is constant): the two pose coordinates
        ``axes`` on a ``samples x samples`` grid, the third from ``pose (3,)``; ``inside``
        where some working mode is real and within the joint limits, ``modes`` how many of
        the 8."""
        if not 4 <= samples <= 600:
            raise FieldError("samples", "must be in [4, 600]")
        i, k = axes
        u = np.linspace(lo[0], hi[0], samples)
        v = np.linspace(lo[1], hi[1], samples)
        U, V = np.meshgrid(u, v, indexing="ij")
        X = np.empty((*U.shape, 3))
        X[..., i], X[..., k], X[..., 3 - i - k] = U, V, float(np.asarray(pose, dtype=float)[3 - i - k])
        ik = self.ik(g, X)
        modes = ik.within_limits.sum(axis=-1)
        return WorkspaceSlice(u, v, modes > 0, modes=modes)


def _number(value: Any, name: str) -> float:
    """A finite number of magnitude at most ``MAX_OPTION``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FieldError(name, "must be a number")
    return check_number(value, name, -MAX_OPTION, MAX_OPTION)
