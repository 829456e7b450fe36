"""The planar four-bar mechanism of PaRoLa (thesis 4.3.1, fig. 4.3a), kind ``4bar``.

Maths in :mod:`kinematics.fourbar`; this module holds the geometry, presets, limits, JSON
names, the scene and the data of the four-bar panel (the complete configuration space as a
3D curve, the Grashof classification). One joint ``theta_in``: the input angle, which of
theta1, theta2, theta3 it is is the design's ``input`` (1, 2 or 3); pose (theta1, theta2,
theta3), the complete configuration. Drawn in the z = 0 plane.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_positive, rotations
from kinematics import fourbar as K
from robots._base import (
    FKSolutions,
    IKSolutions,
    JointSpec,
    PoseSpec,
    Primitive,
    Robot,
    Segment,
    SingularityCurve,
    Sphere,
    vec3,
)
from robots._params import param
from robots._planar import check_options, int_value, polylines

LINK_NAMES = ("ground", "crank", "coupler", "rocker")


@dataclass(frozen=True)
class FourBarGeometry:
    """Design of fig. 4.3a (arbitrary length units): O1 = (0, 0), O2 = (l0, 0).

    l0: ground O1-O2; l1: crank O1-A (angle theta1); l2: coupler A-B (theta2); l3: rocker
    O2-B (theta3); all > 0. ``input``: which angle is driven (1, 2 or 3).
    """

    l0: float = param(2.0, "u", "ground link O1-O2, O2 = (l0, 0)")
    l1: float = param(1.4, "u", "crank O1-A, at angle theta1")
    l2: float = param(1.1, "u", "coupler A-B, at angle theta2")
    l3: float = param(1.3, "u", "rocker O2-B, at angle theta3")
    input: int = param(1, "", "driven angle: 1 (theta1), 2 (theta2) or 3 (theta3)")

    def __post_init__(self) -> None:
        for name in ("l0", "l1", "l2", "l3"):
            check_positive(getattr(self, name), f"geometry.{name}")
        k = self.input
        if isinstance(k, bool) or not isinstance(k, int | float) or k not in (1, 2, 3):
            raise FieldError("geometry.input", "must be 1, 2 or 3 (theta1, theta2 or theta3)")
        object.__setattr__(self, "input", int(k))

    @property
    def g(self) -> K.Geometry:
        return float(self.l0), float(self.l1), float(self.l2), float(self.l3)

    @property
    def k(self) -> int:
        """Index 0..2 of the input angle."""
        return self.input - 1


class FourBar(Robot[FourBarGeometry]):
    kind = "4bar"
    name = "Four-bar mechanism"
    Geometry = FourBarGeometry
    presets = {
        # s + l > p + q: every angle rocks between two dead points; one branch.
        "triple-rocker": FourBarGeometry(),
        # crank l1 shortest, s + l < p + q: the crank turns fully; two branches.
        "crank-rocker": FourBarGeometry(l0=2.0, l1=0.6, l2=1.8, l3=1.4),
        # ground shortest: crank and rocker both turn fully.
        "double-crank": FourBarGeometry(l0=0.6, l1=1.4, l2=1.6, l3=1.5),
        # coupler shortest: it turns fully relative to ground and links; input theta2.
        "double-rocker": FourBarGeometry(l0=1.6, l1=1.5, l2=0.5, l3=1.4, input=2),
        # s + l = p + q (parallelogram-like): the branches cross at change points.
        "change-point": FourBarGeometry(l0=2.0, l1=1.0, l2=2.0, l3=1.0),
    }
    joint_names = ("theta_in",)
    pose_specs = (
        PoseSpec("theta1", True, "rad"),
        PoseSpec("theta2", True, "rad"),
        PoseSpec("theta3", True, "rad"),
    )
    #: the rocker angle in the complex plane (with input theta3 both solutions share it: the
    #: plane then shows one real point, the two modes differ in theta1 and theta2)
    complex_coordinate = "theta3"
    planar = True
    #: the drag handle turns the output link about its fixed pivot (no translation)
    ee_dofs = ((False, False, False), True)

    @staticmethod
    def output_index(g: FourBarGeometry) -> int:
        """Index of the output angle the drag handle turns: the rocker theta3, or the crank
        theta1 when theta3 is the input."""
        return 0 if g.k == 2 else 2

    def ee_frame(self, g: FourBarGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The output link's frame: at its fixed pivot (O1 for the crank, O2 for the
        rocker), turned by its angle about +z."""
        xr = np.real(np.asarray(x, dtype=complex)).astype(float)
        j = self.output_index(g)
        pivot = np.array([0.0 if j == 0 else g.l0, 0.0, 0.0])
        return pivot, rotations.wxyz_from_yaw(float(xr[j]))

    def pose_from_frame(self, g: FourBarGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        """The first configuration (a real one when the angle is reachable) with the
        output angle of the handle's yaw."""
        return self._poses_at_output(g, rotations.yaw_from_wxyz(wxyz))[0]

    def drag_pose(
        self, g: FourBarGeometry, position: np.ndarray, wxyz: np.ndarray, current: np.ndarray
    ) -> np.ndarray:
        """Of the two configurations with the handle's output angle, the one nearest
        ``current`` (the assembly mode the student is dragging)."""
        poses = self._poses_at_output(g, rotations.yaw_from_wxyz(wxyz))
        d = np.abs(np.angle(np.exp(1j * (poses - np.asarray(current, dtype=float))))).max(axis=-1)
        return poses[int(np.argmin(d))]

    def _poses_at_output(self, g: FourBarGeometry, theta: float) -> np.ndarray:
        """The two real configurations ``(2, 3)`` with output angle ``theta``, clamped into
        the output's assembly intervals (a handle turned past a dead point stops there)."""
        j = self.output_index(g)
        intervals = K.input_intervals(g.g, j)
        if not intervals:
            raise FieldError("pose", "the design cannot be assembled")
        t = float(theta)
        best = None
        for t0, t1 in intervals:
            for shift in (-2 * np.pi, 0.0, 2 * np.pi):
                c = float(np.clip(t + shift, t0, t1))
                d = abs(c - (t + shift))
                if best is None or d < best[0]:
                    best = (d, c)
        assert best is not None
        f = K.forward(g.g, j, np.array([best[1]]))
        return np.real(f.theta[0])

    def joint_specs(self, g: FourBarGeometry) -> tuple[JointSpec, ...]:
        return (JointSpec("theta_in", -np.pi, np.pi, "rad"),)

    def unbounded_joints(self, g: FourBarGeometry) -> np.ndarray:
        """The input turns freely (the limit is one turn)."""
        return np.ones(1, dtype=bool)

    def home(self, g: FourBarGeometry) -> np.ndarray:
        """The middle of the first interval where the design closes (else 0)."""
        iv = K.input_intervals(g.g, g.k)
        if not iv:
            return np.array([0.0])
        t0, t1 = iv[0]
        mid = 0.5 if (t0, t1) == (-np.pi, np.pi) else 0.5 * (t0 + t1)
        return np.array([float(np.angle(np.exp(1j * mid)))])

    def fk(self, g: FourBarGeometry, q: np.ndarray) -> FKSolutions:
        """Both solutions of the position problem for the design's input (complex ones
        included); FieldError where w = 0 (the unknown links turn about one point)."""
        q = np.asarray(q, dtype=float)
        f = K.forward(g.g, g.k, q[..., 0])
        if np.any(f.degenerate):
            raise FieldError("joints", "the unknown links meet at one centre: no isolated solution")
        return FKSolutions(pose=f.theta, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: FourBarGeometry, x: np.ndarray) -> IKSolutions:
        """One working mode: the input angle read off the configuration (1 DOF: the
        other two angles follow from it, FK chooses between the two assembly modes)."""
        x = np.asarray(x, dtype=float)
        q = x[..., None, g.k : g.k + 1].astype(complex)
        return self.ik_solutions(g, q)

    def singularities(self, g: FourBarGeometry, **options: Any) -> list[SingularityCurve]:
        """The dead points of the chosen input (single configurations, where both FK
        solutions coincide and the two unknown links are aligned). No options."""
        check_options(options, set())
        out = []
        a, b = K.others(g.k)
        for t in K.dead_points(g.g, g.k):
            f = K.forward(g.g, g.k, np.array([t]))
            pose = np.real(f.theta[0, :1])
            label = f"dead point: {LINK_NAMES[a + 1]} and {LINK_NAMES[b + 1]} aligned"
            out.append(SingularityCurve("parallel", np.array([[t]]), pose, label=label))
        return out

    def scene(self, g: FourBarGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        pts = K.joints_xy(g.g, np.real(np.asarray(x, dtype=complex)).astype(float))
        o1, a, b, o2 = pts
        r = 0.025 * K.scale_of(g.g)
        roles = ["link", "link", "link"]
        roles[g.k] = "actuator"
        return [
            Segment("ground", vec3(o1), vec3(o2), r, "base"),
            Segment("crank", vec3(o1), vec3(a), r, roles[0]),  # type: ignore[arg-type]
            Segment("coupler", vec3(a), vec3(b), r, roles[1]),  # type: ignore[arg-type]
            Segment("rocker", vec3(o2), vec3(b), r, roles[2]),  # type: ignore[arg-type]
            Sphere("O1", vec3(o1), 1.6 * r, "base"),
            Sphere("O2", vec3(o2), 1.6 * r, "base"),
            Sphere("A", vec3(a), 1.4 * r),
            Sphere("B", vec3(b), 1.4 * r),
        ]

    # -- data of the four-bar panel ------------------------------------------------------

    def configuration_space(self, g: FourBarGeometry, n: int = 361) -> list[np.ndarray]:
        """Every branch of the complete configuration space as a closed polyline ``(m, 3)``
        in (theta1, theta2, theta3), angles continuous along it (thesis 4.3.1)."""
        return K.configuration_branches(g.g, n)

    def grashof(self, g: FourBarGeometry) -> K.Grashof:
        return K.grashof(g.g)

    def input_rotates(self, g: FourBarGeometry) -> bool:
        """True when the input angle can turn a full revolution."""
        return K.input_intervals(g.g, g.k) == [(-np.pi, np.pi)]

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"configuration-space": self._verb_configuration_space}

    def _verb_configuration_space(self, g: FourBarGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"samples"})
        branches = self.configuration_space(g, int_value(body, "samples", 361, 16, 4001))
        gr = self.grashof(g)
        return {
            "branches": polylines(branches),
            "grashof": {
                "kind": gr.kind,
                "type": gr.type,
                "shortest": LINK_NAMES[gr.shortest],
                "margin": gr.margin,
            },
            "input_rotates": self.input_rotates(g),
            "dead_points": [float(t) for t in K.dead_points(g.g, g.k)],
        }
