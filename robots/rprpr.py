"""The analytic 2RPR-PR parallel mechanism (thesis fig. 3.1b, ch. 3), kind ``2rpr-pr``.

Maths in :mod:`kinematics.rprpr`; this module holds the geometry, presets, limits, JSON names
and the scene. Joints ``(l1, l2)``, pose ``(phi, y)``; drawn in the z = 0 plane with the
prismatic guide along +y.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from kinematics import FieldError, check_finite, check_positive, rotations
from kinematics import rprpr as K
from kinematics import taylor as T
from robots import _taylor
from robots._base import (
    Box,
    FKSolutions,
    IKSolutions,
    JointSpec,
    PoseSpec,
    Primitive,
    Robot,
    Segment,
    SingularityCurve,
    Sphere,
    int_option,
    vec3,
)
from robots._contracts import RealPlane, TaylorAnalysis
from robots._params import param


@dataclass(frozen=True)
class JointSpaceOverlays:
    """Fig. 3.4: the pi- and 0-hyperbolas (3.11), (3.18), joint polylines ``(n, 2)``, and
    the points lambda_pi, lambda_0 (l1, l2) (3.1.1.2-3)."""

    pi_hyperbola: np.ndarray
    zero_hyperbola: np.ndarray
    lambda_pi: tuple[float, float]
    lambda_0: tuple[float, float]


@dataclass(frozen=True)
class RPRPRGeometry:
    """Design of fig. 3.1b (lengths in arbitrary units; cm for the HyReCRo module).

    a1, a2: x of the base joints A1 = (a1, 0), A2 = (a2, 0); a1 != a2 (thesis 3.1.1).
    b1, b2: distances from the platform centre to B1 and B2; b1, b2 > 0 (thesis 3.1.1).
    l_min, l_max: actuator length limits (rho0 and rho0 + drho for HyReCRo, thesis 3.3).
    """

    a1: float = param(0.3, "u", "x of the base joint A1 = (a1, 0)")
    a2: float = param(-0.7, "u", "x of the base joint A2 = (a2, 0); must differ from a1")
    b1: float = param(0.6, "u", "distance from the platform centre P to its joint B1")
    b2: float = param(0.5, "u", "distance from the platform centre P to its joint B2")
    l_min: float = param(0.05, "u", "shortest actuator length l_i (lower joint limit)")
    l_max: float = param(2.0, "u", "longest actuator length l_i (upper joint limit)")

    def __post_init__(self) -> None:
        a1 = check_finite(self.a1, "geometry.a1")
        a2 = check_finite(self.a2, "geometry.a2")
        check_positive(self.b1, "geometry.b1")
        check_positive(self.b2, "geometry.b2")
        lo = check_positive(self.l_min, "geometry.l_min", allow_zero=True)
        hi = check_positive(self.l_max, "geometry.l_max")
        if a1 == a2:
            raise FieldError("geometry.a2", "must differ from a1 (the polynomial (3.3) degenerates)")
        if hi <= lo:
            raise FieldError("geometry.l_max", "must be greater than l_min")

    @property
    def g(self) -> tuple[float, float, float, float]:
        """The tuple ``(a1, a2, b1, b2)`` taken by :mod:`kinematics.rprpr`."""
        return float(self.a1), float(self.a2), float(self.b1), float(self.b2)


class RPRPR(Robot[RPRPRGeometry], TaylorAnalysis[RPRPRGeometry]):
    kind = "2rpr-pr"
    name = "Analytic 2RPR-PR (HyReCRo leg module)"
    Geometry = RPRPRGeometry
    presets = {
        "thesis-3.1.2": RPRPRGeometry(),
        # Symmetric module of HyReCRo's prototype: a1 = b, a2 = -b, b1 = b2 = p (thesis 3.3).
        "hyrecro-module": RPRPRGeometry(a1=2.5, a2=-2.5, b1=3.15, b2=3.15, l_min=10.0, l_max=15.0),
    }
    joint_names = ("l1", "l2")
    pose_specs = (
        PoseSpec("phi", True, "rad"),
        PoseSpec("y", False, "u"),
    )
    complex_coordinate = "phi"
    planar = True

    ee_dofs = ((False, True, False), True)

    def ee_frame(self, g: RPRPRGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The platform frame: origin (0, y, 0), turned by phi about +z."""
        return np.array([0.0, float(x[1]), 0.0]), rotations.wxyz_from_yaw(float(x[0]))

    def pose_from_frame(self, g: RPRPRGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        return np.array([rotations.yaw_from_wxyz(wxyz), float(position[1])])

    def joint_specs(self, g: RPRPRGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, g.l_min, g.l_max, "u") for n in self.joint_names)

    def home(self, g: RPRPRGeometry) -> np.ndarray:
        """Start of the circular trajectory (3.28) for the thesis design, else a mid pose."""
        if g == self.presets["thesis-3.1.2"]:
            return K.transition_trajectory(np.array(0.0))
        q = K.inverse(g.g, np.array([0.2, 0.5 * (g.l_min + g.l_max)]))
        lo, hi = self.joint_limits(g)
        return np.clip(q, lo, hi)

    def fk(self, g: RPRPRGeometry, q: np.ndarray) -> FKSolutions:
        """All six solutions of the cubic (3.3)-(3.7), special cases 3.1.1.2-3 included."""
        f = K.forward(g.g, q)
        return FKSolutions(pose=np.stack([f.phi, f.y], axis=-1), real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: RPRPRGeometry, x: np.ndarray) -> IKSolutions:
        """The single working mode of eqs. (3.1)-(3.2)."""
        q = K.inverse(g.g, x)[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
        )

    def singularities(self, g: RPRPRGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel singularities (3.23), mapped to the joint space with (3.1)-(3.2).

        Serial singularities (det J_joints = 4 l1 l2 = 0) need a zero length, outside any
        joint limit, so none are returned. Option ``samples`` (int, 16..20000, default 721):
        phi samples over [-pi, pi].
        """
        samples = int_option(options, {"samples"}, "samples", 721, 16, 20000)
        curves = []
        for branch in K.singularity_branches(g.g, samples):
            curves.append(
                SingularityCurve("parallel", K.inverse(g.g, branch), branch, label="det J_pose = 0")
            )
        return curves

    def scene(self, g: RPRPRGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        a1, a2, b1, b2 = g.g
        phi, y = float(np.real(x[0])), float(np.real(x[1]))
        s = K.scale_of(g.g)
        r = 0.04 * s
        A1, A2 = np.array([a1, 0.0]), np.array([a2, 0.0])
        B1 = np.array([b1 * np.cos(phi), y + b1 * np.sin(phi)])
        B2 = np.array([-b2 * np.cos(phi), y - b2 * np.sin(phi)])
        top = max(y, 0.0) + s
        return [
            Segment("base", vec3(A2), vec3(A1), r, "base"),
            Segment("guide", (0.0, -0.2 * s, 0.0), (0.0, top, 0.0), 0.5 * r, "base"),
            Segment("leg1", vec3(A1), vec3(B1), r, "actuator"),
            Segment("leg2", vec3(A2), vec3(B2), r, "actuator"),
            Segment("platform", vec3(B2), vec3(B1), 1.4 * r, "platform"),
            Box("slider", (0.0, y, 0.0), (2.5 * r, 4 * r, 2.5 * r), role="platform"),
            Sphere("A1", vec3(A1), 1.6 * r),
            Sphere("A2", vec3(A2), 1.6 * r),
            Sphere("B1", vec3(B1), 1.6 * r),
            Sphere("B2", vec3(B2), 1.6 * r),
        ]

    # -- extras used by the 2RPR-PR lab panels (data only) ------------------------------

    def joint_space_overlays(self, g: RPRPRGeometry, n: int = 200) -> JointSpaceOverlays:
        """pi- and 0-hyperbolas (3.11), (3.18) over the joint range and the points
        lambda_pi, lambda_0 (3.1.1.2-3), for fig. 3.4."""
        l2 = np.linspace(0.0, g.l_max, n)
        return JointSpaceOverlays(
            np.stack([K.hyperbola_pi(g.g, l2), l2], axis=-1),
            np.stack([K.hyperbola_0(g.g, l2), l2], axis=-1),
            K.lambda_pi(g.g),
            K.lambda_0(g.g),
        )

    def real_solution_count(self, g: RPRPRGeometry, q: np.ndarray) -> np.ndarray:
        """Number of distinct real assembly modes for joints ``(*batch, 2)`` (0- and
        4-solution regions of fig. 3.4)."""
        f = K.forward(g.g, q)
        return np.sum(f.real / np.maximum(f.multiplicity, 1), axis=-1).round().astype(int)

    def real_plane(self, g: RPRPRGeometry, q: np.ndarray) -> RealPlane:
        """Curves (4.1) and (4.2) in (phi, y) for joints ``q (2,)`` (thesis 4.4.3.2)."""
        c1, c2 = K.constraint_curves(g.g, q)
        return RealPlane(list(c1), list(c2))

    def transition_path(self, name: str, steps: int = 240) -> np.ndarray:
        """Joints ``(steps, 2)`` of the nonsingular transition ``name``: the circular
        trajectory (3.28) around lambda_pi (``name='circle-3.28'``)."""
        if name != "circle-3.28":
            raise FieldError("path", "must be 'circle-3.28'")
        return K.transition_trajectory(np.linspace(0.0, 2 * np.pi, steps))

    # -- second-order Taylor stability of isolated singularities (3.6.1) ------------------

    def taylor_model(self) -> T.Model:
        """The general 2RPR-PR of fig. 3.1a (slider angle alpha, platform angle beta) as the
        2-DOF model of 3.6.1: outputs (phi, y), inputs (l1, l2)."""
        return T.Model(("phi", "y"), K.TAYLOR_G_NAMES, ("l1", "l2"), K.taylor_jacobian, K.taylor_inverse)

    def taylor_defaults(self, g: RPRPRGeometry) -> dict[str, float]:
        """g0 of the design: (a1, a2, b1, b2) and the analytic alpha = pi/2, beta = pi."""
        return {"a1": g.a1, "a2": g.a2, "b1": g.b1, "b2": g.b2, "alpha": np.pi / 2, "beta": np.pi}

    #: isolated singularities to analyse (bodies of the taylor-stability verb)
    taylor_examples: ClassVar[dict[str, dict[str, Any]]] = {
        "λπ (φ = π, y = 0), slider and platform angles": {
            "point": {"phi": np.pi, "y": 0.0},
            "perturb": ["alpha", "beta"],
            "span": [0.02, 0.02],
        },
    }

    def taylor_stability(self, g: RPRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Taylor analysis of an isolated singularity, e.g. lambda_pi = (phi, y) = (pi, 0)
        (robots._taylor documents the body)."""
        return _taylor.run(self.taylor_model(), self.taylor_defaults(g), body)

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"taylor-stability": self.taylor_stability}
