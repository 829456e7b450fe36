"""The planar 3RPR robot, general and analytic (thesis 3.4, figs. 3.14-3.19, 4.10-4.11),
kind ``3rpr``.

Maths in :mod:`kinematics.threerpr`. One kind covers both variants: the FK uses the analytic
cubic (3.36)-(3.41) exactly when the design is flat (``d3 == 0`` and ``beta`` = 0 or pi,
fig. 3.14b) and the general sextic otherwise, so editing ``d3`` or ``beta`` in the lab
deforms the singularity locus continuously from the analytic robot to a general one (thesis
3.5: the quadruple point becomes a deltoid). The analytic overlays (pi- and 0-hyperboloids,
gamma-curves) exist only for flat designs (FieldError naming ``geometry.d3`` otherwise).
Joints ``(rho1, rho2, rho3)``, pose ``(x, y, phi)`` of joint B.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from kinematics import FieldError, check_finite, check_positive
from kinematics import taylor as T
from kinematics import threerpr as K
from robots import _taylor
from robots._base import (
    FKSolutions,
    IKSolutions,
    JointSpec,
    Polygon,
    PoseSpec,
    Primitive,
    Segment,
    SingularityCurve,
    Sphere,
    vec3,
)
from robots._contracts import (
    CuspFinder,
    PlanarWorkspace,
    PlanarWorkspaceMap,
    SliceSingularities,
    TaylorAnalysis,
)
from robots._params import param
from robots._planar import PlatformFrameXYPhi, check_options, choice, float_value, int_value, polylines
from robots._planning import PlanningRobot, UnorderedLatticeFK

GAMMA_NAMES = ("0-", "0+", "pi+", "pi-")


@dataclass(frozen=True)
class AnalyticOverlays:
    """Fig. 3.17a (flat designs): the gamma-curves (3.44), (3.47) by name, joint polylines
    ``(k, 3)``; the points ``(m, 3)`` where each crosses the slice plane; and the pi- and
    0-hyperboloids (3.42), (3.45) cut by it, joint polylines ``(k, 3)``."""

    gamma: Mapping[str, np.ndarray]
    gamma_points: Mapping[str, np.ndarray]
    pi_hyperboloid: list[np.ndarray]
    zero_hyperboloid: list[np.ndarray]


@dataclass(frozen=True)
class ThreeRPRGeometry:
    """Design of fig. 3.14 (arbitrary length units, angles in rad).

    c2: base joint C = (c2, 0); c3, d3: base joint F = (c3, d3); l2 = |BD|; l3 = |BE|;
    beta: angle DBE. d3 = 0 with beta = 0 (or pi) is the analytic robot of fig. 3.14b, which
    needs c3 l2 != c2 l3 cos(beta) (platform not similar to the base, thesis 3.4).
    """

    c2: float = param(1.1, "u", "x of the base joint C = (c2, 0)")
    c3: float = param(0.3, "u", "x of the base joint F = (c3, d3)")
    d3: float = param(0.0, "u", "y of the base joint F = (c3, d3); 0 with beta = 0 or pi: analytic robot")
    l2: float = param(0.7, "u", "platform side |BD|")
    l3: float = param(0.4, "u", "platform side |BE|")
    beta: float = param(0.0, "rad", "platform angle DBE")

    def __post_init__(self) -> None:
        c2 = check_finite(self.c2, "geometry.c2")
        c3 = check_finite(self.c3, "geometry.c3")
        d3 = check_finite(self.d3, "geometry.d3")
        l2 = check_positive(self.l2, "geometry.l2")
        l3 = check_positive(self.l3, "geometry.l3")
        beta = check_finite(self.beta, "geometry.beta")
        if abs(beta) > 2 * np.pi:
            raise FieldError("geometry.beta", "must be in [-2 pi, 2 pi]")
        if c2 == 0.0:
            raise FieldError("geometry.c2", "must not be 0 (C would coincide with A)")
        if c3 == 0.0 and d3 == 0.0:
            raise FieldError("geometry.c3", "F = (c3, d3) must differ from A = (0, 0)")
        if c3 == c2 and d3 == 0.0:
            raise FieldError("geometry.c3", "F = (c3, d3) must differ from C = (c2, 0)")
        e = np.array([l3 * np.cos(beta), l3 * np.sin(beta)])
        if np.hypot(e[0] - l2, e[1]) <= 1e-12 * max(l2, l3):
            raise FieldError("geometry.l3", "E must differ from D (l2 = l3 with beta = 0)")
        if K.is_analytic(self.g):
            L3 = l3 * float(np.sign(np.cos(beta)))
            if abs(c3 * l2 - c2 * L3) <= 1e-12 * max(abs(c2), abs(c3), l2, l3) ** 2:
                raise FieldError(
                    "geometry.l3",
                    "c3 l2 = c2 l3: flat platform similar to the base (architecture singularity)",
                )

    @property
    def g(self) -> K.Geometry:
        return (
            float(self.c2),
            float(self.c3),
            float(self.d3),
            float(self.l2),
            float(self.l3),
            float(self.beta),
        )


class ThreeRPR(
    PlatformFrameXYPhi,
    UnorderedLatticeFK,
    PlanningRobot[ThreeRPRGeometry],
    SliceSingularities[ThreeRPRGeometry],
    CuspFinder[ThreeRPRGeometry],
    PlanarWorkspace[ThreeRPRGeometry],
    TaylorAnalysis[ThreeRPRGeometry],
):
    kind = "3rpr"
    name = "3RPR planar robot (general and analytic)"
    Geometry = ThreeRPRGeometry
    presets = {
        # Thesis 3.4.2: analytic robot, quadruple solutions on the gamma-curves.
        "thesis-3.4.2": ThreeRPRGeometry(),
        # The same with F lifted off the base line (thesis 3.5.2): no longer analytic, the
        # isolated quadruple point becomes a small deltoid.
        "almost-analytic": ThreeRPRGeometry(d3=0.02),
        # A general design with triangular platforms (fig. 3.14a).
        "general": ThreeRPRGeometry(c2=1.0, c3=0.4, d3=0.8, l2=0.7, l3=0.6, beta=0.9),
    }
    joint_names = ("rho1", "rho2", "rho3")
    pose_specs = (
        PoseSpec("x", False, "u"),
        PoseSpec("y", False, "u"),
        PoseSpec("phi", True, "rad"),
    )
    complex_coordinate = "phi"
    planar = True

    #: the sextic costs ~40 us per cell: 160^2 cells per slice
    planning_grid = 160
    planning_grid_3d = 28

    def parallel_det(self, g: ThreeRPRGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """det J_pose (rows (u_j, cross(R q_j, u_j)), lengths L, L, L^2) divided by the
        design scale to the 4th: dimensionless, zero at parallel singularities."""
        return K.det_parallel(g.g, x) / K.scale_of(g.g) ** 4

    def joint_specs(self, g: ThreeRPRGeometry) -> tuple[JointSpec, ...]:
        s = K.scale_of(g.g)
        return tuple(JointSpec(n, 0.02 * s, 3.0 * s, "u") for n in self.joint_names)

    def home(self, g: ThreeRPRGeometry) -> np.ndarray:
        """Start of the constant-rho2 circle (3.49) for the thesis design (four real
        solutions), else the IK of a centred pose."""
        if g == self.presets["thesis-3.4.2"]:
            return K.trajectory_rho2(np.array(0.0))
        s = K.scale_of(g.g)
        return K.inverse(g.g, np.array([0.5 * g.c2, 0.6 * s, 0.3]))

    def is_analytic(self, g: ThreeRPRGeometry) -> bool:
        """True when the FK runs through the cubic (3.36) (flat design)."""
        return K.is_analytic(g.g)

    def fk(self, g: ThreeRPRGeometry, q: np.ndarray, ordered: bool = True) -> FKSolutions:
        """All six solutions: cubic (3.36)-(3.41) for flat designs, sextic otherwise.
        Lengths must be >= 0 and at most 100 times the design scale (beyond that the
        elimination loses all digits); FieldError naming the joint otherwise. ``ordered=False``
        (the planning lattice): the sextic's roots from the compiled Aberth-Ehrlich
        continuation, the same solutions in another order per cell."""
        bound = 100.0 * K.scale_of(g.g)
        for j, name in enumerate(self.joint_names):
            col = np.asarray(q)[..., j]
            if not np.all((col >= 0) & (col <= bound)):  # NaN too (it failed in the eigensolver)
                raise FieldError(f"joints.{name}", f"must be in [0, {bound:g}]")
        f = K.forward(g.g, q, ordered)
        if np.any(f.degenerate):
            raise FieldError("joints", "the FK polynomial vanishes: self-motion, no isolated solutions")
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: ThreeRPRGeometry, x: np.ndarray) -> IKSolutions:
        """The single working mode (positive leg lengths)."""
        q = K.inverse(g.g, x)[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
        )

    # -- singularities -------------------------------------------------------------------

    def slice_options(self, g: ThreeRPRGeometry, options: Mapping[str, Any]) -> tuple[int, float, int]:
        """Parse ``fixed`` (joint name, default rho2), ``value`` (default: home) and
        ``samples`` (48..361, default 151)."""
        check_options(options, {"fixed", "value", "samples"})
        fixed = self.joint_names.index(choice(options, "fixed", "rho2", self.joint_names))
        spec = self.joint_specs(g)[fixed]
        value = float_value(options, "value", float(self.home(g)[fixed]), spec.min, spec.max)
        return fixed, float(value), int_value(options, "samples", 151, 48, 361)

    def singularities(self, g: ThreeRPRGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel singularities in the slice rho_fixed = value of the joint space
        (fig. 4.10c, fig. 3.17a); options ``fixed``, ``value``, ``samples``. Serial
        singularities need rho = 0, outside the limits, so none are returned."""
        fixed, value, n = self.slice_options(g, options)
        return [
            SingularityCurve("parallel", q, p, label=f"det J_pose = 0, {self.joint_names[fixed]} fixed")
            for q, p in K.slice_curves(g.g, fixed, value, n)
        ]

    def scene(self, g: ThreeRPRGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        pose = np.real(np.asarray(x, dtype=complex)).astype(float)
        base = K.base_points(g.g)
        pts = pose[:2] + K.rotate(K.platform_points(g.g), pose[2])
        r = 0.02 * K.scale_of(g.g)
        names = ("A", "C", "F"), ("B", "D", "E")
        prims: list[Primitive] = [
            Polygon("base", tuple(vec3(p) for p in base), "base"),
            Polygon("platform", tuple(vec3(p) for p in pts), "platform"),
        ]
        for j in range(3):
            prims.append(Segment(f"leg{j + 1}", vec3(base[j]), vec3(pts[j]), r, "actuator"))
            prims.append(Sphere(names[0][j], vec3(base[j]), 1.6 * r, "base"))
            prims.append(Sphere(names[1][j], vec3(pts[j]), 1.4 * r))
        prims.append(Segment("platform_edge", vec3(pts[1]), vec3(pts[2]), 0.8 * r, "platform"))
        prims.append(Segment("platform_edge2", vec3(pts[0]), vec3(pts[1]), 0.8 * r, "platform"))
        return prims

    # -- data of the 3RPR lab panels -----------------------------------------------------

    def slice(self, g: ThreeRPRGeometry, fixed: int, value: float, n: int = 151) -> list[np.ndarray]:
        """Joint polylines ``(k, 3)`` of the singularity slice rho_fixed = value."""
        return [q for q, _ in K.slice_curves(g.g, fixed, value, n)]

    def singularity_surface(self, g: ThreeRPRGeometry, span: float, levels: int = 14) -> list[np.ndarray]:
        """Joint polylines ``(k, 3)`` of the singularity surface sliced at ``levels``
        values of rho2 in (0, span] (fig. 3.15a)."""
        values = np.linspace(span / levels, span, levels)
        return K.surface_slices(g.g, 1, values, 81)

    def cusps(
        self,
        g: ThreeRPRGeometry,
        fixed: int,
        value: float,
        n: int = 151,
        keep: Callable[[np.ndarray], bool] | None = None,
    ) -> np.ndarray:
        """Cusps ``(m, 3)`` (joints; triple FK solutions) of the slice rho_fixed = value;
        ``keep(joints)`` picks the candidates worth refining (a planner asks only for the
        ones its path may wind around)."""
        return K.cusps(g.g, fixed, value, K.slice_curves(g.g, fixed, value, n), keep)[0]

    def analytic_overlays(self, g: ThreeRPRGeometry, fixed: int, value: float) -> AnalyticOverlays:
        """Flat designs only: the gamma-curves (3.44), (3.47) as joint polylines ``(k, 3)``
        with the points where they cross the slice plane, and the pi- and 0-hyperboloids
        (3.42), (3.45) cut by the slice plane (fig. 3.17a)."""
        if not K.is_analytic(g.g):
            raise FieldError("geometry.d3", "the analytic overlays need d3 = 0 and beta = 0 or pi")
        span = self.joint_specs(g)[0].max
        omega = np.linspace(1e-3 * span, span, 400)
        gammas, points = {}, {}
        for name in GAMMA_NAMES:
            c = K.gamma_curve(g.g, name, omega)
            gammas[name] = c
            d = c[:, fixed] - value
            i = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
            t = d[i] / (d[i] - d[i + 1])
            points[name] = c[i] + t[:, None] * (c[i + 1] - c[i])
        return AnalyticOverlays(
            gammas,
            points,
            K.hyperboloid_slice(g.g, "pi", fixed, value, span),
            K.hyperboloid_slice(g.g, "0", fixed, value, span),
        )

    def transition_path(self, name: str, steps: int = 240) -> np.ndarray:
        """Joints ``(steps, 3)`` of trajectory t0 (3.48) (``name='t0'``) or of the circle of
        constant rho2 (3.49) (``name='rho2-circle'``), closed (last = first)."""
        theta = np.linspace(0.0, 2 * np.pi, steps)
        if name == "t0":
            return K.trajectory_t0(theta)
        if name == "rho2-circle":
            return K.trajectory_rho2(theta)
        raise FieldError("path", "must be 't0' or 'rho2-circle'")

    def planar_workspace(self, g: ThreeRPRGeometry, phi: float | None, n: int = 121) -> PlanarWorkspaceMap:
        """Constant-orientation (``phi``) or reachable (``phi=None``) workspace of B for the
        joint limits (figs. 4.10a-b), its border and, at constant orientation, the
        parallel-singularity conic."""
        lo, hi = self.joint_limits(g)
        x, y, mask = K.workspace_grid(g.g, float(lo[0]), float(hi[0]), phi, n)
        sing = (
            K.constant_orientation_singularities(g.g, phi, (x[0], x[-1], y[0], y[-1]), n)
            if phi is not None
            else []
        )
        return PlanarWorkspaceMap(x, y, mask, K.workspace_boundary(mask, x, y), sing)

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {
            "planar-workspace": self._verb_planar_workspace,
            "analytic": self._verb_analytic,
            "transition": self._verb_transition,
            "cusps": self._verb_cusps,
            "taylor-stability": self.taylor_stability,
        }

    # -- second-order Taylor stability of isolated singularities (3.6.1-3.6.3) ------------

    def taylor_model(self) -> T.Model:
        """The 2-DOF 3RPR of 3.6.2 (rho3 kept constant): outputs (theta3, phi) with E at
        polar angle theta3 about F and phi the direction of BE, inputs (rho1, rho2),
        constraints (3.66)-(3.67), parameters g = (c2, c3, d3, l1, l3, beta, rho3) with
        l1 = |ED| and ED at phi + pi - beta (3.65)."""
        return T.Model(
            ("theta3", "phi"), K.TAYLOR_G_NAMES, ("rho1", "rho2"), K.taylor_jacobian, K.taylor_inverse
        )

    def taylor_defaults(self, g: ThreeRPRGeometry) -> dict[str, float]:
        """g0 of the design in the 3.6.2 parametrisation, rho3 at its home value."""
        v = K.taylor_parameters(g.g, float(self.home(g)[2]))
        return dict(zip(K.TAYLOR_G_NAMES, v.tolist(), strict=True))

    #: the isolated singularities of 3.6.2 (lips) and 3.6.3 (f4), bodies of the verb
    taylor_examples: ClassVar[dict[str, dict[str, Any]]] = {
        "lips (3.6.2), ρ3 and c2": {
            "parameters": {
                "c2": 1.4,
                "c3": 2.0,
                "d3": -1.5,
                "l1": 1.06,
                "l3": 1.1,
                "beta": 5.65,
                "rho3": 2.800304375,
            },
            "point": {"theta3": 1.953791747, "phi": 1.571336043},
            "perturb": ["rho3", "c2"],
            "span": [1e-3, 1e-3],
        },
        "isolated quadruple f4 (3.6.3), d3 and β": {
            "parameters": {"c2": 1.5, "c3": 0.5, "d3": 0.0, "l1": 0.5, "l3": 0.5, "beta": np.pi, "rho3": 1.0},
            "point": {"theta3": np.pi, "phi": 0.0},
            "perturb": ["d3", "beta"],
            "span": [0.01, 0.01],
        },
    }

    def taylor_stability(self, g: ThreeRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Taylor analysis of an isolated singularity (robots._taylor documents the body)."""
        return _taylor.run(self.taylor_model(), self.taylor_defaults(g), body)

    def _verb_cusps(self, g: ThreeRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        fixed, value, n = self.slice_options(g, body)
        return {"cusps": [self.joints_dict(c) for c in self.cusps(g, fixed, value, n)]}

    def _verb_planar_workspace(self, g: ThreeRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"phi", "samples"})
        phi = float_value(body, "phi", None, -2 * np.pi, 2 * np.pi)
        w = self.planar_workspace(g, phi, int_value(body, "samples", 121, 32, 301))
        return {
            "phi": phi,
            "boundary": polylines(w.boundary),
            "singular": polylines(w.singular),
            "area": w.area,
        }

    def _verb_analytic(self, g: ThreeRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        fixed, value, _ = self.slice_options(g, body)
        o = self.analytic_overlays(g, fixed, value)
        return {
            "gamma": {k: polylines([v])[0] for k, v in o.gamma.items()},
            "gamma_points": {k: polylines([v])[0] for k, v in o.gamma_points.items()},
            "pi_hyperboloid": polylines(o.pi_hyperboloid),
            "zero_hyperboloid": polylines(o.zero_hyperboloid),
        }

    def _verb_transition(self, g: ThreeRPRGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"path", "steps"})
        name = choice(body, "path", "t0", ("t0", "rho2-circle"))
        q = self.transition_path(name, int_value(body, "steps", 240, 16, 2000))
        sols = self.fk(g, q)
        order = self.track(sols)
        first, last = order[0], order[-1]
        return {
            "joints": polylines([q])[0],
            # label i starts as solution order[0, i] and ends as solution order[-1, i]
            "start": [self.pose_dict(sols.pose[0, i].real) for i in first],
            "end": [self.pose_dict(sols.pose[-1, i].real) for i in last],
        }
