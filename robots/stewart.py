"""Stewart-Gough platform, 6-UPS (thesis 4.3.1, fig. 4.3h; 7.3.1, fig. 7.8), kind ``stewart``.

Maths in :mod:`kinematics.stewart` (IK, complete FK by homotopy, tracking, Jacobians,
singularity slices) and :mod:`kinematics.stewart_collision` (python-fcl cylinders); this
module holds the geometry, presets, limits, JSON mapping, scene and the lab's data.

Joints ``(rho1..rho6)``: leg lengths (m). Pose ``(x, y, z, alpha, beta, gamma)``: the origin
P of the platform frame Sigma in the base frame W (m) and the XYZ Euler angles (rad),
R = Rx(alpha) Ry(beta) Rz(gamma) (eq. 7.9).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kinematics import FieldError, check_batch, check_positive
from kinematics import stewart as K
from kinematics import stewart_collision as C
from kinematics.rotations import matrix_to_wxyz, wxyz_to_matrix
from kinematics.tracking import ModeTrack
from robots._base import (
    MAX_BATCH,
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
    option_pair,
    vec3,
)
from robots._contracts import ModeTracking, WorkspaceSlice
from robots._params import param

Points = tuple[tuple[float, float, float], ...]


def _ring(radius: float, degrees: list[float], z: float) -> Points:
    t = np.deg2rad(degrees)
    return tuple((float(radius * np.cos(a)), float(radius * np.sin(a)), float(z)) for a in t)


def _points(value: Any, name: str) -> Points:
    """A 6 x 3 finite array as a tuple of 3-tuples; FieldError naming ``geometry.<name>``."""
    arr = check_batch(value, 3, f"geometry.{name}")
    if arr.shape != (6, 3):
        raise FieldError(f"geometry.{name}", f"must be 6 x 3 (six [x, y, z] points), got {arr.shape}")
    return tuple((float(p[0]), float(p[1]), float(p[2])) for p in arr)


#: Table 7.2: the double-ring design (a_j at radii 0.6 / 0.36, b_j at 0.34 / 0.17, z = +-0.05).
_DOUBLE_RING_A = tuple(
    p for ang in (0.0, 120.0, -120.0) for p in (_ring(0.6, [ang], 0.05)[0], _ring(0.36, [ang], 0.05)[0])
)
_DOUBLE_RING_B = tuple(
    p
    for outer, inner in ((0.0, 180.0), (120.0, 300.0), (-120.0, -300.0))
    for p in (_ring(0.34, [outer], -0.05)[0], _ring(0.17, [inner], -0.05)[0])
)


@dataclass(frozen=True)
class StewartGeometry:
    """Design of fig. 7.8 (metres).

    a: the six universal-joint centres A_j in the base frame W, 6 x [x, y, z].
    b: the six spherical-joint centres B_j in the platform frame Sigma, 6 x [x, y, z].
    rho_min, rho_max: leg-length limits (thesis 7.3.1: 0.55 and 1).
    Default: the double-ring design of table 7.2.
    """

    a: Points = param(_DOUBLE_RING_A, "m", "universal-joint centre A_j, base frame W [x, y, z]")
    b: Points = param(_DOUBLE_RING_B, "m", "spherical-joint centre B_j, platform frame Σ [x, y, z]")
    rho_min: float = param(0.55, "m", "shortest leg length rho_j (lower joint limit)")
    rho_max: float = param(1.0, "m", "longest leg length rho_j (upper joint limit)")

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _points(self.a, "a"))
        object.__setattr__(self, "b", _points(self.b, "b"))
        lo = check_positive(self.rho_min, "geometry.rho_min")
        hi = check_positive(self.rho_max, "geometry.rho_max")
        if hi <= lo:
            raise FieldError("geometry.rho_max", "must be greater than rho_min")
        A, B = np.array(self.a), np.array(self.b)
        if np.linalg.matrix_rank(A - A.mean(axis=0), tol=1e-9) < 1:
            raise FieldError("geometry.a", "the six base joints coincide")
        if np.linalg.matrix_rank(B - B.mean(axis=0), tol=1e-9) < 1:
            raise FieldError("geometry.b", "the six platform joints coincide")

    @property
    def A(self) -> np.ndarray:
        return np.array(self.a)

    @property
    def B(self) -> np.ndarray:
        return np.array(self.b)


POSE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma")
#: Warm starts: joints within this (max |d rho|, m) of a recent solve of the same design;
#: recent solves kept per design, and designs kept.
WARM_RADIUS = 0.1
#: Largest FK batch: the complete FK tracks 40 paths per joint vector (~15-30 ms each), so
#: bigger requests are refused (422) instead of running for long.
FK_MAX_BATCH = 256
#: The joint-space singularity slice is seeded from the real assembly modes at a
#: SLICE_SEED_GRID x SLICE_SEED_GRID grid of the slice plane (and at its given point).
SLICE_SEED_GRID = 3
WARM_KEEP = 4
WARM_DESIGNS = 8


class Stewart(Robot[StewartGeometry], ModeTracking[StewartGeometry]):
    kind = "stewart"
    name = "Stewart platform (6-UPS)"
    #: the 40-path homotopy costs ~15-30 ms per row: a batch stays under ~5 s (fk-track is faster)
    max_fk_batch = 128
    Geometry = StewartGeometry
    presets = {
        "double-ring (table 7.2)": StewartGeometry(),
        # Semi-regular hexagons: base pairs at 0/120/240 +- 10 deg, platform pairs at
        # 60/180/300 -+ 50 deg, legs pairing them. Not architecturally singular (the two
        # hexagons are not projectively equivalent), but not general either: planar and
        # symmetric, it has 28 finite assembly modes (the other 12 of the 40 paths go to
        # infinity; tests/robots/test_spatial.py checks the count).
        "symmetric 6-6": StewartGeometry(
            a=_ring(0.5, [-10, 10, 110, 130, 230, 250], 0.05),
            b=_ring(0.3, [-50, 50, 70, 170, 190, 290], -0.05),
            rho_min=0.45,
            rho_max=0.95,
        ),
        # 6-3: the platform joints are pairwise coincident (16 complex assembly modes).
        "6-3": StewartGeometry(
            a=_ring(0.5, [-10, 10, 110, 130, 230, 250], 0.05),
            b=_ring(0.3, [0, 0, 120, 120, 240, 240], -0.05),
            rho_min=0.45,
            rho_max=0.95,
        ),
    }
    joint_names = ("rho1", "rho2", "rho3", "rho4", "rho5", "rho6")
    pose_specs = (
        PoseSpec("x", False, "m"),
        PoseSpec("y", False, "m"),
        PoseSpec("z", False, "m"),
        PoseSpec("alpha", True, "rad"),
        PoseSpec("beta", True, "rad"),
        PoseSpec("gamma", True, "rad"),
    )
    complex_coordinate = "gamma"
    planar = False
    length_unit = "m"

    def joint_specs(self, g: StewartGeometry) -> tuple[JointSpec, ...]:
        return tuple(JointSpec(n, g.rho_min, g.rho_max, "m") for n in self.joint_names)

    def home_pose(self, g: StewartGeometry) -> np.ndarray:
        """A collision-free pose with every leg inside its limits: the platform centred
        above the base, turned by gamma so that the inner legs of the double ring do not
        cross, at the height where the mean leg length is mid-range."""
        lo, hi = g.rho_min, g.rho_max
        z = np.linspace(0.2, 1.5, 131)
        for gamma in (0.0, 0.5, -0.5, 1.0, -1.0):
            X = np.zeros((len(z), 6))
            X[:, 2], X[:, 5] = z, gamma
            rho = K.inverse(g.A, g.B, X)
            ok = np.all((rho >= lo) & (rho <= hi), axis=-1)
            score = np.where(ok, np.abs(rho.mean(axis=-1) - 0.5 * (lo + hi)), np.inf)
            for i in np.argsort(score)[: int(ok.sum())]:
                if not C.collides(g.A, g.B, X[i]):
                    return X[i]
        return np.array([0.0, 0.0, 0.5 * (lo + hi), 0.0, 0.0, 0.0])

    def home(self, g: StewartGeometry) -> np.ndarray:
        return K.inverse(g.A, g.B, self.home_pose(g))

    # -- maths ------------------------------------------------------------------------

    def __init__(self) -> None:
        #: recent complete solves per design, reused as warm starts (a cache: the result is
        #: the same complete solution set, only faster; see :func:`kinematics.stewart.forward`)
        self._recent: dict[StewartGeometry, list[K.WarmStart]] = {}
        self._recent_lock = threading.Lock()

    def fk(self, g: StewartGeometry, q: np.ndarray) -> FKSolutions:
        """Every assembly mode (40 complex for a general design) by parameter homotopy,
        without a starting guess; ``extra``: success, iterations, residual, condition
        number and at_infinity per solution (:class:`kinematics.stewart.StewartForward`).

        A single joint vector within ``WARM_RADIUS`` of a recent solve of the same design
        continues that solve's complete solution set (~3-5 ms instead of ~15-30 ms, checked:
        every path arrives, none coincide, the set is closed under conjugation) -- the lab's
        sliders."""
        q = np.asarray(q, dtype=float)
        if q.ndim > 1 and int(np.prod(q.shape[:-1])) > FK_MAX_BATCH:
            raise FieldError("joints", f"batch larger than {FK_MAX_BATCH} (the complete FK is a homotopy)")
        neg = np.flatnonzero(np.any(q.reshape(-1, 6) < 0, axis=0))
        if len(neg):
            raise FieldError(f"joints.{self.joint_names[neg[0]]}", "leg lengths must be >= 0")
        warm = self._nearest_solve(g, q) if q.shape == (6,) else None
        f = K.forward(g.A, g.B, q, warm)
        if q.shape == (6,):
            self._remember(g, K.WarmStart(q.copy(), f.soma, f.success))
        return FKSolutions(
            pose=f.pose,
            real=f.real,
            multiplicity=f.multiplicity,
            extra={
                "success": f.success,
                "iterations": f.iterations,
                "residual": f.residual,
                "condition": f.condition,
                "at_infinity": f.at_infinity,
            },
        )

    def _nearest_solve(self, g: StewartGeometry, q: np.ndarray) -> K.WarmStart | None:
        with self._recent_lock:
            recent = list(self._recent.get(g, ()))
        if not recent:
            return None
        d = [float(np.max(np.abs(w.rho - q))) for w in recent]
        i = int(np.argmin(d))
        return recent[i] if d[i] <= WARM_RADIUS else None

    def _remember(self, g: StewartGeometry, w: K.WarmStart) -> None:
        with self._recent_lock:
            lst = self._recent.pop(g, [])
            lst = [*lst[-(WARM_KEEP - 1) :], w]
            self._recent[g] = lst
            while len(self._recent) > WARM_DESIGNS:
                self._recent.pop(next(iter(self._recent)))

    def fk_track(self, g: StewartGeometry, q: np.ndarray, previous: np.ndarray) -> K.TrackedPose:
        """Continue the assembly mode of pose ``previous (*batch, 6)`` to joints ``q`` (~1 ms)."""
        return K.forward_tracking(g.A, g.B, np.asarray(q, dtype=float), np.asarray(previous, dtype=float))

    def track_mode(self, g: StewartGeometry, previous: np.ndarray, q: np.ndarray) -> ModeTrack:
        """The real assembly mode at pose ``previous (6,)`` continued to joints ``q (6,)``,
        checked to be the same mode (:func:`kinematics.stewart.track_mode`, ~0.2-0.5 ms):
        the lab's slider path."""
        return K.track_mode(g.A, g.B, np.real(np.asarray(previous)), np.asarray(q, dtype=float))

    def ik(self, g: StewartGeometry, x: np.ndarray) -> IKSolutions:
        """The single working mode rho_j = |R b_j + p - a_j| (7.10); ``extra["collision"]``:
        some pair of links intersects (python-fcl, 7.3.1)."""
        x = np.asarray(x, dtype=float)
        q = K.inverse(g.A, g.B, x)[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
            extra={"collision": C.collides(g.A, g.B, x)[..., None]},
        )

    def workspace_ik(self, g: StewartGeometry, x: np.ndarray) -> IKSolutions:
        """:meth:`ik` without the collision extra (the maps check collisions only where the
        legs are within their limits)."""
        q = K.inverse(g.A, g.B, np.asarray(x, dtype=float))[..., None, :]
        return IKSolutions(
            joints=q.astype(complex),
            real=np.ones(q.shape[:-1], dtype=bool),
            within_limits=self.within_limits(g, q),
        )

    def collides(self, g: StewartGeometry, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        return C.collides(g.A, g.B, np.real(x))

    def workspace_map(
        self,
        g: StewartGeometry,
        q: np.ndarray,
        orientation: Mapping[str, float] | None = None,
        tolerance: float = 0.01,
        collisions: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint sampling through the complete FK costs ~20 ms per sample here, so the
        Stewart workspaces are computed from poses: use ``constraint="solve"`` (IK) or
        :meth:`workspace_slice`."""
        raise FieldError(
            "constraint",
            'the Stewart FK is a 40-path homotopy (~20 ms per sample): use "solve" (IK-based)',
        )

    def colliding_links(self, g: StewartGeometry, x: np.ndarray) -> list[tuple[str, str]]:
        """Names of the intersecting link pairs at the real pose ``x (6,)``."""
        return [(C.LINKS[i], C.LINKS[k]) for i, k in C.colliding_pairs(g.A, g.B, np.real(x))]

    def det_jpose(self, g: StewartGeometry, x: np.ndarray) -> np.ndarray:
        return K.det_jpose(g.A, g.B, np.real(x))

    def solution_extra(self, extra: Mapping[str, np.ndarray], index: tuple) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if "success" in extra:
            out["success"] = bool(extra["success"][index])
            out["iterations"] = int(extra["iterations"][index])
            out["residual"] = float(min(extra["residual"][index], 1e300))
        if "condition" in extra:
            out["condition"] = float(min(extra["condition"][index], 1e300))
            out["at_infinity"] = bool(extra["at_infinity"][index])
        if "collision" in extra:
            out["collision"] = bool(extra["collision"][index])
        return out

    def singularities(self, g: StewartGeometry, **options: Any) -> list[SingularityCurve]:
        """Planar slices of the parallel-singularity locus (det J_pose = 0).

        Options: ``slice``: ``"pose"`` (default) or ``"joints"``; ``axes``: two pose names
        (default ``["y", "z"]``) or two joint names (default ``["rho1", "rho2"]``); ``at``:
        the fixed coordinates, a pose object (default x = 0.3, alpha = 0.63, rest 0: the
        slice of thesis 7.3.1) or a joints object (default :meth:`home`); ``lo``, ``hi``:
        the ranges of the two axes (default y in [-1, 1], z in [0.05, 1.2], which contains
        the task box T of 7.3.1 -- itself free of singularities for the double ring -- or
        [rho_min, rho_max]); ``samples`` (pose slice grid, 16..400,
        default 100). The joint slice traces the curves reachable from every real assembly
        mode at ``at`` and at a :data:`SLICE_SEED_GRID` x :data:`SLICE_SEED_GRID` grid of
        the slice plane (one batched complete FK; pseudo-arclength continuation, see
        :func:`kinematics.stewart.singularity_slice_joints`).
        """
        allowed = {"slice", "axes", "at", "lo", "hi", "samples"}
        unknown = sorted(set(options) - allowed)
        if unknown:
            raise FieldError(unknown[0], f"unknown option; expected one of {sorted(allowed)}")
        kind = options.get("slice", "pose")
        if kind not in ("pose", "joints"):
            raise FieldError("slice", 'must be "pose" or "joints"')
        samples = options.get("samples", 100)
        if isinstance(samples, bool) or not isinstance(samples, int) or not 16 <= samples <= 400:
            raise FieldError("samples", "must be an integer in [16, 400]")
        if kind == "pose":
            axes = self._axes(options.get("axes", ["y", "z"]), self.pose_names)
            at = options.get("at")
            x0 = np.array([0.3, 0.0, 0.6, 0.63, 0.0, 0.0]) if at is None else self._full(at, self.pose_names)
            lo = option_pair(options.get("lo", [-1.0, 0.05]), "lo")
            hi = option_pair(options.get("hi", [1.0, 1.2]), "hi")
            lines = K.singularity_slice_pose(g.A, g.B, x0, axes, lo, hi, samples)
        else:
            axes = self._axes(options.get("axes", ["rho1", "rho2"]), self.joint_names)
            at = options.get("at")
            q0 = self.home(g) if at is None else self._full(at, self.joint_names)
            lo = option_pair(options.get("lo", [g.rho_min, g.rho_min]), "lo")
            hi = option_pair(options.get("hi", [g.rho_max, g.rho_max]), "hi")
            seeds = self._slice_seeds(g, q0, axes, lo, hi)
            lines = K.singularity_slice_joints(g.A, g.B, q0, axes, seeds, min(lo), max(hi))
        return [
            SingularityCurve("parallel", K.inverse(g.A, g.B, ln), ln, label=f"det J_pose = 0 ({kind} slice)")
            for ln in lines
        ]

    @staticmethod
    def _slice_seeds(
        g: StewartGeometry,
        q0: np.ndarray,
        axes: tuple[int, int],
        lo: tuple[float, float],
        hi: tuple[float, float],
    ) -> np.ndarray:
        """Real assembly modes ``(k, 6)`` at ``q0`` and at a grid of the joint slice plane (the
        legs ``axes`` over ``[lo, hi]``): every real mode of those points, ``q0``'s first."""
        t = (np.arange(SLICE_SEED_GRID) + 0.5) / SLICE_SEED_GRID
        U, V = np.meshgrid(lo[0] + t * (hi[0] - lo[0]), lo[1] + t * (hi[1] - lo[1]), indexing="ij")
        Q = np.repeat(q0[None], U.size + 1, axis=0)
        Q[1:, axes[0]], Q[1:, axes[1]] = U.ravel(), V.ravel()
        f = K.forward(g.A, g.B, Q)
        return f.pose[f.real].real

    @staticmethod
    def _axes(value: Any, names: tuple[str, ...]) -> tuple[int, int]:
        if (
            not isinstance(value, list | tuple)
            or len(value) != 2
            or any(v not in names for v in value)
            or value[0] == value[1]
        ):
            raise FieldError("axes", f"must be two different names of {list(names)}")
        return names.index(value[0]), names.index(value[1])

    @staticmethod
    def _full(value: Any, names: tuple[str, ...]) -> np.ndarray:
        if not isinstance(value, Mapping):
            raise FieldError("at", f"must be an object with {list(names)}")
        missing = [n for n in names if n not in value]
        if missing:
            raise FieldError(f"at.{missing[0]}", "missing")
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise FieldError(f"at.{unknown[0]}", f"unknown; expected {list(names)}")
        out = []
        for n in names:
            v = value[n]
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise FieldError(f"at.{n}", "must be a number")
            out.append(float(check_batch(v, None, f"at.{n}")))
        return np.array(out)

    # -- scene ------------------------------------------------------------------------

    def scene(self, g: StewartGeometry, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        x = np.real(np.asarray(x, dtype=complex))
        R = K.euler_matrix(x[3:])
        p = x[:3]
        A = g.A
        B = g.B @ R.T + p
        t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        circle = np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], axis=-1)
        base = C.BASE_RADIUS * circle
        plat = (C.PLATFORM_RADIUS * circle) @ R.T + p
        prims: list[Primitive] = [
            Polygon("base", tuple(vec3(v) for v in base), role="base"),
            Polygon("platform", tuple(vec3(v) for v in plat), role="platform"),
        ]
        for j in range(6):
            prims.append(Segment(f"leg{j + 1}", vec3(A[j]), vec3(B[j]), C.LEG_RADIUS, "actuator"))
            prims.append(Sphere(f"A{j + 1}", vec3(A[j]), 1.4 * C.LEG_RADIUS))
            prims.append(Sphere(f"B{j + 1}", vec3(B[j]), 1.4 * C.LEG_RADIUS))
        prims.append(Segment("tool", vec3(p), vec3(p + 0.15 * R[:, 2]), 0.4 * C.LEG_RADIUS, "tool"))
        return prims

    def ee_frame(self, g: StewartGeometry, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.real(np.asarray(x, dtype=complex))
        return x[:3].copy(), matrix_to_wxyz(K.euler_matrix(x[3:]))

    def pose_from_frame(self, g: StewartGeometry, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        R = wxyz_to_matrix(np.asarray(wxyz, dtype=float))
        return np.concatenate([np.asarray(position, dtype=float), K.euler_from_matrix(R)])

    # -- data for the lab panels (no maths in the GUI) ---------------------------------

    def workspace_slice(
        self,
        g: StewartGeometry,
        pose: np.ndarray,
        axes: tuple[int, int] = (1, 2),
        lo: tuple[float, float] = (-0.41, 0.41),
        hi: tuple[float, float] = (0.15, 0.81),
        samples: int = 60,
        collisions: bool = True,
    ) -> WorkspaceSlice:
        """Constant-orientation workspace slice: the two pose coordinates ``axes`` on a
        ``samples x samples`` grid, the others from ``pose (6,)``. Returns ``u``, ``v``
        (grid axes), ``inside`` (bool ``(samples, samples)``: legs within limits and, with
        ``collisions``, no link pair intersecting), ``colliding`` (within limits but in
        collision) and ``boundary`` (polylines ``(k, 2)`` where a leg reaches a limit)."""
        from kinematics._contour import zero_contours

        if not 4 <= samples <= 120:
            raise FieldError("samples", "must be in [4, 120]")
        i, k = axes
        u = np.linspace(lo[0], hi[0], samples)
        v = np.linspace(lo[1], hi[1], samples)
        U, V = np.meshgrid(u, v, indexing="ij")
        X = np.broadcast_to(np.asarray(pose, dtype=float), (*U.shape, 6)).copy()
        X[..., i], X[..., k] = U, V
        rho = K.inverse(g.A, g.B, X)
        margin = np.min(np.minimum(rho - g.rho_min, g.rho_max - rho), axis=-1)
        within = margin >= 0
        hit = np.zeros_like(within)
        if collisions:
            hit[within] = C.collides(g.A, g.B, X[within])
        return WorkspaceSlice(u, v, within & ~hit, colliding=hit, boundary=zero_contours(margin, u, v))

    def joint_positions_table(self, g: StewartGeometry) -> list[list[float]]:
        """Rows ``[ax, ay, az, bx, by, bz]`` per leg (the lab's editable table)."""
        return [[*a, *b] for a, b in zip(g.a, g.b, strict=True)]

    def geometry_from_table(self, g: StewartGeometry, rows: Any) -> StewartGeometry:
        """Inverse of :meth:`joint_positions_table` (validated; FieldError on bad rows)."""
        arr = check_batch(rows, 6, "geometry.table")
        if arr.shape != (6, 6):
            raise FieldError("geometry.table", "must be 6 rows of [ax, ay, az, bx, by, bz]")
        return self.geometry(
            {"a": arr[:, :3].tolist(), "b": arr[:, 3:].tolist(), "rho_min": g.rho_min, "rho_max": g.rho_max}
        )

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        return {"fk-track": self._verb_track, "collisions": self._verb_collisions}

    def _verb_track(self, g: StewartGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """``{"joints": {...}, "previous": {pose}}`` -> the continued assembly mode."""
        unknown = sorted(set(body) - {"joints", "previous"})
        if unknown:
            raise FieldError(unknown[0], "unknown field; expected joints, previous")
        if "joints" not in body or "previous" not in body:
            raise FieldError("joints" if "joints" not in body else "previous", "missing")
        q = self.parse_joints(body["joints"])
        x0 = self.parse_pose(body["previous"], "previous")
        if q.shape[:-1] != x0.shape[:-1]:
            raise FieldError("previous", "must have the same batch size as joints")
        if q.ndim > 1 and len(q) > MAX_BATCH:
            raise FieldError("joints", f"batch larger than {MAX_BATCH}")
        r = self.fk_track(g, q, x0)

        def one(i: tuple) -> dict[str, Any]:
            return {
                "pose": self.pose_dict(r.pose[i]),
                "success": bool(r.success[i]),
                "iterations": int(r.iterations[i]),
                "residual": float(r.residual[i]),
            }

        if q.ndim == 1:
            return one(())
        return {"batch": [one((b,)) for b in range(len(q))]}

    def _verb_collisions(self, g: StewartGeometry, body: Mapping[str, Any]) -> dict[str, Any]:
        """``{"pose": {...}}`` -> the intersecting link pairs and the pairs checked."""
        unknown = sorted(set(body) - {"pose"})
        if unknown:
            raise FieldError(unknown[0], "unknown field; expected pose")
        if "pose" not in body:
            raise FieldError("pose", "missing")
        x = self.parse_pose(body["pose"])
        if x.ndim != 1:
            raise FieldError("pose", "must be a single pose")
        pairs = C.colliding_pairs(g.A, g.B, x)
        return {
            "collision": bool(pairs),
            "pairs": [[C.LINKS[i], C.LINKS[k]] for i, k in pairs],
            "checked": [[C.LINKS[i], C.LINKS[k]] for i, k in C.checked_pairs(g.A, g.B)],
        }
