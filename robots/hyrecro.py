"""HyReCRo biped climbing robot (thesis ch. 5, fig. 5.1), kind ``hyrecro``.

Maths in :mod:`kinematics.hyrecro` (FK, PSIK, general IK, R_f) and
:mod:`kinematics.hyrecro.collision` (python-fcl cuboids); this module holds the geometry,
presets, limits, JSON mapping, the verbs and the scene. The beam structures it climbs are
the environment: :mod:`robots.structures`.

Joints ``(l1A, r1A, l2A, r2A, l1B, r1B, l2B, r2B, thetaA, thetaB)`` (cm, cm, ..., rad); the
pose is ``T`` = T_B/A, the 4x4 transform of foot B in the frame of foot A (eq. 5.41),
flattened row-major to 16 numbers inside arrays and a nested 4x4 list in JSON. The scene is
drawn in the frame of foot A; the lab places it in the world (structure) frame, +Z up.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from kinematics import FieldError, check_batch, check_number, check_positive, check_range, rprpr
from kinematics import hyrecro as K
from kinematics.cancel import checkpoint
from kinematics.rotations import matrix_to_wxyz as _wxyz
from robots._base import (
    MAX_ANGLE,
    MAX_BATCH,
    SCALE_CEILING,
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
    design_scale,
    int_option,
    vec3,
)
from robots._params import param
from robots.structures import Structure, beam_cuboids

#: Largest ``samples`` of the feasible-region and PSIK-workspace verbs.
MAX_SAMPLES = 200_000
#: the largest random seed of the Monte Carlo verbs
MAX_SEED = 2**32 - 1
#: Samples of R_f used to seed the redundancy resolution of :meth:`HyReCRo.ik`.
SEED_SAMPLES = 4000


@dataclass(frozen=True)
class HyReCRoGeometry:
    """The six design parameters of thesis 5.1 (cm for the thesis designs).

    b, p: half-distances between the base joints and between the platform joints of the
    symmetric 2RPR-PR modules (fig. 5.1b). rho0, drho: actuator limits [rho0, rho0 + drho]
    (3.3). t: distance between the hip axes (fig. 5.1a). h: core-link length (fig. 5.2).
    The module workspace model (5.39) needs rho0 > b + p (so that sqrt(rho0^2 - c^2) is real
    for every c = p cos(phi) - b).
    """

    b: float = param(4.0, "cm", "half-distance between the base joints of a module (fig. 5.1b)")
    p: float = param(4.0, "cm", "half-distance between the platform joints of a module (fig. 5.1b)")
    rho0: float = param(19.0, "cm", "shortest actuator length rho0 (3.3)")
    drho: float = param(6.0, "cm", "actuator stroke Δrho: lengths in [rho0, rho0 + Δrho]")
    t: float = param(15.6, "cm", "distance between the hip axes (fig. 5.1a)")
    h: float = param(16.0, "cm", "core-link length (fig. 5.2)")

    def __post_init__(self) -> None:
        b = check_positive(self.b, "geometry.b")
        p = check_positive(self.p, "geometry.p")
        rho0 = check_positive(self.rho0, "geometry.rho0")
        check_positive(self.drho, "geometry.drho")
        check_positive(self.t, "geometry.t")
        check_positive(self.h, "geometry.h")
        if rho0 <= b + p:
            raise FieldError("geometry.rho0", "must exceed b + p (module workspace model, 5.39)")

    @property
    def g(self) -> K.Geometry:
        """The tuple ``(b, p, rho0, drho, t, h)`` taken by :mod:`kinematics.hyrecro`."""
        return (
            float(self.b),
            float(self.p),
            float(self.rho0),
            float(self.drho),
            float(self.t),
            float(self.h),
        )


# ----------------------------------------------------------------------------- helpers


def _number(v: Any, field: str, *, angle: bool) -> float:
    """A number inside its declared range: an angle within ``MAX_ANGLE``, a length or
    coordinate within ``SCALE_CEILING`` x the default design's scale (robots/_base.py)."""
    bound = MAX_ANGLE if angle else SCALE_CEILING * design_scale(HyReCRoGeometry())
    return check_number(v, field, -bound, bound)


def _sigma(v: Any, field: str) -> int:
    if isinstance(v, bool) or v not in (-1, 1):
        raise FieldError(field, "must be -1 or 1")
    return int(v)


def _bool(v: Any, field: str) -> bool:
    if not isinstance(v, bool):
        raise FieldError(field, "must be true or false")
    return v


def _reject_unknown(body: Mapping[str, Any], allowed: set[str], prefix: str = "") -> None:
    unknown = sorted(set(body) - allowed)
    if unknown:
        raise FieldError(f"{prefix}{unknown[0]}", f"unknown field; expected one of {sorted(allowed)}")


def check_transform(value: Any, field: str) -> np.ndarray:
    """A 4x4 rigid transform (or a batch ``(B, 4, 4)``) as a new float array; FieldError if
    the shape, finiteness, bottom row or orthonormality (1e-6) is wrong."""
    T = check_batch(value, 4, field)
    if T.ndim not in (2, 3) or T.shape[-2:] != (4, 4):
        raise FieldError(field, f"must be a 4x4 matrix or a list of them, got shape {T.shape}")
    if T.ndim == 3 and not 1 <= T.shape[0] <= MAX_BATCH:
        raise FieldError(field, f"batch must hold 1..{MAX_BATCH} matrices")
    if not np.allclose(T[..., 3, :], [0, 0, 0, 1], atol=1e-9):
        raise FieldError(field, "bottom row must be [0, 0, 0, 1]")
    R = T[..., :3, :3]
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max()
    if err > 1e-6 or np.any(np.linalg.det(R) <= 0):
        raise FieldError(field, "rotation part must be orthonormal with det +1 (tolerance 1e-6)")
    return T


# ----------------------------------------------------------------------------- robot


#: Results for single postures, kept for the last :data:`_MEMO_MAX` keys: a slider move
#: asks for the same posture's chain FK (5.13)-(5.19) in ``fk``, ``scene``, ``world_feet``,
#: ``module_states`` and both collision checks (six evaluations, half of a HyReCRo tab's
#: slider move), and for its cuboids twice. Values are read-only.
_MEMO: dict[tuple[Any, ...], Any] = {}
_MEMO_MAX = 256


def _remember(key: tuple[Any, ...], value: Any) -> Any:
    if len(_MEMO) >= _MEMO_MAX:  # the oldest goes (insertion order)
        try:
            _MEMO.pop(next(iter(_MEMO)), None)
        except (StopIteration, RuntimeError):  # emptied or changed by another thread
            pass
    _MEMO[key] = value
    return value


def _forward(g: K.Geometry, q: np.ndarray) -> K.Forward:
    """:func:`K.forward`, remembered for one posture ``q (10,)`` (batches are not)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 1:
        return K.forward(g, q)
    key = ("forward", tuple(map(float, g)), q.tobytes())
    f = _MEMO.get(key)
    if f is None:
        f = K.forward(g, q)
        for a in (f.T_B_A, f.intermediate, f.real):
            a.setflags(write=False)
        _remember(key, f)
    return f


class HyReCRo(Robot[HyReCRoGeometry]):
    kind = "hyrecro"
    name = "HyReCRo biped climbing robot"
    Geometry = HyReCRoGeometry
    presets = {
        "thesis-5.3.1.1": HyReCRoGeometry(),
        "thesis-6.2.1.3": HyReCRoGeometry(rho0=19.5, drho=5.0),
        "thesis-7.4.2": HyReCRoGeometry(drho=7.5),
        "prototype-8.1": HyReCRoGeometry(b=2.5, p=3.15, rho0=10.0, drho=5.0, t=11.0, h=7.0),
    }
    joint_names = K.JOINTS
    #: the 16 entries of T_B/A, row-major (T14, T24, T34 = p_x, p_y, p_z of eq. 5.41); in JSON
    #: the pose is one field ``{"T": 4x4}`` (:meth:`parse_pose`, :meth:`pose_dict`)
    #: the entries of T = T_B/A (row-major): rotation entries (dimensionless), translation
    #: (cm) in the fourth column, and the constant last row
    pose_specs = tuple(
        PoseSpec(f"T{i}{j}", False, "cm" if j == 4 and i < 4 else "")
        for i in range(1, 5)
        for j in range(1, 5)
    )
    pose_fields = ("T",)  # JSON: {"T": 4x4 nested list}, T_B/A of eq. (5.41)
    complex_coordinate = None
    planar = False
    length_unit = "cm"

    def joint_specs(self, g: HyReCRoGeometry) -> tuple[JointSpec, ...]:
        lo, hi = g.rho0, g.rho0 + g.drho
        lengths = tuple(JointSpec(n, lo, hi, "cm") for n in self.joint_names[:8])
        return (
            *lengths,
            JointSpec("thetaA", -np.pi, np.pi, "rad"),
            JointSpec("thetaB", -np.pi, np.pi, "rad"),
        )

    def workspace_axes(self) -> tuple[str, ...]:
        """The position of foot B in frame A (p_x, p_y, p_z of 5.41), as in ch. 6."""
        return ("T14", "T24", "T34")

    def unbounded_joints(self, g: HyReCRoGeometry) -> np.ndarray:
        return np.array([False] * 8 + [True, True])

    def home(self, g: HyReCRoGeometry) -> np.ndarray:
        """Mid-range lengths (every module at phi = 0, H+) and straight hip joints."""
        mid = g.rho0 + 0.5 * g.drho
        return np.array([mid] * 8 + [0.0, 0.0])

    # -- JSON mapping -----------------------------------------------------------------

    def parse_pose(self, values: Mapping[str, Any], field_name: str = "pose") -> np.ndarray:
        """``{"T": 4x4}`` -> ``(16,)``; ``{"T": [4x4, ...]}`` -> ``(B, 16)``."""
        if not isinstance(values, Mapping):
            raise FieldError(field_name, "must be an object")
        _reject_unknown(values, {"T"}, f"{field_name}.")
        if "T" not in values:
            raise FieldError(f"{field_name}.T", "missing")
        T = check_transform(values["T"], f"{field_name}.T")
        x = T.reshape(*T.shape[:-2], 16)
        check_range(x, *self.pose_ranges(), [f"{field_name}.T"] * 16)
        return x

    def pose_dict(self, x: np.ndarray) -> dict[str, Any]:
        return {"T": np.asarray(np.real(x), dtype=float).reshape(4, 4).tolist()}

    def solution_extra(self, extra: Mapping[str, np.ndarray], index: tuple) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if "intermediate" in extra:
            v = np.real(extra["intermediate"][index])
            out["intermediate"] = {n: float(a) for n, a in zip(K.INTERMEDIATE, v, strict=True)}
        if "range_y1A" in extra:
            out["ranges"] = {
                "y1A": [float(a) for a in extra["range_y1A"][index]],
                "y1B": [float(a) for a in extra["range_y1B"][index]],
            }
        if "sigma" in extra:
            s1, s2 = (int(a) for a in extra["sigma"][index])
            out["branch"] = {"sigma1": s1 if s1 else None, "sigma2": s2}
        for key in ("in_workspace", "collision"):
            if key in extra:
                out[key] = bool(extra[key][index])
        return out

    def track(self, sols: FKSolutions) -> np.ndarray:
        """One FK solution (H+ in every module): the label never changes."""
        return np.zeros(sols.pose.shape[:-1], dtype=int)

    # -- maths ------------------------------------------------------------------------

    def fk(self, g: HyReCRoGeometry, q: np.ndarray) -> FKSolutions:
        """The single physical solution (H+ in all four modules, 5.2.2): 1 of the 256."""
        f = _forward(g.g, q)
        pose = f.T_B_A.reshape(*f.T_B_A.shape[:-2], 16)[..., None, :].astype(complex)
        return FKSolutions(
            pose=pose,
            real=f.real[..., None],
            multiplicity=np.ones((*f.real.shape, 1), dtype=int),
            extra={"intermediate": f.intermediate[..., None, :]},
        )

    def ik(
        self,
        g: HyReCRoGeometry,
        x: np.ndarray,
        *,
        decision: Mapping[str, Any] | None = None,
        branch: Mapping[str, Any] | None = None,
        reference: Mapping[str, Any] | None = None,
    ) -> IKSolutions:
        """General IK (5.4) at poses ``x`` ``(*batch, 16)``.

        With ``decision`` {phi1B, yB, y1A, y1B} (+ phi2B when R33^2 = 1) every selected
        branch is solved in closed form ((5.41)-(5.79)); ``branch`` {sigma1, sigma2} selects
        one (sigma1 only in Case 1). Without ``decision`` the redundancy is resolved per
        branch by the posture closest to ``reference`` joints (default :meth:`home`):
        least squares over the decision variables, started from the R_f point (Algorithm 1,
        seeded) nearest the reference. ``within_limits`` = lengths in [rho0, rho0 + drho]
        and every module in WS_pm (5.39, the feasible H+ assembly).
        """
        T = np.asarray(x, dtype=float).reshape(*np.shape(x)[:-1], 4, 4)
        case2 = K.is_case2(T)
        if case2.any() and not case2.all():
            raise FieldError("pose.T", "a batch must not mix Case 1 and Case 2 (R33^2 = 1)")
        c2 = bool(case2.all()) if case2.size else False
        brs = self._select_branches(c2, branch)
        if decision is not None:
            dec = self._parse_decision(decision, c2)
            return self._ik_closed_form(g, T, dec, brs)
        ref = self.home(g) if reference is None else self.parse_joints(reference, "reference")
        if ref.ndim != 1:
            raise FieldError("reference", "must be one joint vector")
        return self._ik_resolved(g, T, brs, ref)

    def _select_branches(self, case2: bool, branch: Mapping[str, Any] | None) -> list[tuple[int, int]]:
        all_brs = [(0, -1), (0, 1)] if case2 else [(-1, -1), (-1, 1), (1, -1), (1, 1)]
        if branch is None:
            return all_brs
        if not isinstance(branch, Mapping):
            raise FieldError("branch", "must be an object {sigma1, sigma2}")
        _reject_unknown(branch, {"sigma1", "sigma2"}, "branch.")
        if "sigma2" not in branch:
            raise FieldError("branch.sigma2", "missing")
        s2 = _sigma(branch["sigma2"], "branch.sigma2")
        if case2:
            if branch.get("sigma1") is not None:
                raise FieldError("branch.sigma1", "unused when R33^2 = 1 (Case 2); omit it")
            return [(0, s2)]
        if "sigma1" not in branch:
            raise FieldError("branch.sigma1", "missing (Case 1, R33^2 != 1)")
        return [(_sigma(branch["sigma1"], "branch.sigma1"), s2)]

    def _parse_decision(self, decision: Mapping[str, Any], case2: bool) -> dict[str, float]:
        if not isinstance(decision, Mapping):
            raise FieldError("decision", "must be an object")
        names = ["phi1B", "yB", "y1A", "y1B"] + (["phi2B"] if case2 else [])
        if not case2 and "phi2B" in decision:
            raise FieldError("decision.phi2B", "follows from (5.57) when R33^2 != 1; omit it")
        _reject_unknown(decision, set(names), "decision.")
        out = {}
        for n in names:
            if n not in decision:
                why = " (R33^2 = 1: Case 2 adds phi2B)" if n == "phi2B" else ""
                raise FieldError(f"decision.{n}", f"missing{why}")
            out[n] = _number(decision[n], f"decision.{n}", angle=n.startswith("phi"))
        return out

    def _pack(self, g: HyReCRoGeometry, sols: list[K.Inverse], brs: list[tuple[int, int]]) -> IKSolutions:
        joints = np.stack([s.joints.astype(complex) for s in sols], axis=-2)
        inter = np.stack([s.intermediate.astype(complex) for s in sols], axis=-2)
        real = np.stack([s.real for s in sols], axis=-1)
        within = np.stack([s.within_limits & s.in_workspace for s in sols], axis=-1)
        sig = np.broadcast_to(np.array(brs, dtype=int), (*real.shape, 2))
        coll = self._collision_flags(g, inter, joints, real)
        return IKSolutions(
            joints=joints,
            real=real,
            within_limits=within,
            extra={
                "intermediate": inter,
                "range_y1A": np.stack([s.range_y1A for s in sols], axis=-2),
                "range_y1B": np.stack([s.range_y1B for s in sols], axis=-2),
                "sigma": sig,
                "in_workspace": np.stack([s.in_workspace for s in sols], axis=-1),
                "collision": coll,
            },
        )

    def _collision_flags(
        self, g: HyReCRoGeometry, inter: np.ndarray, joints: np.ndarray, real: np.ndarray
    ) -> np.ndarray:
        from kinematics.hyrecro import collision as C

        flat_i = np.real(inter).reshape(-1, 10)
        flat_t = np.real(joints).reshape(-1, 10)[:, 8:]
        ok = real.reshape(-1)
        out = np.zeros(ok.shape, dtype=bool)
        if ok.any():
            out[ok] = C.postures_collide(g.g, flat_i[ok], flat_t[ok])
        return out.reshape(real.shape)

    def _ik_closed_form(
        self, g: HyReCRoGeometry, T: np.ndarray, dec: Mapping[str, float], brs: list[tuple[int, int]]
    ) -> IKSolutions:
        sols = []
        for s1, s2 in brs:
            sols.append(
                K.inverse(
                    g.g,
                    T,
                    np.full(T.shape[:-2], dec["phi1B"]),
                    np.full(T.shape[:-2], dec["yB"]),
                    dec["y1A"],
                    dec["y1B"],
                    float(s1),
                    float(s2),
                    np.full(T.shape[:-2], dec["phi2B"]) if "phi2B" in dec else None,
                )
            )
        return self._pack(g, sols, brs)

    def _ik_resolved(
        self, g: HyReCRoGeometry, T: np.ndarray, brs: list[tuple[int, int]], ref: np.ndarray
    ) -> IKSolutions:
        flat = T.reshape(-1, 4, 4)
        per_branch: list[list[np.ndarray]] = [[] for _ in brs]
        for Ti in flat:
            regions = {(r.sigma1, r.sigma2): r for r in self.feasible_region(g, Ti, SEED_SAMPLES, 0)}
            for k, br in enumerate(brs):
                per_branch[k].append(self._resolve_one(g, Ti, br, regions[br].points, ref))
        sols = []
        for k, br in enumerate(brs):
            v = np.array(per_branch[k]).reshape(*T.shape[:-2], -1)
            phi2 = v[..., 4] if v.shape[-1] == 5 else None
            sols.append(
                K.inverse(
                    g.g, T, v[..., 0], v[..., 1], v[..., 2], v[..., 3], float(br[0]), float(br[1]), phi2
                )
            )
        return self._pack(g, sols, brs)

    def _resolve_one(
        self, g: HyReCRoGeometry, T: np.ndarray, br: tuple[int, int], pts: np.ndarray, ref: np.ndarray
    ) -> np.ndarray:
        """Decision (phi1B, yB, y1A, y1B[, phi2B]) of the posture closest to ``ref``."""
        case2 = br[0] == 0
        s1, s2 = float(br[0]), float(br[1])
        pm = K.phi_limit(g.g)
        # the reference's own decision variables are a natural start when it reaches T
        fr = K.forward(g.g, ref)
        ir = np.real(fr.intermediate)
        start = [ir[4], ir[9], ir[1], ir[5]] + ([ir[6]] if case2 else [])
        if len(pts):
            full = K.posture_at(g.g, T, pts, s1, s2)
            d = np.abs(np.real(full.joints) - ref)
            d[:, 8:] = np.abs(np.angle(np.exp(1j * d[:, 8:])))
            best = pts[np.argmin(np.sum(d**2, axis=-1))]
            it = K.posture_at(g.g, T, best[None], s1, s2)
            seed = [
                best[0],
                best[-1],
                float(np.real(it.intermediate[0, 1])),
                float(np.real(it.intermediate[0, 5])),
            ]
            if case2:
                seed.append(best[1])
            cand = [np.array(seed), np.array(start)]
        else:
            cand = [np.array(start)]

        def resid(v: np.ndarray) -> np.ndarray:
            inv = K.inverse(g.g, T, v[0], v[1], v[2], v[3], s1, s2, v[4] if case2 else None)
            q = inv.joints
            dq = np.real(q) - ref
            dq[8:] = np.angle(np.exp(1j * dq[8:]))
            return np.concatenate([dq, 10 * np.imag(q)])

        lo = [-pm, -np.inf, -np.inf, -np.inf] + ([-pm] if case2 else [])
        hi = [pm, np.inf, np.inf, np.inf] + ([pm] if case2 else [])
        # one local solve, from the candidate that starts closer to the reference
        starts = [np.clip(c0, np.array(lo) + 1e-12, np.array(hi) - 1e-12) for c0 in cand]
        c0 = min(starts, key=lambda v: float(np.sum(resid(v) ** 2)))
        r = least_squares(resid, c0, bounds=(lo, hi), xtol=1e-14, ftol=1e-14, gtol=1e-14)
        return r.x

    def singularities(self, g: HyReCRoGeometry, **options: Any) -> list[SingularityCurve]:
        """Parallel singularities of each module: det J_pose = 0 (3.23) of the symmetric
        2RPR-PR (a1 = -a2 = b, b1 = b2 = p, :func:`kinematics.rprpr.singularity_branches`),
        mapped to the lengths by (5.37)-(5.38) with the other modules at :meth:`home`.
        Option ``samples`` (int, 16..20000, default 721): phi samples over [-pi, pi]."""
        samples = int_option(options, {"samples"}, "samples", 721, 16, 20000)
        home = self.home(g)
        curves = []
        for branch in rprpr.singularity_branches((g.b, -g.b, g.p, g.p), samples):
            lr = K.module_inverse(g.b, g.p, branch[:, 0], branch[:, 1])
            for k, label in enumerate(("1A", "2A", "1B", "2B")):
                q = np.tile(home, (len(branch), 1))
                q[:, 2 * k], q[:, 2 * k + 1] = lr[:, 0], lr[:, 1]
                x = np.real(K.forward(g.g, q).T_B_A).reshape(-1, 16)
                curves.append(
                    SingularityCurve("parallel", q, x, label=f"module {label}: det J_pose = 0 (3.23)")
                )
        return curves

    def collides(self, g: HyReCRoGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """bool ``(*batch,)``: legs interfering (cuboids of 6.5/7.4.2.1, python-fcl)."""
        from kinematics.hyrecro import collision as C

        q = np.real(np.asarray(q))
        f = K.forward(g.g, q.reshape(-1, 10))
        out = np.ones(f.real.shape, dtype=bool)
        ok = f.real
        if ok.any():
            out[ok] = C.postures_collide(g.g, np.real(f.intermediate[ok]), q.reshape(-1, 10)[ok, 8:])
        return out.reshape(q.shape[:-1])

    # -- workspaces (thesis 6.2, 6.5; maps in kinematics.hyrecro.workspace) ---------------

    def workspace_problem(self, g: HyReCRoGeometry, spec: Any) -> Any:
        """Actuated (6.5) or intermediate (6.2) coordinates; constant orientation Rz(pi/2)
        by solving q_dep (6.5.2.2) or by the inequalities (6.16): robots/_hyrecro_workspace.py."""
        from robots import _hyrecro_workspace

        return _hyrecro_workspace.problem(self, g, spec)

    # -- scene ------------------------------------------------------------------------

    def frames(self, g: HyReCRoGeometry, q: np.ndarray) -> dict[str, np.ndarray]:
        """Frames of one real posture in the frame of foot A (see :func:`K.leg_frames`)."""
        q = np.asarray(q, dtype=float)
        key = ("frames", tuple(map(float, g.g)), q.tobytes()) if q.ndim == 1 else None
        out = _MEMO.get(key) if key is not None else None
        if out is None:
            f = _forward(g.g, q)
            fr = K.leg_frames(g.g, np.real(f.intermediate), np.real(q[8:]))
            out = {k: np.real(v) for k, v in fr.items()}
            if key is not None:
                for v in out.values():
                    v.setflags(write=False)
                _remember(key, out)
        return dict(out)

    def scene(self, g: HyReCRoGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        """Feet, core links, the eight actuators, module-2 platforms and hip in frame A.

        Actuator joints (checked against the lengths in the tests): module 1 of leg j joins
        (-+b, 0) on the core link (frame F_j) to (-+p, 0) on the foot (r, l); module 2 joins
        (+-b, -h) on F_j to (+-p, 0) on G_j (r, l). Module 1 is drawn at z = +0.3 p and
        module 2 at z = -0.3 p (they lie on opposite sides of Pi_j, fig. 5.1a).
        """
        from kinematics.hyrecro import collision as C

        fr = self.frames(g, q)
        b, p, h, t = g.b, g.p, g.h, g.t
        d = C.box_dimensions(g.g)
        r = 0.08 * p
        zs = 0.3 * p

        def pt(T: np.ndarray, v: tuple[float, float, float]) -> tuple[float, float, float]:
            return vec3(T[:3, :3] @ np.array(v) + T[:3, 3])

        def quat(T: np.ndarray) -> tuple[float, float, float, float]:
            w, x, y, z = (float(v) for v in _wxyz(T[:3, :3]))
            return w, x, y, z

        prims: list[Primitive] = []
        for j in ("A", "B"):
            F, foot, G = fr[f"F_{j}"], fr[j], fr[f"G_{j}"]
            fy = 0.5 * (d.gap + d.foot_height)
            prims.append(
                Box(
                    f"foot_{j}",
                    pt(foot, (0.0, fy, 0.0)),
                    (2 * d.foot_half_x, d.foot_height - d.gap, 2 * d.foot_half_z),
                    quat(foot),
                    role="foot",
                )
            )
            prims.append(Segment(f"core_{j}", pt(F, (0, 0, 0)), pt(F, (0, -h, 0)), 1.5 * r, "link"))
            prims.append(Segment(f"core_bar1_{j}", pt(F, (-b, 0, zs)), pt(F, (b, 0, zs)), r, "link"))
            prims.append(Segment(f"core_bar2_{j}", pt(F, (-b, -h, -zs)), pt(F, (b, -h, -zs)), r, "link"))
            prims.append(
                Segment(f"platform2_{j}", pt(G, (-p, 0, -zs)), pt(G, (p, 0, -zs)), 1.5 * r, "platform")
            )
            prims.append(Segment(f"r1{j}", pt(F, (-b, 0, zs)), pt(foot, (-p, 0, zs)), r, "actuator"))
            prims.append(Segment(f"l1{j}", pt(F, (b, 0, zs)), pt(foot, (p, 0, zs)), r, "actuator"))
            prims.append(Segment(f"r2{j}", pt(F, (b, -h, -zs)), pt(G, (p, 0, -zs)), r, "actuator"))
            prims.append(Segment(f"l2{j}", pt(F, (-b, -h, -zs)), pt(G, (-p, 0, -zs)), r, "actuator"))
            for k, v in enumerate(((-p, 0, zs), (p, 0, zs))):
                prims.append(Sphere(f"foot_joint{k}_{j}", pt(foot, v), 1.4 * r))
            for k, v in enumerate(((-p, 0, -zs), (p, 0, -zs))):
                prims.append(Sphere(f"platform_joint{k}_{j}", pt(G, v), 1.4 * r))
        HA = fr["H_A"]
        prims.append(
            Box(
                "hip",
                pt(HA, (0.5 * t, 0.5 * d.hip_height, 0.0)),
                (t + 2 * d.hip_margin, d.hip_height, 2 * d.hip_half_z),
                quat(HA),
                role="platform",
            )
        )
        return prims

    def collision_boxes(self, g: HyReCRoGeometry, q: np.ndarray) -> list[Box]:
        """The collision cuboids of posture ``q`` in frame A, as scene boxes."""
        cub = self._cuboids(g, q)
        return [
            Box(f"collision_{c.name}", vec3(c.T[:3, 3]), vec3(c.size), tuple(_wxyz(c.T[:3, :3])), role="link")
            for c in cub
        ]

    # -- data for the lab (no maths there) ----------------------------------------------

    def _cuboids(self, g: HyReCRoGeometry, q: np.ndarray) -> list[Any]:
        """The collision cuboids (7.4.1) of one posture in frame A, kept with its chain FK
        (the self and the structure checks of a slider move share them)."""
        from kinematics.hyrecro import collision as C

        q = np.asarray(q, dtype=float)
        key = ("cuboids", tuple(map(float, g.g)), q.tobytes())
        cub = _MEMO.get(key)
        if cub is None:
            f = _forward(g.g, q)
            cub = _remember(key, tuple(C.robot_cuboids(g.g, self.frames(g, q), np.real(f.intermediate))))
        return list(cub)

    def self_collisions(self, g: HyReCRoGeometry, q: np.ndarray) -> list[tuple[str, str]]:
        from kinematics.hyrecro import collision as C

        return C.self_collisions(self._cuboids(g, q))

    def structure_collisions(
        self, g: HyReCRoGeometry, q: np.ndarray, s: Structure, T_world_A: np.ndarray
    ) -> list[tuple[str, str]]:
        from kinematics.hyrecro import collision as C

        cub = C.transformed(T_world_A, self._cuboids(g, q))
        return C.structure_collisions(cub, beam_cuboids(s))

    def world_feet(
        self, g: HyReCRoGeometry, q: np.ndarray, fixed: str, T_world_fixed: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(T_world_A, T_world_B) with foot ``fixed`` ("A"/"B") held at ``T_world_fixed``."""
        T = np.real(_forward(g.g, q).T_B_A)
        if fixed == "A":
            return T_world_fixed.copy(), T_world_fixed @ T
        if fixed == "B":
            return T_world_fixed @ K.invert_transform(T), T_world_fixed.copy()
        raise FieldError("fixed_foot", "must be 'A' or 'B'")

    def target_T_B_A(self, fixed: str, T_world_fixed: np.ndarray, T_world_free: np.ndarray) -> np.ndarray:
        """T_B/A (5.41) for a desired world pose of the free foot (5.5.2)."""
        if fixed == "A":
            return K.invert_transform(T_world_fixed) @ T_world_free
        if fixed == "B":
            return K.invert_transform(T_world_free) @ T_world_fixed
        raise FieldError("fixed_foot", "must be 'A' or 'B'")

    def support(
        self, s: Structure, T_world_foot: np.ndarray, tol: float, angle_tol: float = 0.05
    ) -> str | None:
        """Name of the beam face the foot's sole lies on within ``tol`` (and its +Y within
        ``angle_tol`` rad of the face normal), else None: feet attach only there (5.5.1)."""
        from kinematics.hyrecro import collision as C

        return C.support_face(beam_cuboids(s), T_world_foot, tol, angle_tol)

    def feasible_region(
        self, g: HyReCRoGeometry, T: np.ndarray, samples: int, seed: int
    ) -> list[K.FeasibleRegion]:
        return K.feasible_region(g.g, T, samples, np.random.default_rng(seed))

    def feasible_region_collision_free(
        self,
        g: HyReCRoGeometry,
        T: np.ndarray,
        samples: int,
        seed: int,
        s: Structure | None = None,
        T_world_A: np.ndarray | None = None,
    ) -> list[K.FeasibleRegion]:
        """R_f keeping only postures (y_1A, y_1B at the bottom of their ranges, as the
        simulator of 5.5.2) whose legs do not interfere and, with ``s``, that stay out of the
        beams (7.4.1-7.4.2)."""
        from kinematics.hyrecro import collision as C

        beams = beam_cuboids(s) if s is not None else ()
        out = []
        for reg in self.feasible_region(g, T, samples, seed):
            checkpoint()  # the collision checks are the slow part: a caller may stop here
            pts = reg.points
            if len(pts):
                full = K.posture_at(g.g, T, pts, float(reg.sigma1), float(reg.sigma2))
                bad = C.postures_collide(
                    g.g, np.real(full.intermediate), np.real(full.joints[:, 8:]), beams, T_world_A
                )
                pts = pts[~bad]
            out.append(K.FeasibleRegion(reg.sigma1, reg.sigma2, pts, reg.samples))
        return out

    def posture_at(
        self, g: HyReCRoGeometry, T: np.ndarray, point: np.ndarray, branch: tuple[int, int]
    ) -> K.Inverse:
        """The posture of an R_f point (y_1A, y_1B at the bottom of their ranges)."""
        return K.posture_at(g.g, T, np.asarray(point, dtype=float)[None], float(branch[0]), float(branch[1]))

    def psik(self, g: HyReCRoGeometry, fixed: str, mu: float, omega: float, y1: float, y2: float) -> K.PSIK:
        """PSIK posture (5.20)-(5.29) with foot ``fixed`` on the structure."""
        if fixed not in ("A", "B"):
            raise FieldError("fixed_foot", "must be 'A' or 'B'")
        return K.psik(g.g, fixed, mu, omega, y1, y2)

    def module_states(self, g: HyReCRoGeometry, q: np.ndarray) -> np.ndarray:
        """(phi_ij, y_ij) of modules 1A, 2A, 1B, 2B at joints ``q``: ``(4, 2)``."""
        it = np.real(_forward(g.g, q).intermediate)
        return it[:8].reshape(4, 2)

    @staticmethod
    def world_pose(position: np.ndarray, euler_zxz: np.ndarray) -> np.ndarray:
        """T (4, 4) from a position and Z1 X2 Z3 Euler angles (5.5.2)."""
        T = np.eye(4)
        T[:3, :3] = K.euler_zxz_matrix(np.asarray(euler_zxz, dtype=float))
        T[:3, 3] = position
        return T

    @staticmethod
    def euler_of(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position, Z1 X2 Z3 angles) of a transform (5.5.2)."""
        return np.asarray(T)[:3, 3].copy(), K.euler_zxz_from_matrix(np.asarray(T)[:3, :3])

    def psik_workspace(self, g: HyReCRoGeometry, samples: int, seed: int) -> np.ndarray:
        return K.psik_workspace(g.g, samples, np.random.default_rng(seed))[0]

    def module_workspace(self, g: HyReCRoGeometry) -> np.ndarray:
        return K.module_workspace_outline(g.g)

    # -- REST verbs -------------------------------------------------------------------

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {
            "psik": self._verb_psik,
            "feasible-region": self._verb_feasible_region,
            "psik-workspace": self._verb_psik_workspace,
            "module-workspace": self._verb_module_workspace,
        }

    def _verb_psik(self, g: HyReCRoGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """PSIK (5.20)-(5.29): {fixed_foot, mu, omega, y1, y2} -> joints, feasible."""
        _reject_unknown(body, {"fixed_foot", "mu", "omega", "y1", "y2"})
        if "fixed_foot" not in body:
            raise FieldError("fixed_foot", "missing ('A' or 'B')")
        foot = body["fixed_foot"]
        if foot not in ("A", "B"):
            raise FieldError("fixed_foot", "must be 'A' or 'B'")
        vals = {}
        for n in ("mu", "omega", "y1", "y2"):
            if n not in body:
                raise FieldError(n, "missing")
            vals[n] = _number(body[n], n, angle=n == "omega")
        s = K.psik(g.g, foot, vals["mu"], vals["omega"], vals["y1"], vals["y2"])
        T_kj = K.psik_pose(g.g, vals["mu"], vals["omega"])
        T_B_A = T_kj if foot == "A" else K.invert_transform(T_kj)
        out: dict[str, Any] = {
            "real": bool(s.real),
            "feasible": bool(s.feasible),
            "phi1": float(s.phi1),
            "phi2": float(s.phi2),
            "pose": {"T": T_B_A.tolist()},
        }
        if s.real:
            out["joints"] = self.joints_dict(s.joints)
        else:
            out["joints"] = None
            out["reason"] = "|sin(phi2)| > 1 in (5.24): no planar symmetric posture"
        return out

    def _verb_feasible_region(self, g: HyReCRoGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Algorithm 1 for every branch: {pose: {T}, samples, seed, collisions?}."""
        _reject_unknown(body, {"pose", "samples", "seed", "collisions"})
        if "pose" not in body:
            raise FieldError("pose", "missing")
        x = self.parse_pose(body["pose"])
        if x.ndim != 1:
            raise FieldError("pose.T", "must be one 4x4 matrix")
        samples = body.get("samples", 50_000)
        if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
            raise FieldError("samples", f"must be an integer in [1, {MAX_SAMPLES}]")
        seed = body.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise FieldError("seed", f"must be an integer in [0, {MAX_SEED}]")
        collisions = _bool(body.get("collisions", False), "collisions")
        T = x.reshape(4, 4)
        regs = (
            self.feasible_region_collision_free(g, T, samples, seed)
            if collisions
            else self.feasible_region(g, T, samples, seed)
        )
        case2 = bool(K.is_case2(T))
        pm = K.phi_limit(g.g)
        return {
            "case": 2 if case2 else 1,
            "axes": ["phi1B", "phi2B", "yB"] if case2 else ["phi1B", "yB"],
            "samples": samples,
            "phi_range": [-pm, pm],
            "branches": [
                {"sigma1": r.sigma1 if r.sigma1 else None, "sigma2": r.sigma2, "points": r.points.tolist()}
                for r in regs
            ],
        }

    def _verb_psik_workspace(self, g: HyReCRoGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Monte Carlo PSIK workspace (5.3.2, fig. 5.6): {samples, seed} -> (omega, mu) points."""
        _reject_unknown(body, {"samples", "seed"})
        samples = body.get("samples", 20_000)
        if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
            raise FieldError("samples", f"must be an integer in [1, {MAX_SAMPLES}]")
        seed = body.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
            raise FieldError("seed", f"must be an integer in [0, {MAX_SEED}]")
        return {"axes": ["omega", "mu"], "points": self.psik_workspace(g, samples, seed).tolist()}

    def _verb_module_workspace(self, g: HyReCRoGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """Outline of WS_pm (5.39, fig. 5.10) in the (phi, y) plane."""
        _reject_unknown(body, set())
        pm = K.phi_limit(g.g)
        return {"phi_range": [-pm, pm], "outline": self.module_workspace(g).tolist()}
