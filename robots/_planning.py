"""Path planning for the robots that declare it (thesis 4.4.6, figs. 4.12-4.13; 3.2, 3.4.2).

A robot supports planning by subclassing :class:`PlanningRobot` and giving
:meth:`PlanningRobot.parallel_det`, its det J_pose made dimensionless; the planner itself is
shared. ``planner="naive"`` is the straight line between the preimages of start and goal in
the joint space (fig. 4.13-left); ``planner="astar"`` searches the actuated-joint lattice of
:mod:`kinematics.planning` (fig. 4.13-right): every cell's FK solutions come from one batched
FK call, a path never enters a cell where the robot cannot be assembled, keeps
|det J_pose| above ``clearance`` (so it never crosses a parallel singularity), stays inside
the joint limits and avoids collisions (:meth:`Robot.collides`).

Assembly modes. An endpoint is a configuration: joints and one of their FK solutions (a pose
picks it; joints take ``assembly_mode``, the index in the robot's FK list). A path that keeps
det J_pose away from zero keeps its sign, so an endpoint whose det J_pose has the other sign
is in another mode's region, reachable only through a singularity. Robots with cusps (3RPR,
3RRR) can reach another solution of the *same* joints without a singularity by encircling a
cusp (thesis 3.2, 3.4.2): ``allow_mode_change="nonsingular"`` asks for it. That search runs
in a slice of the joint space (one joint ``fixed``, where the cusps are points) and reports
the cusps the closed path winds around.

The A* path is a staircase on the lattice; it is then shortened by string-pulling in the
joint space (:func:`kinematics.planning.shortcut`): a chord between two of its vertices
replaces the steps between them only if, sampled at a third of the cell, the tracked FK
solution stays real, in the same assembly mode, with |det J_pose| >= ``clearance``, inside
the limits and free of collisions, and arrives in the solution the path had there.

Every returned path is checked densely: the FK is tracked along it (thesis 3.2.1) from the
start's solution, and ``min_det``, ``real`` and ``feasible`` come from that tracking, not
from the lattice. If the lattice path dips below the clearance between two cells, the search
is repeated with a larger margin.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from abc import abstractmethod
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, Protocol, runtime_checkable

import numpy as np

from kinematics import FieldError, check_int, check_number, tracking
from kinematics import planning as P
from kinematics.cancel import checkpoint
from robots._base import FKSolutions, G, Robot

Planner = Literal["naive", "astar"]
ModeChange = Literal["none", "nonsingular"]
PLANNERS: tuple[str, ...] = ("naive", "astar")
MODE_CHANGES: tuple[str, ...] = ("none", "nonsingular")

#: default clearance: the least |det J_pose| (dimensionless, see ``parallel_det``) a path keeps
DEFAULT_CLEARANCE = 0.02
MAX_CLEARANCE = 2.0
#: cells per axis accepted for a 2-axis and a 3-axis lattice
GRID_RANGE_2D = (8, 512)
GRID_RANGE_3D = (8, 64)
#: searches with margins clearance * (1, 1.5, 2.25, 3.375) before giving up on a dense check
MARGINS = (1.0, 1.5, 2.25, 3.375)
#: lattices (FK of every cell) kept per process, newest last
CACHE_SIZE = 6
#: FK batches of a planning grid (a cancellation checkpoint before each)
GRID_FK_CHUNKS = 8
#: a default goal keeps |det J| at least this many clearances (above the largest margin)
GOAL_MARGIN = 4.0
#: orientations sampled over a turn, and bisection steps, of a task-plane pick on a slice
SLICE_PICK_SAMPLES = 720
SLICE_PICK_BISECTIONS = 44
#: cusp candidates within this fraction of the joint range from a path are refined
CUSP_NEAR = 0.05


@runtime_checkable
class CuspRobot(Protocol):
    """A robot whose joint-space slices have cusps (3RPR, 3RRR)."""

    def cusps(
        self, g: Any, fixed: int, value: float, n: int = ..., keep: Callable[[np.ndarray], bool] | None = None
    ) -> np.ndarray: ...


@dataclass(frozen=True)
class Endpoint:
    """A configuration: ``joints (n,)``, the index ``solution`` of its FK solution, its real
    ``pose (k,)`` and ``det`` (dimensionless det J_pose)."""

    joints: np.ndarray
    solution: int
    pose: np.ndarray
    det: float


@dataclass(frozen=True)
class EndpointSpec:
    """A requested endpoint: ``joints (n,)`` with an optional ``assembly_mode``, or ``pose
    (k,)`` with an optional ``working_mode`` (index in the robot's IK list)."""

    joints: np.ndarray | None = None
    pose: np.ndarray | None = None
    assembly_mode: int | None = None
    working_mode: int | None = None


@dataclass(frozen=True)
class PlanResult:
    """A planned path, checked by FK tracking. ``joints (k, n)`` and ``pose (k, p)`` (real
    parts) of the densely sampled path; ``real (k,)``: the tracked solution is real;
    ``det (k,)``: its dimensionless det J_pose (0 where complex); ``feasible``: real,
    within limits, collision-free, |det| >= clearance everywhere and ending at the goal;
    ``unassemblable_fraction``: share of points where no FK solution is real (the robot is
    "broken", fig. 4.12c-d); ``cusps (c, n)``: cusps the path winds around (a slice search
    with ``allow_mode_change``); ``mode_changed``: the goal's solution is not the one the
    start's solution becomes along the straight segment. ``reason`` says why there is no
    path (``joints`` is then empty) or why a naive path is infeasible. ``raw_length``: the
    A* lattice path's length before string-pulling (``length`` is after it; equal when the
    path was not shortened, and for ``naive``)."""

    planner: str
    joints: np.ndarray
    pose: np.ndarray
    real: np.ndarray
    det: np.ndarray
    feasible: bool
    length: float
    min_det: float
    nodes_expanded: int
    seconds: float
    clearance: float
    unassemblable_fraction: float
    mode_changed: bool
    cusps: np.ndarray
    fixed: str | None
    start: Endpoint | None
    goal: Endpoint | None
    reason: str | None = None
    raw_length: float = 0.0


@dataclass(frozen=True)
class ConfigurationGrid:
    """Every FK solution of every lattice cell: ``joints (N, n)``, ``pose (N, m, p)``
    complex, ``real (N, m)``, ``det (N, m)`` (0 where complex), ``allowed (N, m)`` (real,
    inside the limits, collision-free), ``feat (N, m, f)`` tracking features; cells of the
    ``lattice`` over the free joints ``free``."""

    lattice: P.Lattice
    free: tuple[int, ...]
    joints: np.ndarray
    pose: np.ndarray
    real: np.ndarray
    det: np.ndarray
    allowed: np.ndarray
    feat: np.ndarray


@dataclass(frozen=True)
class PlanningMap:
    """The lattice axes over the ``free`` joints and ``assemblable`` (bool, lattice shape):
    at least one FK solution is real there (fig. 4.13: the rest is the forbidden region)."""

    axes: tuple[np.ndarray, ...]
    free: tuple[int, ...]
    assemblable: np.ndarray


class UnorderedLatticeFK:
    """Mixin (before :class:`PlanningRobot` in the bases) for a robot whose ``fk(g, q,
    ordered=False)`` finds the same solutions faster in another order per batch element
    (the three-circle sextic of the 3RPR and the 3RRR): the lattice uses it."""

    def lattice_fk(self, g: Any, q: np.ndarray) -> FKSolutions:
        return self.fk(g, q, ordered=False)  # type: ignore[attr-defined]


_CACHE: OrderedDict[tuple, ConfigurationGrid] = OrderedDict()
_CACHE_LOCK = threading.Lock()


@dataclass
class _CuspMemo:
    """What is known of one slice's cusps: every cusp ``candidate`` (reversal of the sampled
    singularity curves, None before the first look), the candidates already refined and
    the cusps they gave."""

    candidates: list[np.ndarray] | None = None
    tried: list[np.ndarray] = dataclasses.field(default_factory=list)
    cusps: list[np.ndarray] = dataclasses.field(default_factory=list)
    lock: threading.Lock = dataclasses.field(default_factory=threading.Lock)


_CUSP_MEMO: OrderedDict[tuple, _CuspMemo] = OrderedDict()


def _seen(candidate: np.ndarray, tried: list[np.ndarray]) -> bool:
    return any(np.array_equal(candidate, t) for t in tried)


class PlanningRobot(Robot[G]):
    """A robot that supports path planning (the REST ``plan`` verb and the lab's Planning
    tab). Subclasses give :meth:`parallel_det`; the lattice sizes may be tuned."""

    #: default cells per axis of a 2-axis lattice (a 2-joint robot, or a slice)
    planning_grid: ClassVar[int] = 256
    #: default cells per axis of a 3-axis lattice
    planning_grid_3d: ClassVar[int] = 32

    @abstractmethod
    def parallel_det(self, g: Any, q: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Dimensionless det J_pose ``(*batch,)`` at real joints ``(*batch, n)`` and poses
        ``(*batch, k)``: zero at parallel singularities, its sign constant within an
        assembly mode's region. Each robot documents its normalisation."""

    # -- requests ---------------------------------------------------------------------

    def parse_endpoint(self, value: Any, field: str) -> EndpointSpec:
        """``{"joints": {...}, "assembly_mode"?: int}`` or ``{"pose": {...},
        "working_mode"?: int}`` -> :class:`EndpointSpec` (FieldError naming the field)."""
        if not isinstance(value, Mapping):
            raise FieldError(field, "must be an object with 'joints' or 'pose'")
        unknown = sorted(set(value) - {"joints", "pose", "assembly_mode", "working_mode"})
        if unknown:
            raise FieldError(f"{field}.{unknown[0]}", "unknown; expected joints or pose")
        if ("joints" in value) == ("pose" in value):
            raise FieldError(field, "give exactly one of 'joints' and 'pose'")
        if "joints" in value:
            if "working_mode" in value:
                raise FieldError(f"{field}.working_mode", "only with a pose")
            q = self.parse_joints(value["joints"], f"{field}.joints")
            if q.ndim != 1:
                raise FieldError(f"{field}.joints", "must be one joint vector, not a batch")
            mode = value.get("assembly_mode")
            if mode is not None:
                mode = check_int(mode, f"{field}.assembly_mode", 0, 63)
            return EndpointSpec(joints=q, assembly_mode=mode)
        if "assembly_mode" in value:
            raise FieldError(f"{field}.assembly_mode", "only with joints (a pose is one mode)")
        x = self.parse_pose(value["pose"], f"{field}.pose")
        if x.ndim != 1:
            raise FieldError(f"{field}.pose", "must be one pose, not a batch")
        wm = value.get("working_mode")
        if wm is not None:
            wm = check_int(wm, f"{field}.working_mode", 0, 63)
        return EndpointSpec(pose=x, working_mode=wm)

    # -- planning ---------------------------------------------------------------------

    def plan(
        self,
        g: Any,
        start: EndpointSpec,
        goal: EndpointSpec,
        planner: str = "astar",
        clearance: float | None = None,
        grid: int | None = None,
        allow_mode_change: str = "none",
        fixed: str | None = None,
        smooth: bool = True,
    ) -> PlanResult:
        """Plan from ``start`` to ``goal`` (see the module docstring). ``smooth``: shorten
        the A* lattice path by string-pulling (every chord re-checked). FieldError on bad
        options; a missing path is a result with ``reason``, not an error."""
        t0 = time.perf_counter()
        if planner not in PLANNERS:
            raise FieldError("planner", f"must be one of {list(PLANNERS)}")
        if allow_mode_change not in MODE_CHANGES:
            raise FieldError("allow_mode_change", f"must be one of {list(MODE_CHANGES)}")
        nonsingular = allow_mode_change == "nonsingular"
        if nonsingular and not isinstance(self, CuspRobot):
            raise FieldError("allow_mode_change", f"{self.kind} has no cusps: no nonsingular mode change")
        if nonsingular and planner != "astar":
            raise FieldError("allow_mode_change", "needs planner 'astar'")
        c = (
            DEFAULT_CLEARANCE
            if clearance is None
            else check_number(clearance, "clearance", 0.0, MAX_CLEARANCE)
        )
        s, reason_s = self._endpoint(g, start, None, "start")
        e, reason_e = self._endpoint(g, goal, (start, s), "goal")
        fixed_i = self._fixed(fixed, s, e, nonsingular)
        # the grid is checked whatever the outcome (a plan that stopped at an endpoint, and the
        # naive planner, accepted any value: 10**9), unless the slice is not known
        if grid is not None and not (nonsingular and fixed is None and (s is None or e is None)):
            self._lattice(g, fixed_i, grid)
        empty = self._empty(planner, c, fixed_i, s, e, t0)
        if s is None or e is None:
            return _replace(empty, reason=reason_s or reason_e)
        if abs(s.det) < c or abs(e.det) < c:
            which = "start" if abs(s.det) < c else "goal"
            return _replace(empty, reason=f"the {which} is within the clearance of a parallel singularity")
        naive = self._follow(g, s, e, self._straight(g, s, e, fixed_i), c)
        changed = not _same_solution(self, naive, e)
        if planner == "naive":
            return _replace(
                naive,
                seconds=time.perf_counter() - t0,
                mode_changed=changed,
                fixed=empty.fixed,
                raw_length=naive.length,
            )
        if np.sign(s.det) != np.sign(e.det):
            return _replace(
                empty,
                mode_changed=True,
                reason="the goal lies in another assembly mode's region (det J has the other sign there): "
                "only a singular transition reaches it",
            )
        if changed and not nonsingular and np.allclose(s.joints, e.joints):
            return _replace(
                empty,
                mode_changed=True,
                reason="the goal is another assembly mode at the same joints; "
                "allow_mode_change='nonsingular' looks for a path around a cusp",
            )
        cg = self.configuration_grid(g, self._lattice(g, fixed_i, grid), fixed_i, s.joints)
        result = self._search(g, cg, s, e, c, smooth)
        if result.reason is None and nonsingular and isinstance(self, CuspRobot) and fixed_i is not None:
            result = _replace(result, cusps=self._encircled(g, result.joints, fixed_i, s))
        return _replace(result, seconds=time.perf_counter() - t0, mode_changed=changed, fixed=empty.fixed)

    def _empty(
        self, planner: str, c: float, fixed: int | None, s: Endpoint | None, e: Endpoint | None, t0: float
    ) -> PlanResult:
        n, k = len(self.joint_names), len(self.pose_names)
        return PlanResult(
            planner=planner,
            joints=np.zeros((0, n)),
            pose=np.zeros((0, k)),
            real=np.zeros(0, dtype=bool),
            det=np.zeros(0),
            feasible=False,
            length=0.0,
            min_det=0.0,
            nodes_expanded=0,
            seconds=time.perf_counter() - t0,
            clearance=c,
            unassemblable_fraction=0.0,
            mode_changed=False,
            cusps=np.zeros((0, n)),
            fixed=None if fixed is None else self.joint_names[fixed],
            start=s,
            goal=e,
        )

    def _endpoint(
        self, g: Any, spec: EndpointSpec, start: tuple[EndpointSpec, Endpoint | None] | None, field: str
    ) -> tuple[Endpoint | None, str | None]:
        """Resolve a requested endpoint to a configuration, or say why there is none. The
        goal defaults to the start's working mode / assembly-mode index when it has one."""
        if spec.pose is not None:
            ik = self.ik(g, spec.pose)
            ok = np.nonzero(ik.within_limits)[0]
            if ok.size == 0:
                return None, f"the {field} pose is outside the workspace (no real IK inside the joint limits)"
            wm = spec.working_mode
            if wm is None and start is not None and start[0].working_mode is not None:
                wm = start[0].working_mode
            if wm is None:
                wm = int(ok[0])
            if wm >= ik.joints.shape[0]:
                raise FieldError(f"{field}.working_mode", f"must be below {ik.joints.shape[0]}")
            if not ik.within_limits[wm]:
                if spec.working_mode is not None:
                    return None, f"the {field} pose has no real working mode {wm} inside the joint limits"
                wm = int(ok[0])
            q = np.real(ik.joints[wm]).astype(float)
            fk = self.fk(g, q)
            feat = tracking.features(fk.pose, np.array(self.pose_angular))
            x_feat = tracking.features(spec.pose.astype(complex)[None, :], np.array(self.pose_angular))[0]
            dist = np.where(fk.real, np.linalg.norm(feat - x_feat, axis=-1), np.inf)
            sol = int(np.argmin(dist))
            pose = np.real(fk.pose[sol]).astype(float)
            return Endpoint(q, sol, pose, float(self.parallel_det(g, q, pose))), None
        q = np.asarray(spec.joints, dtype=float)
        if not self.within_limits(g, q):
            return None, f"the {field} joints are outside the joint limits"
        fk = self.fk(g, q)
        real = np.nonzero(fk.real)[0]
        if real.size == 0:
            return None, f"the robot cannot be assembled at the {field} joints (no real FK solution)"
        mode = spec.assembly_mode
        if mode is None and start is not None:
            mode = start[0].assembly_mode if start[0].assembly_mode is not None else None
            if mode is None and start[1] is not None:
                mode = start[1].solution
            if mode is not None and (mode >= fk.count or not fk.real[mode]):
                mode = None
        if mode is None:
            mode = int(real[0])
        if mode >= fk.count or not fk.real[mode]:
            raise FieldError(
                f"{field}.assembly_mode", f"must be one of the real solutions {real.tolist()} at these joints"
            )
        pose = np.real(fk.pose[mode]).astype(float)
        if bool(np.any(self.collides(g, q, pose))):
            return None, f"the robot collides at the {field}"
        return Endpoint(q, int(mode), pose, float(self.parallel_det(g, q, pose))), None

    def _fixed(
        self, fixed: str | None, s: Endpoint | None, e: Endpoint | None, nonsingular: bool
    ) -> int | None:
        """The joint held constant (a slice search), checked against the endpoints."""
        n = len(self.joint_names)
        if fixed is not None:
            if fixed not in self.joint_names:
                raise FieldError("fixed", f"must be one of {list(self.joint_names)}")
            if n != 3:
                raise FieldError("fixed", f"{self.kind} plans in its whole joint plane (2 joints)")
            i = self.joint_names.index(fixed)
        elif nonsingular and n == 3 and s is not None and e is not None:
            same = np.nonzero(np.abs(s.joints - e.joints) <= 1e-9)[0]
            if same.size == 0:
                raise FieldError(
                    "fixed",
                    "a nonsingular mode change is planned in a slice (one joint fixed, where the cusps "
                    "are points): start and goal must share one joint value",
                )
            i = int(same[0])
        else:
            return None
        if s is not None and e is not None and abs(s.joints[i] - e.joints[i]) > 1e-9:
            raise FieldError("goal", f"{self.joint_names[i]} must equal the start's in the slice search")
        return i

    def _lattice(self, g: Any, fixed: int | None, grid: int | None) -> P.Lattice:
        lo, hi = self.joint_limits(g)
        periodic = self.unbounded_joints(g).astype(bool)
        free = [i for i in range(len(lo)) if i != fixed]
        d = len(free)
        rng = GRID_RANGE_2D if d == 2 else GRID_RANGE_3D
        default = self.planning_grid if d == 2 else self.planning_grid_3d
        n = default if grid is None else check_int(grid, "grid", *rng)
        return P.Lattice(lo=lo[free], hi=hi[free], shape=(n,) * d, periodic=periodic[free])

    def planning_map(
        self, g: Any, fixed: int | None, q_ref: np.ndarray, grid: int | None = None
    ) -> PlanningMap:
        """What the lab draws under the paths: the lattice of a plan (the whole joint plane,
        or the slice ``fixed = q_ref[fixed]``) and where the robot can be assembled."""
        fixed_i = None if fixed is None else int(fixed)
        cg = self.configuration_grid(
            g, self._lattice(g, fixed_i, grid), fixed_i, np.asarray(q_ref, dtype=float)
        )
        lat = cg.lattice
        return PlanningMap(
            axes=tuple(lat.axes()),
            free=cg.free,
            assemblable=cg.real.any(axis=-1).reshape(lat.shape),
        )

    def configuration_grid(
        self, g: Any, lattice: P.Lattice, fixed: int | None, q_ref: np.ndarray
    ) -> ConfigurationGrid:
        """The FK of every cell of ``lattice`` (joint ``fixed`` at ``q_ref[fixed]``), from one
        batched FK call; cached per robot, design and lattice."""
        value = None if fixed is None else float(q_ref[fixed])
        key = (self.kind, g, lattice.lo.tobytes(), lattice.hi.tobytes(), lattice.shape, fixed, value)
        with _CACHE_LOCK:
            if key in _CACHE:
                _CACHE.move_to_end(key)
                return _CACHE[key]
        free = tuple(i for i in range(len(self.joint_names)) if i != fixed)
        cells = lattice.points()
        q = np.empty((cells.shape[0], len(self.joint_names)))
        q[:, list(free)] = cells
        if fixed is not None:
            q[:, fixed] = value
        fk = self._grid_fk(g, q)
        pose_r = np.real(fk.pose)
        m = fk.count
        qq = np.broadcast_to(q[:, None, :], (q.shape[0], m, q.shape[1]))
        with np.errstate(all="ignore"):
            det = np.where(fk.real, self.parallel_det(g, qq, pose_r), 0.0)
        det = np.nan_to_num(det)
        allowed = fk.real & self.within_limits(g, qq) & ~self.collides(g, qq, pose_r)
        feat = np.nan_to_num(tracking.features(fk.pose, np.array(self.pose_angular)))
        cg = ConfigurationGrid(lattice, free, q, fk.pose, fk.real, det, allowed, feat)
        with _CACHE_LOCK:
            _CACHE[key] = cg
            while len(_CACHE) > CACHE_SIZE:
                _CACHE.popitem(last=False)
        return cg

    def _straight(self, g: Any, s: Endpoint, e: Endpoint, fixed: int | None) -> np.ndarray:
        step = self._check_step(g, fixed)
        return P.straight_line(s.joints, e.joints, step)

    def _check_step(self, g: Any, fixed: int | None) -> float:
        """Spacing of the dense FK checks along a path: a quarter of the default cell."""
        lo, hi = self.joint_limits(g)
        free = [i for i in range(len(lo)) if i != fixed]
        n = self.planning_grid if len(free) == 2 else self.planning_grid_3d
        return float(np.min((hi - lo)[free]) / n / 2)

    def lattice_fk(self, g: Any, q: np.ndarray) -> FKSolutions:
        """The FK of lattice cells ``q (N, n)``: every solution of each cell, in any order
        (the lattice matches solutions between cells by their tracking features, and an
        endpoint by its pose, never by index). :meth:`fk` unless a robot has a faster
        solver whose order differs."""
        return self.fk(g, q)

    def _grid_fk(self, g: Any, q: np.ndarray) -> FKSolutions:
        """The FK of the lattice's joint vectors (:meth:`lattice_fk`) in
        :data:`GRID_FK_CHUNKS` batches, with a cancellation checkpoint before each: a caller
        that stops ends the grid early."""
        rows = max(1, -(-len(q) // GRID_FK_CHUNKS))
        parts = []
        for i in range(0, len(q), rows):
            checkpoint()
            parts.append(self.lattice_fk(g, q[i : i + rows]))
        return FKSolutions.concatenate(parts)

    def _search(
        self, g: Any, cg: ConfigurationGrid, s: Endpoint, e: Endpoint, c: float, smooth: bool = True
    ) -> PlanResult:
        lat = cg.lattice
        free = list(cg.free)
        m = cg.real.shape[1]
        period = lat.hi - lat.lo
        start, goal = self._node(cg, s.joints, s.pose), self._node(cg, e.joints, e.pose)
        if start == goal and not _close(self, s.pose, e.pose):
            return _replace(
                self._empty("astar", c, None, s, e, time.perf_counter()),
                reason="start and goal fall on one lattice node: try a finer grid",
            )
        sign = np.sign(cg.det).astype(np.int8)
        expanded = 0
        last: PlanResult | None = None
        for margin in MARGINS:
            valid = cg.allowed & (np.abs(cg.det) > c * margin)
            for nd in (start, goal):  # the margin keeps interior nodes away; endpoints need c
                valid[nd // m, nd % m] = cg.allowed[nd // m, nd % m] and abs(cg.det[nd // m, nd % m]) > c
            if not valid[start // m, start % m] or not valid[goal // m, goal % m]:
                break
            found = P.astar(lat, cg.feat, cg.real, valid, sign, np.array([start]), np.array([goal]))
            expanded += found.expanded
            if not found.found:
                break
            path = [s.joints[free]]
            for nd in found.nodes:
                q = cg.joints[nd // m, free]
                path.append(P.wrap_near(q, path[-1], lat.periodic, period))
            path.append(P.wrap_near(e.joints[free], path[-1], lat.periodic, period))
            full = np.repeat(s.joints[None, :], len(path), axis=0)
            full[:, free] = np.array(path)
            fine = float(lat.step.min()) / 3
            dense, index = P.densify_indexed(full, fine)
            res = self._follow(g, s, e, dense, c)
            last = _replace(res, planner="astar", nodes_expanded=expanded, raw_length=res.length)
            if res.feasible:
                return self._smoothed(g, cg, s, e, c, full, res.pose[index], fine, last) if smooth else last
        if last is not None:
            k = int(np.argmin(np.abs(last.det)))
            near = "start" if k < 0.1 * len(last.det) else "goal" if k > 0.9 * len(last.det) else None
            reason = (
                f"next to the {near} the path dips below the clearance: lower it or move the {near}"
                if near
                else "the lattice path could not be kept above the clearance; try a finer grid"
            )
            return _replace(last, reason=reason)
        return _replace(
            self._empty("astar", c, None, s, e, time.perf_counter()),
            nodes_expanded=expanded,
            reason="the goal lies in another assembly mode's region: no path from the start keeps "
            "|det J| above the clearance inside the joint limits",
        )

    def _node(self, cg: ConfigurationGrid, q: np.ndarray, x: np.ndarray) -> int:
        """The lattice node ``cell * m + solution`` of the configuration (joints ``q``, real
        pose ``x``): the nearest cell, and its real solution nearest to ``x`` in the tracking
        features."""
        cell = cg.lattice.nearest(np.asarray(q)[list(cg.free)])
        x_feat = tracking.features(np.asarray(x).astype(complex)[None, :], np.array(self.pose_angular))[0]
        d = np.where(cg.real[cell], np.linalg.norm(cg.feat[cell] - x_feat, axis=-1), np.inf)
        return cell * cg.real.shape[1] + int(np.argmin(d))

    def joinable_goal(
        self,
        g: Any,
        start: EndpointSpec,
        near: np.ndarray,
        fixed: int | None = None,
        clearance: float | None = None,
        grid: int | None = None,
    ) -> Endpoint | None:
        """A goal that A* joins to ``start`` in its assembly mode (thesis 4.4.6): of the
        lattice nodes connected to the start's (:func:`kinematics.planning.reachable`, the
        graph A* searches with ``clearance``), those with |det J_pose| >= :data:`GOAL_MARGIN`
        times the clearance (every margin of the search keeps them), the one nearest to the
        joints ``near`` (a guess; joint ``fixed`` is the start's). Its joints are ``near``
        itself when the guess's cell is such a node, else that node's cell; its solution is
        the :meth:`fk` solution at the node's pose. None when the start cannot be resolved
        or nothing around it clears the margin."""
        c = (
            DEFAULT_CLEARANCE
            if clearance is None
            else check_number(clearance, "clearance", 0.0, MAX_CLEARANCE)
        )
        s, _ = self._endpoint(g, start, None, "start")
        if s is None or abs(s.det) < c:
            return None
        cg = self.configuration_grid(g, self._lattice(g, fixed, grid), fixed, s.joints)
        lat, free = cg.lattice, list(cg.free)
        valid = cg.allowed & (np.abs(cg.det) > c)
        sign = np.sign(cg.det).astype(np.int8)
        joined = P.reachable(lat, np.array([self._node(cg, s.joints, s.pose)]), cg.feat, valid, sign)
        joined &= np.abs(cg.det) >= GOAL_MARGIN * c
        cells, sols = np.nonzero(joined)
        if cells.size == 0:
            return None
        q_near = np.asarray(near, dtype=float).copy()
        if fixed is not None:
            q_near[fixed] = s.joints[fixed]
        period = lat.hi - lat.lo
        diff = cg.joints[cells][:, free] - q_near[free]
        diff = np.where(lat.periodic, diff - np.round(diff / period) * period, diff)
        k = int(np.argmin(np.linalg.norm(diff, axis=-1)))
        cell, sol = int(cells[k]), int(sols[k])
        if cell == lat.nearest(q_near[free]):
            q = self.wrap_joints(g, q_near)
        else:
            q = cg.joints[cell].copy()
        fk = self.fk(g, q)
        feat = tracking.features(fk.pose, np.array(self.pose_angular))
        dist = np.where(fk.real, np.linalg.norm(feat - cg.feat[cell, sol], axis=-1), np.inf)
        mode = int(np.argmin(dist))
        pose = np.real(fk.pose[mode]).astype(float)
        return Endpoint(q, mode, pose, float(self.parallel_det(g, q, pose)))

    def _smoothed(
        self,
        g: Any,
        cg: ConfigurationGrid,
        s: Endpoint,
        e: Endpoint,
        c: float,
        vertices: np.ndarray,
        poses: np.ndarray,
        fine: float,
        raw: PlanResult,
    ) -> PlanResult:
        """The feasible lattice path ``raw`` (its ``vertices (k, n)``, with the tracked
        ``poses (k, p)`` there) shortened by string-pulling (:func:`kinematics.planning.shortcut`):
        every chord is checked by :meth:`_chord_ok` at spacing ``fine``, and the whole result
        once more by :meth:`_follow`; ``raw`` when that check fails."""
        sgn = int(np.sign(s.det))

        def chord_ok(i: int, j: int) -> bool:
            return self._chord_ok(g, cg, vertices[i], poses[i], vertices[j], poses[j], sgn, c, fine)

        kept = P.shortcut(len(vertices), chord_ok)
        if len(kept) == len(vertices):
            return raw
        res = self._follow(g, s, e, P.densify(vertices[kept], fine), c)
        if not res.feasible or res.length >= raw.length:
            return raw
        return _replace(res, planner="astar", nodes_expanded=raw.nodes_expanded, raw_length=raw.length)

    def _chord_ok(
        self,
        g: Any,
        cg: ConfigurationGrid,
        qa: np.ndarray,
        xa: np.ndarray,
        qb: np.ndarray,
        xb: np.ndarray,
        sgn: int,
        c: float,
        fine: float,
    ) -> bool:
        """The straight joint segment ``qa -> qb``, sampled at spacing ``fine``, keeps the FK
        solution ``xa`` of ``qa`` (tracked, thesis 3.2.1) real, inside the limits, free of
        collisions, with det J_pose of sign ``sgn`` and |det J_pose| >= ``c``, and arrives at
        the solution ``xb`` of ``qb`` (the same assembly mode as the path it replaces). The
        lattice rejects most chords first: one sample whose nearest cell has no valid
        solution of that sign fails without an FK call."""
        q = P.straight_line(qa, qb, fine)
        cells = cg.lattice.nearest_many(q[:, list(cg.free)])
        usable = cg.allowed[cells] & (np.abs(cg.det[cells]) > c) & (np.sign(cg.det[cells]) == sgn)
        if not usable.any(axis=-1).all():
            return False
        fk = self.fk(g, q)
        angular = np.array(self.pose_angular)
        feat = tracking.features(fk.pose, angular)
        x_feat = tracking.features(np.asarray(xa, dtype=complex)[None, :], angular)[0]
        sol = int(np.argmin(np.where(fk.real[0], np.linalg.norm(feat[0] - x_feat, axis=-1), np.inf)))
        idx = tracking.track(feat)[:, sol]
        steps = np.arange(len(q))
        if not fk.real[steps, idx].all():
            return False
        pose_r = np.real(fk.pose[steps, idx]).astype(float)
        with np.errstate(all="ignore"):
            det = np.nan_to_num(self.parallel_det(g, q, pose_r))
        return bool(
            np.all(det * sgn >= c)
            and self.within_limits(g, self.wrap_joints(g, q)).all()
            and not np.any(self.collides(g, q, pose_r))
            and _close(self, pose_r[-1], xb)
        )

    def _follow(self, g: Any, s: Endpoint, e: Endpoint, q: np.ndarray, c: float) -> PlanResult:
        """Track the start's FK solution along joints ``q (k, n)`` and judge the path."""
        fk = self.fk(g, q)
        order = self.track(fk)
        steps = np.arange(len(q))
        idx = order[:, s.solution]  # labels are the solution order at the start
        pose = fk.pose[steps, idx]
        real = fk.real[steps, idx]
        pose_r = np.real(pose).astype(float)
        with np.errstate(all="ignore"):
            det = np.where(real, np.nan_to_num(self.parallel_det(g, q, pose_r)), 0.0)
        ok = real & self.within_limits(g, self.wrap_joints(g, q)) & ~self.collides(g, q, pose_r)
        unassemblable = float(np.mean(~fk.real.any(axis=-1)))
        at_goal = bool(idx[-1] == e.solution) and _close(self, pose_r[-1], e.pose)
        min_det = float(np.min(np.abs(det)))
        feasible = bool(ok.all() and min_det >= c and at_goal)
        reason = None
        if not feasible:
            if unassemblable > 0:
                reason = f"the robot cannot be assembled on {100 * unassemblable:.1f} % of the path"
            elif not real.all():
                reason = (
                    f"the start's assembly mode turns complex on {100 * np.mean(~real):.1f} % of the path "
                    "(a parallel singularity is crossed)"
                )
            elif not ok.all():
                reason = "the path leaves the joint limits or collides"
            elif min_det < c:
                reason = "the path crosses (or comes within the clearance of) a parallel singularity"
            else:
                reason = "the path ends in another assembly mode than the goal's"
        return PlanResult(
            planner="naive",
            joints=q,
            pose=pose_r,
            real=real,
            det=det,
            feasible=feasible,
            length=P.path_length(q),
            min_det=min_det,
            nodes_expanded=0,
            seconds=0.0,
            clearance=c,
            unassemblable_fraction=unassemblable,
            mode_changed=False,
            cusps=np.zeros((0, q.shape[1])),
            fixed=None,
            start=s,
            goal=e,
            reason=reason,
        )

    def task_plane_point(
        self, g: Any, origin: np.ndarray, direction: np.ndarray, x_ref: np.ndarray
    ) -> np.ndarray | None:
        """Where the ray ``origin + t direction`` (world, t > 0) meets the task plane: the
        horizontal plane through the end effector at the reference pose ``x_ref``. For a
        planar robot (:attr:`Robot.ee_dofs` translating along frame x and y only) it is the
        plane of its translations; for a robot translating in space (the Delta, x y z) it is
        the pick plane at the reference's height z, where a click chooses (x, y) and keeps z.
        The world point ``(3,)``, or None when the ray is parallel to the plane or points away
        from it. FieldError for a robot whose end effector does not translate in x and y."""
        if tuple(self.ee_dofs[0])[:2] != (True, True):
            raise FieldError("pose", f"{self.kind} has no task plane (no x, y translation)")
        frame = self.ee_frame(g, np.asarray(x_ref, dtype=float))
        if frame is None:
            raise FieldError("pose", f"{self.kind} has no end-effector frame")
        p0 = np.asarray(frame[0], dtype=float)
        o, d = np.asarray(origin, dtype=float), np.asarray(direction, dtype=float)
        if abs(d[2]) < 1e-12:
            return None
        t = (p0[2] - o[2]) / d[2]
        return None if t <= 0 else o + t * d

    def endpoint_at_point(
        self, g: Any, point: np.ndarray, q_ref: np.ndarray, x_ref: np.ndarray
    ) -> Endpoint | None:
        """The configuration that puts the end effector at world ``point`` in the task plane
        with the reference pose's orientation (:meth:`pose_from_frame` of ``point`` and the
        frame of ``x_ref``): of the real IK solutions inside the joint limits, the working
        mode nearest the reference joints ``q_ref`` (angles compared modulo a turn), so a
        click or a drag keeps the working mode of the point it moves; its assembly mode is
        the FK solution at that pose. None outside the workspace."""
        frame = self.ee_frame(g, np.asarray(x_ref, dtype=float))
        if frame is None:
            raise FieldError("pose", f"{self.kind} has no end-effector frame")
        x = self.pose_from_frame(g, np.asarray(point, dtype=float), np.asarray(frame[1], dtype=float))
        ik = self.ik(g, x)
        ok = np.flatnonzero(ik.within_limits)
        if ok.size == 0:
            return None
        q = np.real(ik.joints[ok]).astype(float)
        per = self.unbounded_joints(g).astype(bool)
        diff = q - np.asarray(q_ref, dtype=float)
        diff = np.where(per, np.angle(np.exp(1j * diff)), diff)
        wm = int(ok[int(np.argmin(np.abs(diff).max(axis=-1)))])
        end, _ = self._endpoint(g, EndpointSpec(pose=x, working_mode=wm), None, "pose")
        return end

    def endpoint_in_slice(
        self,
        g: Any,
        point: np.ndarray,
        fixed: int,
        q_ref: np.ndarray,
        x_ref: np.ndarray,
        samples: int = SLICE_PICK_SAMPLES,
    ) -> Endpoint | None:
        """The configuration that puts the end effector at world ``point`` in the task plane
        and keeps joint ``fixed`` at ``q_ref[fixed]``: on the planning slice (a 3-joint
        planar robot plans with one joint fixed). The orientation is the unknown: the pose
        angle is swept over a turn around the reference pose's, and where the IK's joint
        ``fixed`` (each working mode, inside the limits) crosses the slice value the crossing
        is bisected. Of the crossings, the orientation nearest the reference's (then the
        joints nearest ``q_ref``) wins; its assembly mode is the FK solution at that pose.
        None when no orientation puts the end effector there on the slice (the slice joint's
        leg cannot reach: a 3RPR with rho1 fixed keeps B on a circle)."""
        angular = np.flatnonzero(np.array(self.pose_angular))
        if tuple(self.ee_dofs[0]) != (True, True, False) or angular.size != 1:
            raise FieldError("pose", f"{self.kind} has no planar pose with one angle")
        frame = self.ee_frame(g, np.asarray(x_ref, dtype=float))
        if frame is None:
            raise FieldError("pose", f"{self.kind} has no end-effector frame")
        a = int(angular[0])
        x0 = self.pose_from_frame(g, np.asarray(point, dtype=float), np.asarray(frame[1], dtype=float))
        q_ref = np.asarray(q_ref, dtype=float)
        value = float(q_ref[fixed])
        periodic = bool(self.unbounded_joints(g)[fixed])

        def gap(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            x = np.repeat(x0[None, :], len(delta), axis=0)
            x[:, a] = x0[a] + delta
            ik = self.ik(g, x)
            h = np.real(ik.joints[..., fixed]) - value
            h = np.angle(np.exp(1j * h)) if periodic else h
            return h, ik.within_limits, np.real(ik.joints)

        delta = np.linspace(-np.pi, np.pi, samples + 1)
        h, ok, _ = gap(delta)
        # a crossing: both samples inside, a sign change, no jump (a wrapped angle)
        cross = ok[:-1] & ok[1:] & (np.sign(h[:-1]) != np.sign(h[1:])) & (np.abs(h[1:] - h[:-1]) < 1.0)
        k, w = np.nonzero(cross)
        if k.size == 0:
            return None
        lo, hi, h_lo = delta[k], delta[k + 1], h[k, w]
        for _ in range(SLICE_PICK_BISECTIONS):
            mid = 0.5 * (lo + hi)
            h_mid = gap(mid)[0][np.arange(len(mid)), w]
            left = np.sign(h_mid) == np.sign(h_lo)
            lo, h_lo = np.where(left, mid, lo), np.where(left, h_mid, h_lo)
            hi = np.where(left, hi, mid)
        d = 0.5 * (lo + hi)
        h_d, ok_d, q_d = gap(d)
        rows = np.arange(len(d))
        good = ok_d[rows, w] & (np.abs(h_d[rows, w]) <= 1e-9 * max(1.0, abs(value)))
        if not good.any():
            return None
        per = self.unbounded_joints(g).astype(bool)
        diff = q_d[rows, w] - q_ref
        diff = np.where(per, np.angle(np.exp(1j * diff)), diff)
        score = np.where(good, np.abs(d) + 1e-6 * np.abs(diff).max(axis=-1), np.inf)
        best = int(np.argmin(score))
        x = x0.copy()
        x[a] = x0[a] + d[best]
        end, _ = self._endpoint(g, EndpointSpec(pose=x, working_mode=int(w[best])), None, "pose")
        if end is None:
            return None
        q = end.joints.copy()
        q[fixed] = value  # within 1e-9 of it; the slice search wants it exactly
        return dataclasses.replace(end, joints=q)

    def wrap_joints(self, g: Any, q: np.ndarray) -> np.ndarray:
        """Joints ``(*batch, n)`` with the unbounded revolute ones brought into their one-turn
        limits (a planned path is continuous, so it may cross the +-pi seam; the lab plays
        and draws it wrapped)."""
        lo, hi = self.joint_limits(g)
        per = self.unbounded_joints(g).astype(bool)
        return np.where(per, lo + np.mod(q - lo, np.where(per, hi - lo, 1.0)), q)

    def _encircled(self, g: Any, q: np.ndarray, fixed: int, s: Endpoint) -> np.ndarray:
        """Cusps of the slice joint ``fixed`` = start's value around which the path, closed
        by the straight segment back to the start, winds. Only the cusp candidates (the
        reversals of the sampled singularity curves) that the loop winds around, or that lie
        within :data:`CUSP_NEAR` of the joint range from it, are refined (the refinement is
        the costly part); the winding is then decided on the refined cusps."""
        assert isinstance(self, CuspRobot)
        free = [i for i in range(q.shape[1]) if i != fixed]
        loop = q[:, free]
        lo, hi = self.joint_limits(g)
        per = self.unbounded_joints(g)[free].astype(bool)
        period = (hi - lo)[free]
        near = CUSP_NEAR * float(np.min(period))

        def copy_near(point: np.ndarray) -> np.ndarray:
            # the point's copy nearest to the path on the periodic axes
            return P.wrap_near(point[free], loop.mean(axis=0), per, period)

        def keep(candidate: np.ndarray) -> bool:
            c = copy_near(np.asarray(candidate, dtype=float))
            return P.winding_number(loop, c) != 0 or float(np.min(np.linalg.norm(loop - c, axis=-1))) < near

        value = float(s.joints[fixed])
        key = ("cusps", self.kind, g, fixed, value)
        with _CACHE_LOCK:
            memo = _CUSP_MEMO.setdefault(key, _CuspMemo())
            _CUSP_MEMO.move_to_end(key)
            while len(_CUSP_MEMO) > CACHE_SIZE:
                _CUSP_MEMO.popitem(last=False)
        with memo.lock:
            wanted = [c for c in memo.candidates if keep(c)] if memo.candidates is not None else None
            if wanted is None or any(not _seen(c, memo.tried) for c in wanted):
                seen: list[np.ndarray] = []

                def refine(candidate: np.ndarray) -> bool:
                    seen.append(np.array(candidate, dtype=float))
                    return not _seen(candidate, memo.tried) and keep(candidate)

                found = np.asarray(self.cusps(g, fixed, value, keep=refine), dtype=float)
                memo.tried.extend([c for c in seen if keep(c) and not _seen(c, memo.tried)])
                for c in found.reshape(-1, q.shape[1]):  # one cusp may come from two candidates
                    if all(np.abs(c - k).max() > 1e-6 for k in memo.cusps):
                        memo.cusps.append(c)
                memo.candidates = seen
            cusps = np.array(memo.cusps).reshape(-1, q.shape[1])
        wound = [c for c in cusps if P.winding_number(loop, copy_near(c)) != 0]
        return np.array(wound).reshape(-1, q.shape[1])


def _close(robot: Robot, a: np.ndarray, b: np.ndarray) -> bool:
    """Two real poses coincide (angles modulo 2 pi), relative to the design scale."""
    from robots._base import design_scale

    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    ang = np.array(robot.pose_angular)
    d = np.where(ang, (d + np.pi) % (2 * np.pi) - np.pi, d)
    return bool(np.max(np.abs(d)) <= 1e-6 * max(1.0, design_scale(robot.default_geometry)))


def _same_solution(robot: Robot, naive: PlanResult, e: Endpoint) -> bool:
    """The start's solution, tracked along the straight segment, is the goal's."""
    return _close(robot, naive.pose[-1], e.pose)


def _replace(r: PlanResult, **changes: Any) -> PlanResult:
    return dataclasses.replace(r, **changes)
