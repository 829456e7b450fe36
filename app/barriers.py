"""Interior-barrier computations (thesis ch. 7) as plain plans: validation of the REST body,
the run (in a Dask worker or inline), the JSON of the result and the exports.

``POST /robots/{kind}/barriers`` bodies:

- Stewart (7.3.1, 7.3.2) and 3RRR (7.3.3): ``grid`` {min, max, counts} over the task plane
  ((y, z) resp. (x, y)), ``r`` the manifold dimension (Stewart: 1 with beta fixed, 2 with
  beta passive), ``fixed`` coordinates (Stewart: x, alpha, and beta when r = 1), ``n_s``
  sweep points per joint axis, ``sigma_c``, ``sigma_m``, ``collisions``; Algorithms 5-8.
- HyReCRo (7.4): ``grid`` over (p_x, p_y) at z = 0, ``orientation`` "same" (7.20) or
  "rz90" (7.21), ``n_a`` draws per feasible region, ``collisions``, ``seed``. Its result
  also keeps the branch workspaces WS_i (R_f of branch i not empty at the node), which the
  JSON and the exports carry (:func:`barrier_json`, :func:`export_barriers`) and the walk of
  fig. 7.18 follows (:func:`branch_drag`).

Every body also takes ``time_budget_s`` (default 1200 s, at most 3600 s): like a workspace,
a barrier job must end; past its budget, or once cancelled, it returns the strips finished so
far (``"complete": false``). :class:`BarrierPlan` is a :class:`app.jobs.JobPlan` of kind
``"barriers"``: on a Dask worker its strips are spread over the whole cluster (the task
secedes and submits one sub-task per strip); inline (tests, scripts) they run in turn.

No maths here: :mod:`kinematics.barriers` does it, :mod:`robots._barriers` builds the problem.
"""

from __future__ import annotations

import io
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

import robots
from app.jobs.kinds import register_plan
from kinematics import FieldError, check_int, check_number
from kinematics.barriers import (
    BarrierParams,
    BarrierPoints,
    BarrierResult,
    CancelFn,
    ProgressFn,
    TaskGrid,
    assemble,
    find_barriers_strip,
    strips,
)
from kinematics.barriers.follow import grid_line
from kinematics.barriers.hyrecro import (
    BranchBarrierResult,
    BranchPosture,
    BranchWalk,
    HyReCRoSlice,
    barriers_from_masks,
    branch_masks_strip,
    branch_posture,
    walk_branch,
)
from robots._barriers import (
    DIMENSIONS,
    TASK_AXES,
    DragResult,
    NodeDetail,
    barrier_problem,
    drag,
    fixed_names,
    manifolds_at,
)

#: Largest grid of one job per axis (the thesis's largest is 400 x 400 nodes).
MAX_AXIS = 400
#: Sweep points per joint axis (thesis: 60 to 400) and feasible-region draws (thesis: 5000).
MAX_N_S = 1000
#: with 2D manifolds the sweep visits N_s^2 points on each of 15 planes (thesis: 60)
MAX_N_S_2D = 200
MAX_N_A = 20_000
#: Strips a job is cut into (progress and partial results come per strip).
STRIPS = 16
#: Time budget of a barrier job (seconds): default and largest.
DEFAULT_BUDGET_S = 1200.0
MAX_BUDGET_S = 3600.0
FORMATS = ("npz", "csv")
#: Largest |coordinate| of the grid and the fixed coordinates (metres, cm or rad).
COORD_MAX = 1000.0
ORIENTATIONS = {"same": np.eye(3), "rz90": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])}


def barrier_kinds() -> tuple[str, ...]:
    return (*TASK_AXES, "hyrecro")


@dataclass(frozen=True)
class BarrierOutcome:
    """A barrier job's result: the (possibly partial) :class:`BarrierResult`, the seconds it
    took and why it stopped (``"complete"``, ``"time"`` or ``"cancelled"``)."""

    result: BarrierResult
    seconds: float
    stopped: str


class _BarrierCodec:
    """:class:`app.jobs.ResultCodec` of a :class:`BarrierOutcome` (an npz file)."""

    def nbytes(self, outcome: BarrierOutcome) -> int:
        r = outcome.result
        extra = r.masks.nbytes if isinstance(r, BranchBarrierResult) else 0
        return int(
            r.counts.nbytes + r.barriers.point.nbytes * 2 + r.barriers.interior.nbytes + r.done.nbytes + extra
        )

    def save(self, outcome: BarrierOutcome, path: Path) -> None:
        r = outcome.result
        branches: dict[str, Any] = (
            {"masks": r.masks, "sigma": r.sigma} if isinstance(r, BranchBarrierResult) else {}
        )
        with open(path, "wb") as f:
            np.savez(
                f,
                **branches,
                lower=np.array(r.grid.lower),
                upper=np.array(r.grid.upper),
                counts_axes=np.array(r.grid.counts),
                counts=r.counts,
                point=r.barriers.point,
                direction=r.barriers.direction,
                interior=r.barriers.interior,
                done=r.done,
                seconds=np.array(outcome.seconds),
                stopped=np.array(outcome.stopped),
            )

    def load(self, path: Path) -> BarrierOutcome:
        z = np.load(path)
        grid = TaskGrid(
            tuple(z["lower"].tolist()), tuple(z["upper"].tolist()), tuple(z["counts_axes"].tolist())
        )
        points = BarrierPoints(z["point"], z["direction"], z["interior"])
        r = (
            BranchBarrierResult(grid, z["counts"], points, z["done"], z["masks"], z["sigma"])
            if "masks" in z.files
            else BarrierResult(grid, z["counts"], points, z["done"])
        )
        return BarrierOutcome(r, float(z["seconds"]), str(z["stopped"]))


@register_plan
@dataclass(frozen=True)
class BarrierPlan:
    """One validated barrier computation (plain data, sent to a worker): a
    :class:`app.jobs.JobPlan` of kind ``"barriers"``."""

    job_kind: ClassVar[str] = "barriers"
    export_formats: ClassVar[tuple[str, ...]] = FORMATS
    codec: ClassVar[Any] = _BarrierCodec()

    kind: str
    geometry: Mapping[str, Any] | None
    grid: TaskGrid
    axes: tuple[str, str]
    collisions: bool
    fixed: Mapping[str, float]
    params: BarrierParams
    orientation: str = "same"
    n_a: int = 5000
    seed: int = 0
    time_budget_s: float = DEFAULT_BUDGET_S
    deadline: float | None = None
    r: int = 1

    def problem(self) -> Any:
        g = robots.get(self.kind).geometry(self.geometry)
        if self.kind == "hyrecro":
            return HyReCRoSlice(g.g, ORIENTATIONS[self.orientation], self.n_a, self.seed, self.collisions)
        return barrier_problem(self.kind, g, self.fixed, self.collisions, self.r)

    def run(self, progress: ProgressFn | None = None, cancel: CancelFn | None = None) -> BarrierOutcome:
        return run_barrier_plan(self, progress, cancel)

    def result_json(self, outcome: BarrierOutcome) -> dict[str, Any]:
        out = barrier_json(outcome.result, self, outcome.seconds)
        out["stopped"] = outcome.stopped
        return out

    def fraction(self, outcome: BarrierOutcome) -> float:
        """The fraction of the grid's rows computed."""
        return round(float(outcome.result.done.mean()), 6)

    def export(self, outcome: BarrierOutcome, fmt: str, subset: str = "all") -> tuple[bytes, str]:
        if subset != "all":
            raise FieldError("subset", "barrier results have one subset: 'all'")
        return export_barriers(outcome.result, self, fmt)


def _axis_pair(v: object, name: str) -> list[Any] | tuple[Any, ...]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise FieldError(f"grid.{name}", "must be a list of 2 entries (one per task axis)")
    return v


def _grid(body: Mapping[str, Any]) -> TaskGrid:
    grid = body.get("grid")
    if not isinstance(grid, Mapping):
        raise FieldError("grid", "required: {min: [a, b], max: [a, b], counts: [n1, n2]}")
    lo, hi, counts = (_axis_pair(grid.get(name), name) for name in ("min", "max", "counts"))
    lo_f = [check_number(v, f"grid.min[{i}]", -COORD_MAX, COORD_MAX) for i, v in enumerate(lo)]
    hi_f = [check_number(v, f"grid.max[{i}]", -COORD_MAX, COORD_MAX) for i, v in enumerate(hi)]
    n = [check_int(v, f"grid.counts[{i}]", 2, MAX_AXIS) for i, v in enumerate(counts)]
    for i in range(2):
        if not hi_f[i] > lo_f[i]:
            raise FieldError(f"grid.max[{i}]", "must be above grid.min")
    return TaskGrid(tuple(lo_f), tuple(hi_f), tuple(n))


#: request fields that one kind of analysis does not read: the HyReCRo's (Algorithm 2 draws
#: per feasible region) and the sweep's (Algorithm 5, the Stewart and the 3RRR)
NOT_USED = {
    "hyrecro": ("r", "fixed", "n_s", "sigma_c", "sigma_m"),
    "sweep": ("orientation", "n_a", "seed"),
}
APPLIES = {name: "Stewart and 3RRR only" for name in NOT_USED["hyrecro"]} | {
    name: "HyReCRo only" for name in NOT_USED["sweep"]
}


def plan_barriers(kind: str, body: Mapping[str, Any]) -> BarrierPlan:
    """Validate a barrier request; FieldError names the offending field."""
    if kind not in barrier_kinds():
        raise FieldError(
            "kind", f"no interior-barrier analysis for {kind!r} (have {', '.join(barrier_kinds())})"
        )
    robot = robots.get(kind)
    robot.geometry(body.get("geometry"))  # validates the overrides
    grid = _grid(body)
    collisions = body.get("collisions", kind == "hyrecro")
    if not isinstance(collisions, bool):
        raise FieldError("collisions", "must be true or false")
    budget = check_number(
        body.get("time_budget_s", DEFAULT_BUDGET_S), "time_budget_s", 0.0, MAX_BUDGET_S, open_lo=True
    )
    # a parameter of the other analysis would be ignored whatever its value (a seed of
    # 10**30 for the 3RRR was accepted): refused, naming it
    for name in NOT_USED["hyrecro" if kind == "hyrecro" else "sweep"]:
        if body.get(name) is not None:
            raise FieldError(name, f"not a parameter of the {kind} barriers ({APPLIES[name]})")
    if kind == "hyrecro":
        orientation = body.get("orientation", "same")
        if orientation not in ORIENTATIONS:
            raise FieldError("orientation", f"must be one of {', '.join(ORIENTATIONS)}")
        n_a = check_int(body.get("n_a", 5000), "n_a", 1, MAX_N_A)
        seed = check_int(body.get("seed", 0), "seed", 0, 2**31 - 1)
        return BarrierPlan(
            kind,
            body.get("geometry"),
            grid,
            ("px", "py"),
            collisions,
            {},
            BarrierParams(),
            orientation,
            n_a,
            seed,
            budget,
        )
    r = check_int(body.get("r", 1), "r", 1, 2)
    if r not in DIMENSIONS[kind]:
        raise FieldError("r", f"{kind} has manifold dimensions {', '.join(map(str, DIMENSIONS[kind]))}")
    fixed = body.get("fixed") or {}
    if not isinstance(fixed, Mapping):
        raise FieldError("fixed", "must be an object {name: value}")
    for name, v in fixed.items():
        if name not in fixed_names(kind, r):
            have = ", ".join(fixed_names(kind, r)) or "none"
            raise FieldError(f"fixed.{name}", f"not a fixed coordinate of {kind} with r = {r} (have {have})")
        check_number(v, f"fixed.{name}", -COORD_MAX, COORD_MAX)
    n_s = check_int(body.get("n_s", 200 if r == 1 else 60), "n_s", 3, MAX_N_S if r == 1 else MAX_N_S_2D)
    sigma_c = check_number(body.get("sigma_c", 1.5), "sigma_c", 1.0, 100.0)
    sigma_m = check_number(body.get("sigma_m", 15.0 if kind == "stewart" else 2.0), "sigma_m", 1.0, 100.0)
    plan = BarrierPlan(
        kind,
        body.get("geometry"),
        grid,
        TASK_AXES[kind],
        collisions,
        dict(fixed),
        BarrierParams(n_s, sigma_c, sigma_m),
        time_budget_s=budget,
        r=r,
    )
    plan.problem()  # geometry-level checks now (e.g. a fixed coordinate the problem refuses)
    return plan


def _strip(plan: BarrierPlan, a: int, b: int) -> Any:
    """One strip of a plan (a Dask sub-task, or a step of the inline run)."""
    problem = plan.problem()
    if plan.kind == "hyrecro":
        return branch_masks_strip(problem, plan.grid, a, b)
    return find_barriers_strip(problem, plan.grid, plan.params, a, b)


def _cluster() -> Any:
    """The Dask client of the worker running this task (seceded), or None outside a worker."""
    try:
        from distributed import get_worker, worker_client
    except ImportError:  # pragma: no cover - distributed is a dependency
        return None
    try:
        get_worker()
    except ValueError:
        return None
    return worker_client(separate_thread=True)


def run_barrier_plan(
    plan: BarrierPlan, progress: ProgressFn | None = None, cancel: CancelFn | None = None
) -> BarrierOutcome:
    """Run a plan strip by strip (over the cluster when called on a worker); past the
    deadline or on cancellation the strips done so far are the (partial) result."""
    t0 = time.perf_counter()
    end = plan.deadline if plan.deadline is not None else time.time() + plan.time_budget_s
    spans = strips(plan.grid.counts[0], STRIPS)
    finished: dict[tuple[int, int], Any] = {}
    stopped = "complete"

    def stop() -> str | None:
        if cancel is not None and cancel():
            return "cancelled"
        return "time" if time.time() > end else None

    ctx = _cluster()
    if ctx is None:
        for a, b in spans:
            if (why := stop()) is not None:
                stopped = why
                break
            finished[(a, b)] = _strip(plan, a, b)
            if progress is not None:
                progress(len(finished) / len(spans))
    else:
        from distributed import as_completed

        with ctx as client:
            futures = {client.submit(_strip, plan, a, b, pure=False): (a, b) for a, b in spans}
            try:
                for fut in as_completed(list(futures), timeout=max(1.0, end - time.time())):
                    finished[futures[fut]] = fut.result()
                    if progress is not None:
                        progress(len(finished) / len(spans))
                    if (why := stop()) is not None and len(finished) < len(spans):
                        stopped = why
                        break
            except TimeoutError:
                stopped = "time"
            finally:
                for f in futures:
                    if not f.done():
                        f.cancel()
    return BarrierOutcome(_assemble(plan, finished), time.perf_counter() - t0, stopped)


def _assemble(plan: BarrierPlan, finished: Mapping[tuple[int, int], Any]) -> BarrierResult:
    if plan.kind == "hyrecro":
        sigma = np.array(plan.problem().branches())
        masks = np.zeros((*plan.grid.counts, len(sigma)), dtype=bool)
        done = np.zeros(plan.grid.counts[0], dtype=bool)
        for (a, b), m in finished.items():
            masks[a:b] = m
            done[a:b] = True
        return barriers_from_masks(plan.grid, masks, done, sigma)
    return assemble(plan.grid, [finished[k] for k in sorted(finished)])


def barrier_json(r: BarrierResult, plan: BarrierPlan, seconds: float | None = None) -> dict[str, Any]:
    """The result as JSON: the grid, N(g) per node (``manifolds``, 0 outside the workspace;
    for the HyReCRo the number of branches with a non-empty R_f), the workspace cells, and
    the barrier points with their forbidden directions (unit vectors) and kind.

    HyReCRo results add ``branches``: ``sigma`` [[sigma1, sigma2], ...] (sigma1 = 0 in Case
    2), ``nodes`` (the size of each WS_i) and ``workspace`` (per branch, n_x lists of n_y
    booleans: R_f of that branch not empty at the node), and ``barriers.branches``: per
    barrier point, per branch, whether it stops that branch's move."""
    b = r.barriers
    norm = np.linalg.norm(b.direction, axis=-1, keepdims=True)
    unit = b.direction / np.where(norm > 0, norm, 1.0)
    out: dict[str, Any] = {
        "kind": plan.kind,
        "r": plan.r,
        "axes": list(plan.axes),
        "grid": {
            "min": list(plan.grid.lower),
            "max": list(plan.grid.upper),
            "counts": list(plan.grid.counts),
        },
        "manifolds": r.counts.tolist(),
        "workspace_nodes": int((r.counts > 0).sum()),
        "complete": bool(r.done.all()),
        "rows_done": int(r.done.sum()),
        "barriers": {
            "point": np.round(b.point, 9).tolist(),
            "forbidden": np.round(unit, 9).tolist(),
            "interior": b.interior.tolist(),
        },
        "boundary_points": int((~b.interior).sum()),
        "interior_points": int(b.interior.sum()),
    }
    if isinstance(r, BranchBarrierResult):
        out["branches"] = {
            "sigma": r.sigma.tolist(),
            "nodes": r.masks.sum(axis=(0, 1)).tolist(),
            "workspace": np.moveaxis(r.masks, -1, 0).tolist(),
        }
        out["barriers"]["branches"] = r.blocked().tolist()
    if seconds is not None:
        out["seconds"] = round(float(seconds), 3)
    return out


def export_barriers(r: BarrierResult, plan: BarrierPlan, fmt: str) -> tuple[bytes, str]:
    """``npz`` (grid, manifolds per node, barrier points and directions) or ``csv`` (one row
    per barrier point: the two task coordinates, the forbidden direction, interior 0/1).

    HyReCRo: the npz adds ``branch_sigma (n_b, 2)`` (sigma1, sigma2 of each branch),
    ``branch_masks (n_x, n_y, n_b)`` (WS_i: R_f of branch i not empty at the node) and
    ``blocked (n_points, n_b)`` (the branches each barrier point stops); the csv adds one
    0/1 column per branch, ``blocks_<sigma1>_<sigma2>``, the same as ``blocked``."""
    b = r.barriers
    if fmt == "npz":
        buf = io.BytesIO()
        extra: dict[str, Any] = (
            {"branch_sigma": r.sigma, "branch_masks": r.masks, "blocked": r.blocked()}
            if isinstance(r, BranchBarrierResult)
            else {}
        )
        np.savez_compressed(
            buf,
            **extra,
            axes=np.array(plan.axes),
            grid_min=np.array(plan.grid.lower),
            grid_max=np.array(plan.grid.upper),
            counts=np.array(plan.grid.counts),
            manifolds=r.counts,
            done=r.done,
            point=b.point,
            direction=b.direction,
            interior=b.interior,
        )
        return buf.getvalue(), "application/octet-stream"
    if fmt == "csv":
        a0, a1 = plan.axes
        header = f"{a0},{a1},d{a0},d{a1},interior"
        direction = np.where(b.direction == 0, 0.0, b.direction)  # no "-0" in the file
        cols = [b.point, direction, b.interior[:, None].astype(float)]
        if isinstance(r, BranchBarrierResult):
            header += "".join(f",blocks_{s1}_{s2}" for s1, s2 in r.sigma.tolist())
            cols.append(r.blocked().astype(float))
        data = np.hstack(cols)
        text = io.StringIO()
        np.savetxt(text, data, delimiter=",", header=header, comments="", fmt="%.9g")
        return text.getvalue().encode(), "text/csv"
    raise FieldError("format", "must be 'npz' or 'csv'")


def node_detail(plan: BarrierPlan, t: np.ndarray) -> NodeDetail:
    """The manifolds of a Stewart or 3RRR plan at ``t (2,)`` (Algorithms 5-6)."""
    if plan.kind == "hyrecro":
        raise FieldError("kind", "the HyReCRo barriers use feasible regions, not manifolds")
    return manifolds_at(plan.kind, plan.problem(), np.asarray(t, dtype=float), plan.params)


def drag_path(plan: BarrierPlan, start: np.ndarray, manifold: int, target: np.ndarray) -> DragResult:
    """The task point of a Stewart or 3RRR plan moved from ``start`` on ``manifold`` towards
    ``target`` over the plan's grid, stopping where the manifold vanishes (fig. 7.18)."""
    if plan.kind == "hyrecro":
        raise FieldError("kind", "the HyReCRo barriers use feasible regions, not manifolds")
    return drag(
        plan.kind,
        plan.problem(),
        plan.grid,
        plan.params,
        np.asarray(start, dtype=float),
        int(manifold),
        np.asarray(target, dtype=float),
    )


#: the seed of the draws of a walk (after the plan's own seed): one drag gives one answer
DRAG_STREAM = 718


def _branch_plan(
    plan: BarrierPlan, result: BarrierResult
) -> tuple[HyReCRoSlice, BranchBarrierResult, np.random.Generator]:
    if plan.kind != "hyrecro" or not isinstance(result, BranchBarrierResult):
        raise FieldError("kind", "a walk on an IK branch needs a HyReCRo barrier result")
    return plan.problem(), result, np.random.default_rng([plan.seed, DRAG_STREAM])


def nearest_node(plan: BarrierPlan, t: np.ndarray) -> tuple[int, int]:
    """The index of the plan's grid node nearest ``t (2,)``."""
    t = np.asarray(t, dtype=float)
    i, j = grid_line(plan.grid, t, t)[0]
    return i, j


def branch_pose(plan: BarrierPlan, result: BarrierResult, t: np.ndarray, branch: int) -> BranchPosture:
    """A posture of IK branch ``branch`` (index into the result's ``sigma``) of a HyReCRo
    plan with foot B at the grid node nearest ``t (2,)``: a point of R_f there (7.4.1)."""
    s, _, rng = _branch_plan(plan, result)
    return branch_posture(s, plan.grid.node(nearest_node(plan, t)), int(branch), rng)


def branch_drag(
    plan: BarrierPlan, result: BarrierResult, start: np.ndarray, branch: int, target: np.ndarray
) -> BranchWalk:
    """Foot B of a HyReCRo plan moved on IK branch ``branch`` from ``start`` towards
    ``target`` over the result's branch workspaces, stopping at the last node of WS_i
    (fig. 7.18), posed there."""
    s, r, rng = _branch_plan(plan, result)
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    return walk_branch(s, plan.grid, start, int(branch), target, r.masks, rng)


#: task box and sweep of the lab's default run per kind (the boxes of 7.3.1, 7.3.3, 7.4.2)
LAB_DEFAULTS: dict[str, dict[str, Any]] = {
    "stewart": {"min": [-0.41, 0.41], "max": [0.15, 0.81], "n_s": 100},
    "3rrr": {"min": [0.0, -0.19], "max": [0.5, 0.41], "n_s": 120},
    "hyrecro": {"min": [-80.0, -50.0], "max": [80.0, 50.0], "n_a": 2000},
}


def lab_body(
    kind: str, nodes: int, collisions: bool, geometry: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The barrier request the lab sends for ``kind`` with ``nodes`` per task axis, for the
    tab's design ``geometry`` (the default design when None)."""
    d = LAB_DEFAULTS[kind]
    body: dict[str, Any] = {"grid": {"min": d["min"], "max": d["max"], "counts": [nodes, nodes]}}
    body.update({k: v for k, v in d.items() if k in ("n_s", "n_a")})
    body["collisions"] = bool(collisions)
    if geometry is not None:
        body["geometry"] = dict(geometry)
    return body


def forbidden_arrows(r: BarrierResult, length: float) -> list[np.ndarray]:
    """One segment ``(2, 2)`` per interior barrier point, from the point ``length`` along its
    forbidden direction (the red vectors of fig. 7.9)."""
    b = r.interior
    norm = np.linalg.norm(b.direction, axis=-1, keepdims=True)
    unit = b.direction / np.where(norm > 0, norm, 1.0)
    return [np.stack([p, p + length * u]) for p, u in zip(b.point, unit, strict=True)]
