"""The 3UPS-PU parallel module of the Tricept (thesis 4.3.1, fig. 4.3g; ref. [141]), kind
``3ups-pu``: the spatial generalisation of the 2RPR-PR (``robots.rprpr``).

Maths in :mod:`kinematics.tricept`; this module holds the geometry, presets, limits, JSON
names, the scene, the drag handle and the data of its panel (the joint-space slices of the
singularity surface, the four eightfold special singularities). Joints ``(l1, l2, l3)``:
leg lengths; pose ``(z, alpha, beta)``: the height of the platform centre P on the passive
prismatic guide and the angles of its universal joint, R = Rx(alpha) Ry(beta).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_finite, check_positive
from kinematics import tricept as K
from kinematics import workspace as W
from kinematics._contour import refine_lines, zero_contours
from kinematics.rotations import matrix_to_wxyz, wxyz_to_matrix
from robots import _workspace
from robots._base import (
    Box,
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
from robots._contracts import SliceSingularities
from robots._params import param
from robots._planar import check_options, float_value, int_value

#: the smallest fixed leg length of a singularity slice
MIN_SLICE_VALUE = 1e-9

COORDS = ("a1x", "a1y", "a2x", "a2y", "a3x", "a3y", "b1x", "b1y", "b2x", "b2y", "b3x", "b3y")


@dataclass(frozen=True)
class SpecialSingularities:
    """The four eightfold special singularities (the analogues of lambda_0 and lambda_pi of
    the 2RPR-PR, 3.1.1.2-3): names, joints ``(4, 3)`` and poses ``(4, 3)`` (z = 0, the
    platform flat on the base plane, alpha and beta in {0, pi})."""

    names: tuple[str, ...]
    joints: np.ndarray
    pose: np.ndarray


@dataclass(frozen=True)
class TriceptGeometry:
    """A 3UPS-PU design (arbitrary length units). The base frame has its origin where the
    passive prismatic guide (the z axis) meets the base plane.

    a1*..a3*: base joints A_i = (a_ix, a_iy, 0); b1*..b3*: platform joints B_i =
    (b_ix, b_iy, 0) in the platform frame (origin at the universal joint P); l_min, l_max:
    leg length limits. The FK elimination needs the 3 x 3 matrix of rows
    (a_iy b_iy, a_ix b_ix, a_iy b_ix) to be invertible (generic designs).
    """

    a1x: float = param(0.05, "u", "x of the base joint A1")
    a1y: float = param(1.0, "u", "y of the base joint A1")
    a2x: float = param(-0.866, "u", "x of the base joint A2")
    a2y: float = param(-0.54, "u", "y of the base joint A2")
    a3x: float = param(0.896, "u", "x of the base joint A3")
    a3y: float = param(-0.48, "u", "y of the base joint A3")
    b1x: float = param(-0.04, "u", "x of the platform joint B1 (platform frame)")
    b1y: float = param(0.398, "u", "y of the platform joint B1 (platform frame)")
    b2x: float = param(-0.325, "u", "x of the platform joint B2 (platform frame)")
    b2y: float = param(-0.234, "u", "y of the platform joint B2 (platform frame)")
    b3x: float = param(0.365, "u", "x of the platform joint B3 (platform frame)")
    b3y: float = param(-0.164, "u", "y of the platform joint B3 (platform frame)")
    l_min: float = param(0.3, "u", "shortest leg length l_i (lower joint limit)")
    l_max: float = param(2.5, "u", "longest leg length l_i (upper joint limit)")

    def __post_init__(self) -> None:
        for name in COORDS:
            check_finite(getattr(self, name), f"geometry.{name}")
        lo = check_positive(self.l_min, "geometry.l_min")
        if check_positive(self.l_max, "geometry.l_max") <= lo:
            raise FieldError("geometry.l_max", "must be greater than l_min")
        A, B = self.g
        for name, pts in (("a", A), ("b", B)):
            u, v = pts[1] - pts[0], pts[2] - pts[0]
            area = u[0] * v[1] - u[1] * v[0]
            if abs(area) <= 1e-9 * max(np.abs(pts).max(), 1e-300) ** 2:
                raise FieldError(f"geometry.{name}3x", f"the joints {name.upper()}1-3 must not be collinear")
        try:
            K.check_design(self.g)
        except ValueError as exc:
            raise FieldError("geometry.a1x", f"non-generic design: {exc}") from None

    @property
    def g(self) -> K.Geometry:
        v = np.array([float(getattr(self, n)) for n in COORDS]).reshape(6, 2)
        return v[:3], v[3:]


def _triangle(r: float, turn: float) -> tuple[float, ...]:
    """Joints on a circle of radius r at 90, 210, 330 degrees, turned by ``turn`` (rad)."""
    t = np.radians([90.0, 210.0, 330.0]) + turn
    return tuple(float(round(v, 6)) for p in zip(r * np.cos(t), r * np.sin(t), strict=True) for v in p)


_SYM = _triangle(1.0, 0.0) + _triangle(0.4, 0.0)


class Tricept(Robot[TriceptGeometry], SliceSingularities[TriceptGeometry]):
    kind = "3ups-pu"
    name = "3UPS-PU (Tricept parallel module)"
    Geometry = TriceptGeometry
    presets = {
        # Own numbers (the thesis gives none for this robot): a Tricept-like design, base
        # radius 1, platform radius 0.4, moved off the symmetric design (generic: 28 FK).
        "generic": TriceptGeometry(),
        # The symmetric design (joints at 90, 210, 330 degrees): non-generic, some complex
        # FK solutions coincide.
        "symmetric": TriceptGeometry(**dict(zip(COORDS, _SYM, strict=True))),
    }
    joint_names = ("l1", "l2", "l3")
    pose_specs = (
        PoseSpec("z", False, "u"),
        PoseSpec("alpha", True, "rad"),
        PoseSpec("beta", True, "rad"),
    )
    complex_coordinate = "z"
    planar = False
    #: ~5-20 ms per row (a 60 x 60 eigenproblem, 60 SVDs, Newton): a REST batch stays ~10 s
    max_fk_batch = 1000
    #: the drag handle moves P along the guide and turns the platform (projected on the
    #: universal joint's two angles)
    ee_dofs = ((False, False, True), True)

    def joint_specs(self, g: TriceptGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, g.l_min, g.l_max, "u") for n in self.joint_names)

    def home(self, g: TriceptGeometry) -> np.ndarray:
        """IK of (z, alpha, beta) = (1.2 s, 0.2, -0.15) (s: the base size), clipped."""
        s = float(np.abs(g.g[0]).max())
        lo, hi = self.joint_limits(g)
        return np.clip(K.inverse(g.g, np.array([1.2 * s, 0.2, -0.15])), lo, hi)

    def fk(self, g: TriceptGeometry, q: np.ndarray) -> FKSolutions:
        """All 28 solutions (module kinematics.tricept), complex ones included."""
        f = K.forward(g.g, q)
        return FKSolutions(pose=f.pose, real=f.real, multiplicity=f.multiplicity)

    def ik(self, g: TriceptGeometry, x: np.ndarray) -> IKSolutions:
        """The single working mode l_i = |P + R B_i - A_i| (T1)."""
        q = K.inverse(g.g, x)[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
        )

    def ee_frame(self, g: TriceptGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The platform frame: origin P = (0, 0, z), orientation Rx(alpha) Ry(beta)."""
        xr = np.real(np.asarray(x, dtype=complex)).astype(float)
        return np.array([0.0, 0.0, xr[0]]), matrix_to_wxyz(K.rotation(xr[1], xr[2]))

    def pose_from_frame(self, g: TriceptGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        """z from the handle's height; (alpha, beta) of the universal-joint rotation nearest
        the handle's: alpha from its y axis turned about x, beta from its x axis."""
        R = wxyz_to_matrix(np.asarray(wxyz, dtype=float))
        alpha = float(np.arctan2(R[2, 1], R[1, 1]))
        beta = float(np.arctan2(R[0, 2], R[0, 0]))
        return np.array([float(position[2]), alpha, beta])

    # -- singularities ---------------------------------------------------------------

    def singularities(self, g: TriceptGeometry, **options: Any) -> list[SingularityCurve]:
        """The parallel-singularity surface det J = 0 cut by the joint-space plane
        ``fixed = value`` (fig. 4.10c style): options ``fixed`` (a joint name, default
        "l3"), ``value`` (default its home value), ``samples`` (grid per angle, 32..361,
        default 121). On a grid of (alpha, beta), leg ``fixed`` of length ``value`` gives two
        heights z (a quadratic); the zero contours of det J on each real branch, mapped by
        the IK, are the curves. Serial singularities need l_i = 0, outside the limits."""
        check_options(options, {"fixed", "value", "samples"})
        fixed_name = options.get("fixed", "l3")
        if fixed_name not in self.joint_names:
            raise FieldError("fixed", f"must be one of {list(self.joint_names)}")
        leg = self.joint_names.index(fixed_name)
        default = float(self.home(g)[leg])
        value = float_value(options, "value", default, MIN_SLICE_VALUE, 1e4 * max(g.l_max, 1.0))
        n = int_value(options, "samples", 121, 32, 361)
        return self._slice(g, leg, value, n)

    def _slice(self, g: TriceptGeometry, leg: int, value: float, n: int) -> list[SingularityCurve]:
        t = np.linspace(-np.pi, np.pi, n, endpoint=False)
        al, be = np.meshgrid(t, t, indexing="ij")
        zs = K.height_branches(g.g, al, be, leg, value)
        curves = []
        for branch in range(2):

            def height(p: np.ndarray, branch: int = branch) -> np.ndarray:
                return K.height_branches(g.g, p[..., 0], p[..., 1], leg, value)[..., branch]

            def det(p: np.ndarray, branch: int = branch) -> np.ndarray:
                z = np.real(height(p, branch))
                return np.real(K.det_jacobian(g.g, np.stack([z, p[..., 0], p[..., 1]], -1)))

            zb = zs[..., branch]
            real = np.abs(zb.imag) <= 1e-12 * (1 + np.abs(zb.real))
            f = np.real(K.det_jacobian(g.g, np.stack([zb.real, al, be], -1)))
            # outside the real branch no configuration exists: no sign change there
            f = np.where(real, f, np.nan)
            lines = [ln for ln in zero_contours(np.nan_to_num(f, nan=1.0), t, t, (True, True)) if len(ln) > 1]
            for line in refine_lines(lines, det, 2 * np.pi / n):
                zl = height(line)
                # keep the points on the real branch where det J vanishes (a sign change
                # across the edge of the real branch is no singularity)
                pose = np.stack([zl.real, line[:, 0], line[:, 1]], -1)
                J = K.jacobian(g.g, pose)
                size = np.prod(np.linalg.norm(J, axis=-1), axis=-1) + 1e-300
                ok = (np.abs(zl.imag) <= 1e-9 * (1 + np.abs(zl.real))) & (
                    np.abs(np.linalg.det(J)) <= 1e-6 * size
                )
                for piece in _runs(ok):
                    if len(piece) < 2:
                        continue
                    curves.append(
                        SingularityCurve(
                            "parallel", K.inverse(g.g, pose[piece]), pose[piece], label="det J = 0"
                        )
                    )
        return curves

    def special_singularities(self, g: TriceptGeometry) -> SpecialSingularities:
        """The four eightfold special singularities (kinematics.tricept.special_points)."""
        names, q, x = K.special_points(g.g)
        return SpecialSingularities(names, q, x)

    def real_solution_count(self, g: TriceptGeometry, q: np.ndarray) -> np.ndarray:
        """Distinct real assembly modes for joints ``(*batch, 3)``."""
        f = K.forward(g.g, q)
        return np.sum(f.real / np.maximum(f.multiplicity, 1), axis=-1).round().astype(int)

    # -- scene -------------------------------------------------------------------------

    def scene(self, g: TriceptGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        A, B = g.g
        pose = np.real(np.asarray(x, dtype=complex)).astype(float)
        R = K.rotation(pose[1], pose[2])
        P = np.array([0.0, 0.0, pose[0]])
        A3 = np.concatenate([A, np.zeros((3, 1))], 1)
        Bw = P + np.concatenate([B, np.zeros((3, 1))], 1) @ R.T
        s = K.scale_of(g.g)
        r = 0.025 * s
        top = max(pose[0], 0.0) + 0.4 * s
        bottom = min(pose[0], 0.0) - 0.4 * s
        prims: list[Primitive] = [
            Polygon("base", tuple(vec3(p) for p in A3), "base"),
            Polygon("platform", tuple(vec3(p) for p in Bw), "platform"),
            Segment("guide", (0.0, 0.0, bottom), (0.0, 0.0, top), 0.8 * r, "structure"),
            Box("slider", vec3(P), (3 * r, 3 * r, 6 * r), role="link"),
            Sphere("P", vec3(P), 1.8 * r, "joint"),
            Segment("tool", vec3(P), vec3(P - 0.3 * s * R[:, 2]), 0.6 * r, "tool"),
        ]
        for i in range(3):
            prims.append(Segment(f"leg{i + 1}", vec3(A3[i]), vec3(Bw[i]), r, "actuator"))
            prims.append(Sphere(f"A{i + 1}", vec3(A3[i]), 1.6 * r, "base"))
            prims.append(Sphere(f"B{i + 1}", vec3(Bw[i]), 1.4 * r))
        return prims

    # -- workspace (the generic engine, thesis ch. 6) ------------------------------------

    def workspace_problem(self, g: TriceptGeometry, spec: _workspace.WorkspaceSpec) -> W.Problem:
        """``coordinates="actuated"`` (default): the generic problem (joint samples, all 28
        FK solutions, ~20 ms per sample). ``coordinates="pose"``: the reachable workspace
        sampled in the box B of poses (z, alpha, beta) with the closed-form IK (6.5.2.2 with
        q_ind the pose): a pose is reachable iff its three leg lengths are in the limits."""
        if spec.coordinates != "pose":
            return _workspace.problem(self, g, spec)
        if spec.type != "reachable":
            raise FieldError("coordinates", "'pose' samples the reachable workspace only")
        if spec.box_lo is None or spec.box_hi is None:
            raise FieldError("box", "required by coordinates 'pose' (the sampled poses)")
        axes = self.workspace_axes()
        lo, hi = np.asarray(spec.box_lo, float), np.asarray(spec.box_hi, float)
        for name, v in (("min", lo), ("max", hi)):
            if v.shape != (len(axes),):
                raise FieldError(f"box.{name}", f"needs {len(axes)} entries, one per axis {list(axes)}")
        box = W.SamplingSpace(lo, hi, np.zeros(lo.shape, bool), axes)

        def solve(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            legs = K.inverse(g.g, p)
            return p[:, None, :].copy(), self.within_limits(g, legs)[:, None]

        return W.Problem(box, solve, axes)

    # -- REST extras -------------------------------------------------------------------

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"special-singularities": self._verb_special}

    def _verb_special(self, g: TriceptGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        check_options(body, set())
        sp = self.special_singularities(g)
        f = K.forward(g.g, sp.joints)
        return {
            "points": [
                {
                    "name": name,
                    "joints": self.joints_dict(sp.joints[i]),
                    "pose": self.pose_dict(sp.pose[i]),
                    "multiplicity": int(f.multiplicity[i].max()),
                }
                for i, name in enumerate(sp.names)
            ]
        }


def _runs(ok: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the maximal runs of True in ``ok``."""
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(idx) > 1) + 1
    return np.split(idx, cuts)
