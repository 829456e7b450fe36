"""The robot interface every module in ``robots/`` implements (the typed wrapper over
``kinematics/``, like spatialmath's classes over ``spatialmath.base``).

Model vs state (pinocchio's model/data): a :class:`Robot` and its frozen geometry are
immutable; the current joints, chosen assembly mode and view options live in the caller's
session (``app/lab``). Nothing here imports ``app/``.

Conventions (see README "Frames and units"): +Z up, angles in radians, lengths in the units
documented on each geometry dataclass. Arrays are batch-first: joints ``(*batch, n)``, poses
``(*batch, k)``; results keep the batch axes in front.
"""

from __future__ import annotations

import dataclasses
import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Generic, Literal, TypeVar

import numpy as np

from kinematics import FieldError, check_batch, check_int, check_number, check_range, tracking
from robots import _params, _workspace

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from kinematics.workspace import Problem

#: Largest batch the REST API and :meth:`Robot.parse_joints` accept (documented in README).
MAX_BATCH = 100_000

#: Declared range of every number given to a robot, relative to the scale ``s`` of its
#: default design (the largest magnitude among its geometry values): a magnitude at most
#: ``SCALE_CEILING * s`` and, when not zero, at least ``SCALE_FLOOR * s``. A ratio of 1e13
#: between the largest and smallest value keeps even the 12th powers of the sextics finite.
SCALE_CEILING = 1e4
SCALE_FLOOR = 1e-9
#: Declared range of an angle (rad), joint or pose coordinate: ``|angle| <= MAX_ANGLE``.
MAX_ANGLE = 1e3
#: Declared magnitude of a free-standing number option (a slice value, a bound of a grid)
#: where the design gives no tighter range.
MAX_OPTION = 1e6


def option_pair(value: Any, name: str) -> tuple[float, float]:
    """A pair option (a corner of a slice plane): two finite numbers of magnitude at most
    :data:`MAX_OPTION` (the REST model's ``Pair``); FieldError naming ``name`` or its
    element (``lo.1``) otherwise."""
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != 2:
        raise FieldError(name, "must be two numbers")
    a, b = (check_number(v, f"{name}.{i}", -MAX_OPTION, MAX_OPTION) for i, v in enumerate(value))
    return a, b


#: a robot's geometry: a frozen, validated dataclass
G = TypeVar("G", bound="DataclassInstance")


# ----------------------------------------------------------------------------- specs


@dataclass(frozen=True)
class JointSpec:
    """One actuated joint: name (thesis notation), limits and unit ("m", "cm", "rad", "u")."""

    name: str
    min: float
    max: float
    unit: str


@dataclass(frozen=True)
class PoseSpec:
    """One pose coordinate: name (thesis notation), whether it is an angle (tracking
    features, wrapping, declared range) and unit ("rad", the robot's length unit, or "" for
    a dimensionless entry such as a rotation-matrix element)."""

    name: str
    angular: bool
    unit: str


@dataclass(frozen=True)
class FKSolutions:
    """Every FK solution (assembly mode) of a batch, complex ones included.

    ``pose``: complex ``(*batch, m, k)``; ``real``: bool ``(*batch, m)``; ``multiplicity``:
    int ``(*batch, m)`` (1 for a simple solution; 0 where it cannot be detected).
    ``extra``: robot-specific per-solution arrays ``(*batch, m, ...)`` (e.g. HyReCRo's
    intermediate coordinates), serialised by :meth:`Robot.solution_extra`.
    """

    pose: np.ndarray
    real: np.ndarray
    multiplicity: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.pose.shape[-2])

    @staticmethod
    def concatenate(parts: Sequence[FKSolutions]) -> FKSolutions:
        """The solutions of consecutive batches ``(b_i, m, ...)`` as one ``(sum b_i, m, ...)``."""
        return FKSolutions(
            pose=np.concatenate([p.pose for p in parts]),
            real=np.concatenate([p.real for p in parts]),
            multiplicity=np.concatenate([p.multiplicity for p in parts]),
            extra={k: np.concatenate([p.extra[k] for p in parts]) for k in parts[0].extra},
        )


@dataclass(frozen=True)
class IKSolutions:
    """Every IK solution (working mode): ``joints`` complex ``(*batch, w, n)``, ``real`` and
    ``within_limits`` bool ``(*batch, w)``; ``extra`` as in :class:`FKSolutions`."""

    joints: np.ndarray
    real: np.ndarray
    within_limits: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class SingularityCurve:
    """A polyline of singular configurations: ``joints (N, n)`` and ``pose (N, k)``, real."""

    type: Literal["parallel", "serial"]
    joints: np.ndarray
    pose: np.ndarray
    label: str = ""


# ----------------------------------------------------------------------------- scene

Role = Literal["base", "link", "actuator", "platform", "joint", "foot", "structure", "tool"]


@dataclass(frozen=True)
class Segment:
    """A link drawn as a cylinder from ``start`` to ``end`` (3-vectors, robot units)."""

    name: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    role: Role = "link"


@dataclass(frozen=True)
class Sphere:
    """A joint drawn as a ball."""

    name: str
    center: tuple[float, float, float]
    radius: float
    role: Role = "joint"


@dataclass(frozen=True)
class Polygon:
    """A flat platform or base: vertices ``(k, 3)`` in order."""

    name: str
    points: tuple[tuple[float, float, float], ...]
    role: Role = "platform"


@dataclass(frozen=True)
class Box:
    """A box with centre, full side lengths and orientation (quaternion wxyz, viser order)."""

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    role: Role = "structure"


Primitive = Segment | Sphere | Polygon | Box


def vec3(p: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """A real 3-tuple from an array-like (planar points get z = 0)."""
    a = np.asarray(p)
    v = (a.real if a.dtype.kind == "c" else a).tolist()  # drawing runs this per point per move
    if a.shape == (2,):
        return float(v[0]), float(v[1]), 0.0
    return float(v[0]), float(v[1]), float(v[2])


# ----------------------------------------------------------------------------- geometry


def geometry_from_mapping(cls: type[G], values: Mapping[str, Any] | None, base: G) -> G:
    """Build a frozen geometry dataclass from ``base`` updated with ``values``.

    Unknown keys raise :class:`FieldError` naming ``geometry.<key>``; the dataclass's own
    ``__post_init__`` validates values (raising FieldError with the field name).
    """
    if values is None:
        return base
    if not isinstance(values, Mapping):
        raise FieldError("geometry", "must be an object")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise FieldError(f"geometry.{unknown[0]}", f"unknown field; expected one of {sorted(names)}")
    scale = design_scale(base)
    for k, v in values.items():
        _check_scaled(v, f"geometry.{k}", scale)
    merged = {**dataclasses.asdict(base), **values}
    try:
        return cls(**merged)
    except FieldError:
        raise
    except (TypeError, ValueError) as exc:
        raise FieldError("geometry", str(exc)) from None


def _numbers(v: Any) -> list[int | float | np.integer | np.floating]:
    """Every number in a geometry value (a number or nested tuples/lists of numbers)."""
    if isinstance(v, bool):
        return []
    if isinstance(v, int | float | np.integer | np.floating):
        return [v]
    if isinstance(v, tuple | list):
        return [x for item in v for x in _numbers(item)]
    return []


def design_scale(g: DataclassInstance) -> float:
    """Scale of design ``g``: the largest magnitude among its numeric geometry values."""
    mags = [abs(float(x)) for f in dataclasses.fields(g) for x in _numbers(getattr(g, f.name))]
    return max([m for m in mags if np.isfinite(m)], default=1.0) or 1.0


def _check_scaled(v: Any, field: str, scale: float) -> None:
    """FieldError unless every number in ``v`` is finite and at most ``SCALE_CEILING *
    scale`` in magnitude; a single number (a length, an offset) must also be either 0 or at
    least ``SCALE_FLOOR * scale`` (the ratio guard: it may divide). Coordinates inside
    tuples may be tiny (rounding noise around 0 is harmless there)."""
    hi, lo = SCALE_CEILING * scale, SCALE_FLOOR * scale
    for x in _numbers(v):
        try:
            m = abs(float(x))
        except OverflowError:
            raise FieldError(field, "must be finite (too large for a float)") from None
        if not np.isfinite(m):
            raise FieldError(field, "must be finite (no NaN or infinity)")
        if m > hi:
            raise FieldError(
                field, f"magnitude must be at most {hi:.6g} ({SCALE_CEILING:g} x the design scale)"
            )
        if 0 < m < lo and not isinstance(v, list | tuple):
            raise FieldError(
                field, f"must be 0 or of magnitude at least {lo:.6g} ({SCALE_FLOOR:g} x the design scale)"
            )


def scalar_fields(g: DataclassInstance) -> tuple[str, ...]:
    """Names of the numeric (non-bool, non-tuple) fields of geometry ``g``: the ones the lab
    edits one by one and a design sweep can vary (5.3.2, 6.2.1.3). A field declared ``int``
    is a discrete choice (the four-bar's driven angle), not a dimension, and is left out."""
    return tuple(
        f.name
        for f in dataclasses.fields(g)
        if isinstance(getattr(g, f.name), int | float)
        and not isinstance(getattr(g, f.name), bool)
        and f.type not in ("int", int)
    )


def geometry_to_dict(g: DataclassInstance) -> dict[str, Any]:
    """JSON-ready dict of a geometry dataclass (tuples become lists)."""

    def conv(v: Any) -> Any:
        if isinstance(v, tuple | list):
            return [conv(x) for x in v]
        return v

    return {k: conv(v) for k, v in dataclasses.asdict(g).items()}


# ----------------------------------------------------------------------------- robot


class Robot(ABC, Generic[G]):
    """One robot family over its geometry dataclass ``G`` (``class FiveBar(Robot[FiveBarGeometry])``).
    Subclasses set the class attributes and implement the maths calls.

    A robot registered in ``robots.REGISTRY`` appears in the REST API, the lab's robot list
    and the parametrized tests without edits to ``app/``.
    """

    kind: ClassVar[str]  #: REST kind, e.g. "2rpr-pr"
    name: ClassVar[str]  #: human name
    Geometry: type[G]  #: frozen, validated dataclass
    presets: Mapping[str, G]  #: name -> Geometry; the first is the default
    joint_names: ClassVar[tuple[str, ...]]
    #: the pose coordinates, in order (names, which are angles, units)
    pose_specs: ClassVar[tuple[PoseSpec, ...]]
    #: JSON field names of a pose when it is not sent coordinate by coordinate (HyReCRo:
    #: ("T",), the 4 x 4 matrix whose entries are the pose coordinates)
    pose_fields: ClassVar[tuple[str, ...] | None] = None
    #: the pose coordinate (a name in ``pose_specs``) shown in the complex-plane plot
    #: (thesis 3.2.1), or None
    complex_coordinate: ClassVar[str | None] = None
    #: names of the IK working modes, in the order :meth:`ik` returns them (the 5R's and
    #: 3RRR's elbow signs, e.g. "+-"); empty when the modes have no names
    working_modes: ClassVar[tuple[str, ...]] = ()
    #: planar robots draw in z = 0 and the lab uses a top view
    planar: ClassVar[bool] = True
    #: unit of the geometry's lengths and of the pose's positions (README "Frames and units")
    length_unit: ClassVar[str] = "u"
    #: most rows of one FK batch the REST API computes synchronously (a slow FK caps it)
    max_fk_batch: ClassVar[int] = MAX_BATCH

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A concrete robot declares its pose as ``pose_specs``; ``complex_coordinate`` names
        one of them (TypeError at class creation otherwise)."""
        super().__init_subclass__(**kwargs)
        if inspect.isabstract(cls):
            return
        specs = getattr(cls, "pose_specs", None)
        if not specs or not all(isinstance(s, PoseSpec) for s in specs):
            raise TypeError(f"{cls.__name__}: pose_specs must be a non-empty tuple of PoseSpec")
        names = {s.name for s in specs}
        if cls.complex_coordinate is not None and cls.complex_coordinate not in names:
            raise TypeError(
                f"{cls.__name__}: complex_coordinate {cls.complex_coordinate!r} is not a pose name"
            )

    @property
    def pose_names(self) -> tuple[str, ...]:
        """Names of the pose coordinates (from :attr:`pose_specs`)."""
        return tuple(s.name for s in self.pose_specs)

    @property
    def pose_angular(self) -> tuple[bool, ...]:
        """Which pose coordinates are angles (from :attr:`pose_specs`)."""
        return tuple(s.angular for s in self.pose_specs)

    # -- geometry ---------------------------------------------------------------------

    @property
    def default_geometry(self) -> G:
        return next(iter(self.presets.values()))

    def geometry(self, values: Mapping[str, Any] | None = None) -> G:
        """Default geometry updated with ``values`` (validated; FieldError on bad input)."""
        return geometry_from_mapping(self.Geometry, values, self.default_geometry)

    @abstractmethod
    def joint_specs(self, g: G) -> tuple[JointSpec, ...]:
        """Joint names, limits and units for geometry ``g``."""

    def joint_limits(self, g: G) -> tuple[np.ndarray, np.ndarray]:
        specs = self.joint_specs(g)
        return np.array([s.min for s in specs]), np.array([s.max for s in specs])

    def within_limits(self, g: G, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """bool ``(*batch,)``: real joints ``(*batch, n)`` inside the limits."""
        lo, hi = self.joint_limits(g)
        qr = np.real(q)
        return np.all((qr >= lo - tol) & (qr <= hi + tol), axis=-1)

    # -- maths ------------------------------------------------------------------------

    @abstractmethod
    def fk(self, g: G, q: np.ndarray) -> FKSolutions:
        """All FK solutions for joints ``(*batch, n)``."""

    @abstractmethod
    def ik(self, g: G, x: np.ndarray) -> IKSolutions:
        """All IK solutions (working modes) for poses ``(*batch, k)``."""

    def working_mode_label(self, i: int) -> str:
        """Label of working mode ``i`` (the lab's list): its number from 1, then its name from
        :attr:`working_modes` when it has one, e.g. "2 (+-)"."""
        return f"{i + 1} ({self.working_modes[i]})" if i < len(self.working_modes) else str(i + 1)

    def workspace_ik(self, g: G, x: np.ndarray) -> IKSolutions:
        """:meth:`ik` for the IK-based workspace maps, which read only joints, ``real`` and
        ``within_limits``; a robot whose ``ik`` adds costly extras overrides it."""
        return self.ik(g, x)

    def ik_solutions(self, g: G, q: np.ndarray, tol: float = 1e-12) -> IKSolutions:
        """IKSolutions from complex working-mode joints ``(*batch, w, n)``: a mode is real
        when every joint's imaginary part is below ``tol``."""
        real = np.all(np.abs(np.imag(q)) <= tol, axis=-1)
        return IKSolutions(joints=q, real=real, within_limits=real & self.within_limits(g, q))

    @abstractmethod
    def singularities(self, g: G, **options: Any) -> list[SingularityCurve]:
        """The singularity locus; ``options`` are robot-specific (FieldError if unknown)."""

    @abstractmethod
    def scene(self, g: G, q: np.ndarray, x: np.ndarray) -> list[Primitive]:
        """Primitives for one real configuration: joints ``(n,)``, pose ``(k,)``."""

    #: which end-effector frame axes the lab's drag handle may translate, and whether it may
    #: rotate (used with :meth:`ee_frame` / :meth:`pose_from_frame`)
    ee_dofs: ClassVar[tuple[tuple[bool, bool, bool], bool]] = ((True, True, True), True)

    def ee_frame(self, g: G, x: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """World position (3,) and orientation wxyz (4,) of the end effector at pose ``x``
        (for the lab's drag handle); None if the robot has no draggable end effector."""
        return None

    def pose_from_frame(self, g: G, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`ee_frame`: the pose ``(k,)`` of a dragged end-effector frame."""
        raise FieldError("pose", f"{self.kind} has no end-effector frame")

    def drag_pose(self, g: G, position: np.ndarray, wxyz: np.ndarray, current: np.ndarray) -> np.ndarray:
        """The pose ``(k,)`` the lab's drag handle asks for, given the ``current`` pose: by
        default :meth:`pose_from_frame`; a robot whose frame leaves several poses (the
        four-bar: two assembly modes per output angle) returns the one nearest ``current``."""
        return self.pose_from_frame(g, position, wxyz)

    def home(self, g: G) -> np.ndarray:
        """A comfortable start configuration (joints ``(n,)``); default mid-range."""
        lo, hi = self.joint_limits(g)
        return 0.5 * (lo + hi)

    # -- workspaces (thesis ch. 6; optional overrides, defaults in robots/_workspace.py) ---

    def workspace_axes(self) -> tuple[str, ...]:
        """Pose coordinates spanning the workspace (the box B axes): by default the
        non-angular ones when there are 2 or 3, else the whole pose."""
        return _workspace.default_axes(self)

    def unbounded_joints(self, g: G) -> np.ndarray:
        """bool ``(n,)``: revolute joints without true limits (sampled uniformly, 6.2.1.1)."""
        return np.zeros(len(self.joint_names), dtype=bool)

    def collides(self, g: G, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """bool ``(*batch,)``: configurations (joints ``(*batch, n)``, pose ``(*batch, k)``)
        in collision; default none (robots with a collision model override this)."""
        return np.zeros(np.shape(x)[:-1], dtype=bool)

    def workspace_map(
        self,
        g: G,
        q: np.ndarray,
        orientation: Mapping[str, float] | None = None,
        tolerance: float = 0.01,
        collisions: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint samples ``(*batch, n)`` -> task-space points ``(*batch, m, d)`` and validity
        ``(*batch, m)``, one per FK solution (reachable; or constant-orientation within
        ``tolerance``, eq. 6.16). Overrides may return ``(*batch, d)`` / ``(*batch,)``."""
        return _workspace.fk_map(self, g, q, orientation, tolerance, collisions)

    def workspace_problem(self, g: G, spec: _workspace.WorkspaceSpec) -> Problem:
        """The :class:`kinematics.workspace.Problem` (sampling space + map) for ``spec``."""
        return _workspace.problem(self, g, spec)

    # -- JSON mapping (no maths) ------------------------------------------------------

    def joint_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """Declared range of each joint value the API accepts (wider than the joint limits:
        a value outside the limits is computed and flagged, one outside this range refused).
        Angles: ``|q| <= MAX_ANGLE``; lengths: positive and at most ``SCALE_CEILING`` x the
        design scale (or the upper limit, if larger)."""
        g = self.default_geometry
        s = design_scale(g)
        rows = [
            (-MAX_ANGLE, MAX_ANGLE)
            if spec.unit == "rad"
            else (SCALE_FLOOR * s, SCALE_CEILING * max(s, abs(spec.max)))
            for spec in self.joint_specs(g)
        ]
        return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])

    def pose_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        """Declared range of each pose coordinate: ``|angle| <= MAX_ANGLE``, other
        coordinates at most ``SCALE_CEILING`` x the design scale in magnitude."""
        c = SCALE_CEILING * design_scale(self.default_geometry)
        hi = np.array([MAX_ANGLE if a else c for a in self.pose_angular])
        return -hi, hi

    def parse_joints(self, values: Mapping[str, Any], field_name: str = "joints") -> np.ndarray:
        """``{name: number | [numbers]}`` -> ``(n,)`` or ``(batch, n)`` float array, each
        value inside :meth:`joint_ranges` (FieldError naming the joint)."""
        q = _parse_named(values, self.joint_names, field_name)
        check_range(q, *self.joint_ranges(), [f"{field_name}.{n}" for n in self.joint_names])
        return q

    def parse_pose(self, values: Mapping[str, Any], field_name: str = "pose") -> np.ndarray:
        """``{name: number | [numbers]}`` -> ``(k,)`` or ``(batch, k)`` float array, each
        coordinate inside :meth:`pose_ranges`."""
        x = _parse_named(values, self.pose_names, field_name)
        check_range(x, *self.pose_ranges(), [f"{field_name}.{n}" for n in self.pose_names])
        return x

    def joints_dict(self, q: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.joint_names, np.real(q), strict=True)}

    def pose_dict(self, x: np.ndarray) -> dict[str, Any]:
        """The real part of pose ``x`` by name (a real FK solution is held as complex)."""
        return {n: float(v) for n, v in zip(self.pose_names, np.real(x), strict=True)}

    def solution_extra(self, extra: Mapping[str, np.ndarray], index: tuple) -> dict[str, Any]:
        """Robot-specific JSON fields of one FK/IK solution (default: none)."""
        return {}

    def extra_verbs(self) -> Mapping[str, Callable[[Any, Mapping[str, Any]], dict[str, Any]]]:
        """Robot-specific REST verbs: ``POST /api/v1/robots/{kind}/{verb}`` with a JSON body.

        Each handler takes ``(geometry, body)`` and returns a JSON-ready dict; it raises
        FieldError on bad input. Example: HyReCRo's ``psik`` and ``feasible-region``.
        """
        return {}

    def track(self, sols: FKSolutions) -> np.ndarray:
        """Label the solutions of a batch ``(steps, m, k)`` along the batch as one path
        (nearest neighbour, thesis 3.2.1). Returns int ``(steps, m)``: ``order[s, i]`` is
        the index at step s of the solution labelled i."""
        return tracking.track(tracking.features(sols.pose, np.array(self.pose_angular)))

    def describe(self) -> dict[str, Any]:
        """The ``GET /api/v1/robots`` entry."""
        g = self.default_geometry
        return {
            "kind": self.kind,
            "name": self.name,
            "joints": [dataclasses.asdict(s) for s in self.joint_specs(g)],
            "pose": list(self.pose_fields or self.pose_names),
            "geometry": geometry_to_dict(g),
            "geometry_fields": {
                f.name: dict(zip(("unit", "doc"), _params.field_info(g, f.name), strict=True))
                for f in dataclasses.fields(g)
            },
            "presets": {k: geometry_to_dict(v) for k, v in self.presets.items()},
        }


def int_option(
    options: Mapping[str, Any], allowed: set[str], name: str, default: int, lo: int, hi: int
) -> int:
    """Read integer option ``name`` in [lo, hi]; FieldError on unknown keys or bad values."""
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise FieldError(unknown[0], f"unknown option; expected one of {sorted(allowed)}")
    return check_int(options.get(name, default), name, lo, hi)


def _parse_named(values: Mapping[str, Any], names: Sequence[str], field_name: str) -> np.ndarray:
    if not isinstance(values, Mapping):
        raise FieldError(field_name, "must be an object")
    missing = [n for n in names if n not in values]
    if missing:
        raise FieldError(f"{field_name}.{missing[0]}", "missing")
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise FieldError(f"{field_name}.{unknown[0]}", f"unknown; expected {list(names)}")
    cols = []
    lengths = set()
    for n in names:
        v = values[n]
        if isinstance(v, bool) or isinstance(v, str):
            raise FieldError(f"{field_name}.{n}", "must be a number or an array of numbers")
        arr = check_batch(v, None, f"{field_name}.{n}") if isinstance(v, list) else None
        if arr is None:
            arr = check_batch([v], None, f"{field_name}.{n}")[0]
        if arr.ndim > 1:
            raise FieldError(f"{field_name}.{n}", "must be a number or a flat array")
        if arr.ndim == 1:
            if arr.size == 0:
                raise FieldError(f"{field_name}.{n}", "must not be empty")
            if arr.size > MAX_BATCH:
                raise FieldError(f"{field_name}.{n}", f"batch larger than {MAX_BATCH}")
            lengths.add(arr.size)
        cols.append(arr)
    if not lengths:
        return np.array(cols, dtype=float)
    if len(lengths) > 1 or any(c.ndim == 0 for c in cols):
        raise FieldError(field_name, "all arrays must have the same length")
    return np.stack(cols, axis=-1)
