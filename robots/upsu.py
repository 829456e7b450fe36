"""The 2UPS-U orientation mechanism of PaRoLa (thesis 3.6.4, fig. 3.35; 4.3.1, fig. 4.3d;
4.4.3.2, fig. 4.9), kind ``2ups-u``.

Maths in :mod:`kinematics.upsu`; this module holds the geometry, presets, limits, JSON
names, the scene and the data of its panel (the real plane of fig. 4.9f-h, the singularity
locus in the output plane of fig. 3.36c). Joints ``(d1, d2)``: leg lengths; pose
``(alpha, beta)``: the angles of the passive universal joint, R = Ry(beta) Rz(alpha).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from kinematics import FieldError, check_finite, check_positive
from kinematics import taylor as T
from kinematics import upsu as K
from kinematics._contour import refine_lines, zero_contours
from kinematics.rotations import matrix_to_wxyz, wxyz_to_matrix
from robots import _taylor
from robots._base import (
    FKSolutions,
    IKSolutions,
    JointSpec,
    Polygon,
    PoseSpec,
    Primitive,
    Robot,
    Segment,
    SingularityCurve,
    Sphere,
    vec3,
)
from robots._contracts import TaylorAnalysis
from robots._params import param
from robots._planar import check_options, int_value, polylines

COORDS = ("a1x", "a1y", "a1z", "a2x", "a2y", "a2z", "b1x", "b1y", "b1z", "b2x", "b2y", "b2z")


@dataclass(frozen=True)
class UPSUGeometry:
    """Design of fig. 3.35 (arbitrary length units). The universal joint U is the origin.

    a1*, a2*: fixed universal joints A1, A2 of the legs (fixed frame); b1*, b2*: spherical
    joints B1, B2 on the mobile body (mobile frame); d_min, d_max: leg length limits.
    A1 and A2 both on the X axis (a1y = a1z = a2y = a2z = 0) is the non-generic design of
    3.6.4: a finite self-motion about X at beta = -pi/2 and pi/2.
    """

    a1x: float = param(0.8, "u", "x of the fixed joint A1 of leg 1")
    a1y: float = param(0.0, "u", "y of the fixed joint A1 (0 with a1z = 0: A1 on the X axis)")
    a1z: float = param(0.0, "u", "z of the fixed joint A1")
    a2x: float = param(-0.3, "u", "x of the fixed joint A2 of leg 2")
    a2y: float = param(0.0, "u", "y of the fixed joint A2 (0 with a2z = 0: A2 on the X axis)")
    a2z: float = param(0.0, "u", "z of the fixed joint A2")
    b1x: float = param(0.5, "u", "x of the mobile joint B1 (mobile frame)")
    b1y: float = param(0.2, "u", "y of the mobile joint B1 (mobile frame)")
    b1z: float = param(1.0, "u", "z of the mobile joint B1 (mobile frame)")
    b2x: float = param(-0.4, "u", "x of the mobile joint B2 (mobile frame)")
    b2y: float = param(0.5, "u", "y of the mobile joint B2 (mobile frame)")
    b2z: float = param(1.0, "u", "z of the mobile joint B2 (mobile frame)")
    d_min: float = param(0.1, "u", "shortest leg length d_i (lower joint limit)")
    d_max: float = param(3.0, "u", "longest leg length d_i (upper joint limit)")

    def __post_init__(self) -> None:
        for name in COORDS:
            check_finite(getattr(self, name), f"geometry.{name}")
        lo = check_positive(self.d_min, "geometry.d_min")
        if check_positive(self.d_max, "geometry.d_max") <= lo:
            raise FieldError("geometry.d_max", "must be greater than d_min")
        A, B = self.g
        for i in range(2):
            if np.linalg.norm(A[i]) == 0.0:
                raise FieldError(f"geometry.a{i + 1}x", f"A{i + 1} must differ from the universal joint U")
            if np.linalg.norm(B[i]) == 0.0:
                raise FieldError(f"geometry.b{i + 1}x", f"B{i + 1} must differ from the universal joint U")

    @property
    def g(self) -> K.Geometry:
        v = np.array([float(getattr(self, n)) for n in COORDS]).reshape(4, 3)
        return v[:2], v[2:]


@functools.lru_cache(maxsize=16)
def _constraint_grid(g: UPSUGeometry, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The angle samples ``(n,)`` and e_i on the ``n x n`` grid ``(n, n, 2)`` of a design
    (cached: the real plane redraws on every joint change, the design changes rarely)."""
    t = np.linspace(-np.pi, np.pi, n, endpoint=False)
    al, be = np.meshgrid(t, t, indexing="ij")
    e = K.constraint_values(g.g, np.stack([al, be], axis=-1))
    e.setflags(write=False)
    return t, e


class UPSU(Robot[UPSUGeometry], TaylorAnalysis[UPSUGeometry]):
    kind = "2ups-u"
    name = "2UPS-U orientation mechanism"
    Geometry = UPSUGeometry
    presets = {
        # A1, A2 on the X axis (fig. 4.9a): two isolated "point diamonds" (3.6.4).
        "aligned-3.6.4": UPSUGeometry(),
        # A1, A2 moved off the X axis: the points open into four-cusp diamonds (fig. 3.36b).
        "perturbed": UPSUGeometry(a1y=0.05, a1z=0.02, a2y=-0.04, a2z=0.03),
    }
    joint_names = ("d1", "d2")
    pose_specs = (
        PoseSpec("alpha", True, "rad"),
        PoseSpec("beta", True, "rad"),
    )
    complex_coordinate = "beta"
    planar = False
    #: ~0.25 ms per row (eight companion eigenvalues and Newton): a REST batch stays ~5 s
    max_fk_batch = 20_000

    #: the drag handle turns the mobile body about the universal joint (no translation)
    ee_dofs = ((False, False, False), True)

    def ee_frame(self, g: UPSUGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mobile body's frame at the top of its column, orientation R(alpha, beta)."""
        xr = np.real(np.asarray(x, dtype=complex)).astype(float)
        R = K.rotation(xr[0], xr[1])
        h = float(np.mean(g.g[1][:, 2]))
        return R @ np.array([0.0, 0.0, h]), matrix_to_wxyz(R)

    def pose_from_frame(self, g: UPSUGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        """(alpha, beta) of the universal-joint rotation R = Ry(beta) Rz(alpha) nearest the
        handle's: beta from its z axis in the XZ plane, then alpha from Ry(beta)^T R."""
        R = wxyz_to_matrix(np.asarray(wxyz, dtype=float))
        beta = float(np.arctan2(R[0, 2], R[2, 2]))
        M = K.rotation(np.array(0.0), np.array(beta)).T @ R
        return np.array([float(np.arctan2(M[1, 0], M[0, 0])), beta])

    def joint_specs(self, g: UPSUGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, g.d_min, g.d_max, "u") for n in self.joint_names)

    def home(self, g: UPSUGeometry) -> np.ndarray:
        """IK of (alpha, beta) = (0.3, 0.4), clipped to the limits."""
        lo, hi = self.joint_limits(g)
        return np.clip(K.inverse(g.g, np.array([0.3, 0.4])), lo, hi)

    def fk(self, g: UPSUGeometry, q: np.ndarray) -> FKSolutions:
        """All eight solutions of the degree-8 polynomial (module kinematics.upsu); a
        FieldError at a self-motion (positive-dimensional solution set, 4.4.3.2)."""
        f = K.forward(g.g, q)
        if np.any(f.degenerate):
            raise FieldError(
                "joints", "self-motion singularity: alpha is free at beta = ±pi/2 (4.4.3.2), no isolated FK"
            )
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: UPSUGeometry, x: np.ndarray) -> IKSolutions:
        """The single working mode d_i = |R B_i - A_i|."""
        q = K.inverse(g.g, x)[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
        )

    def output_singularities(self, g: UPSUGeometry, n: int = 181) -> list[np.ndarray]:
        """The parallel-singularity locus S(alpha, beta) = 0 (3.57) in the output plane
        (fig. 3.36c), polylines ``(k, 2)`` refined onto the curve; the straight lines
        beta = +-pi/2 of the non-generic design included."""
        t = np.linspace(-np.pi, np.pi, n, endpoint=False)
        al, be = np.meshgrid(t, t, indexing="ij")
        pose = np.stack([al, be], axis=-1)
        s = np.real(K.singularity_function(g.g, pose))
        lines = zero_contours(s, t, t, periodic=(True, True))

        def fun(p: np.ndarray) -> np.ndarray:
            return np.real(K.singularity_function(g.g, p))

        return refine_lines(lines, fun, 2 * np.pi / n)

    def singularities(self, g: UPSUGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel singularities: the output-plane locus (fig. 3.36c) mapped to the joint
        plane by the IK (fig. 3.36a). Option ``samples`` (int, 32..361, default 181): grid
        size per angle. Serial singularities need d_i = 0, outside the limits."""
        check_options(options, {"samples"})
        n = int_value(options, "samples", 181, 32, 361)
        return [
            SingularityCurve("parallel", K.inverse(g.g, p), p, label="det ∂f/∂(α, β) = 0")
            for p in self.output_singularities(g, n)
            if len(p) > 1
        ]

    def point_singularities(self, g: UPSUGeometry, curves: list[SingularityCurve]) -> np.ndarray:
        """Joints ``(m, 2)`` of the singular curves whose image in the joint plane is a
        single point (the "point diamonds" of fig. 3.36a: a whole line beta = +-pi/2 of the
        output plane maps to one joint pair when A1, A2 lie on the X axis)."""
        tol = 1e-6 * K.scale_of(g.g)
        pts = [c.joints.mean(axis=0) for c in curves if np.ptp(c.joints, axis=0).max() <= tol]
        return np.array(pts).reshape(-1, 2)

    def real_plane(
        self, g: UPSUGeometry, q: np.ndarray, n: int = 181
    ) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The curves of the two leg constraints in the (alpha, beta) plane for joints
        ``q (2,)`` (4.4.3.2, fig. 4.9f-h); the FK solutions are their intersections."""
        t, e = _constraint_grid(g, n)
        k = K.k_values(g.g, np.asarray(q, dtype=float))
        out = []
        for i in range(2):

            def fun(p: np.ndarray, i: int = i) -> np.ndarray:
                return K.constraint_values(g.g, p)[..., i] - k[i]

            lines = zero_contours(e[..., i] - k[i], t, t, periodic=(True, True))
            out.append(refine_lines(lines, fun, 2 * np.pi / n))
        return out[0], out[1]

    def scene(self, g: UPSUGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        A, B = g.g
        pose = np.real(np.asarray(x, dtype=complex)).astype(float)
        R = K.rotation(pose[0], pose[1])
        Bw = B @ R.T
        s = K.scale_of(g.g)
        r = 0.025 * s
        h = float(np.mean(B[:, 2]))
        top = R @ np.array([0.0, 0.0, h])
        plate = [R @ np.array([c * 0.7 * s, d * 0.7 * s, h]) for c, d in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
        base = [
            np.array([c * 1.1 * s, d * 0.7 * s, -0.05 * s]) for c, d in ((1, 1), (-1, 1), (-1, -1), (1, -1))
        ]
        prims: list[Primitive] = [
            Polygon("base", tuple(vec3(p) for p in base), "base"),
            Polygon("platform", tuple(vec3(p) for p in plate), "platform"),
            Segment("column", (0.0, 0.0, 0.0), vec3(top), 1.2 * r, "link"),
            Sphere("U", (0.0, 0.0, 0.0), 2.0 * r, "joint"),
        ]
        for i in range(2):
            prims.append(Segment(f"leg{i + 1}", vec3(A[i]), vec3(Bw[i]), r, "actuator"))
            prims.append(Segment(f"arm{i + 1}", vec3(top), vec3(Bw[i]), 0.7 * r, "platform"))
            prims.append(Sphere(f"A{i + 1}", vec3(A[i]), 1.6 * r, "base"))
            prims.append(Sphere(f"B{i + 1}", vec3(Bw[i]), 1.4 * r))
        return prims

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"real-plane": self._verb_real_plane, "taylor-stability": self.taylor_stability}

    def taylor_model(self) -> T.Model:
        """The 2-DOF model of 3.6.1: outputs (alpha, beta), inputs (d1, d2), parameters the
        coordinates of A1, A2, B1, B2."""
        return T.Model(("alpha", "beta"), K.TAYLOR_G_NAMES, ("d1", "d2"), K.taylor_jacobian, K.taylor_inverse)

    def taylor_defaults(self, g: UPSUGeometry) -> dict[str, float]:
        return {n: float(getattr(g, n)) for n in COORDS}

    #: the point diamond of 3.6.4 (any alpha on the line beta = -pi/2), body of the verb
    taylor_examples: ClassVar[dict[str, dict[str, Any]]] = {
        "point diamond (3.6.4), A1 and A2 off the X axis": {
            "point": {"alpha": 0.4, "beta": -np.pi / 2},
            "perturb": ["a1y", "a2z"],
            "span": [0.05, 0.05],
        },
    }

    def taylor_stability(self, g: UPSUGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Taylor analysis (robots._taylor documents the body); on the line beta = -pi/2 of
        the aligned design it reports the exception of 3.6.4 (status "not-critical")."""
        return _taylor.run(self.taylor_model(), self.taylor_defaults(g), body)

    def _verb_real_plane(self, g: UPSUGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, {"joints", "samples"})
        if "joints" not in body:
            raise FieldError("joints", "missing")
        q = self.parse_joints(body["joints"])
        if q.ndim != 1:
            raise FieldError("joints", "must be one joint vector, not a batch")
        c1, c2 = self.real_plane(g, q, int_value(body, "samples", 181, 32, 361))
        return {"curve1": polylines(c1), "curve2": polylines(c2)}
