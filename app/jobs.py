"""Workspace jobs on dask.distributed (thesis ch. 6 as cancellable background work).

:class:`JobManager` owns a ``distributed.Client``: by default on a ``LocalCluster`` started
with the server (2 worker processes, 1 thread each, no dashboard), or on an existing cluster
given by ``--dask-scheduler tcp://host:port`` (its workers must have this package installed).
It is created by :func:`install` (no cluster at import), started at launch by ``python -m app``
(:meth:`JobManager.start_in_background`) or lazily on the first job, and closed by the app's
lifespan.

A job is a :class:`WorkspacePlan` (plain data, validated once on submission, so bad input is
a 422 and never a failed job) run by :func:`run_plan` on a worker. The worker reports progress
and polls for cancellation through the scheduler's metadata store (every ``POLL_S``); a
cancelled job returns the partial workspace. Any exception inside a job (or a dead worker)
makes that job ``failed`` with the message; the server is untouched.

Design sweeps (5.3.2, 6.2.1.3): one geometric parameter over a list of values, one job per
value, all submitted at once so they fan out over the cluster's workers.
"""

from __future__ import annotations

import io
import threading
import time
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

import robots
from app.results import ResultStore
from kinematics import FieldError, check_int, check_number
from kinematics import workspace as W
from robots._workspace import WorkspaceSpec, orientation_names

if TYPE_CHECKING:
    from fastapi import FastAPI

    from app.settings import Settings

Method = Literal["uniform", "beta", "gg"]
JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]

#: Limits of one job (a job must end: every run has a time budget).
MAX_TIME_BUDGET_S = 3600.0
DEFAULT_GG_BUDGET_S = 600.0
DEFAULT_POINTS = 100_000
MAX_POINTS = 50_000_000
#: Most values in one design sweep (one job each).
MAX_SWEEP_VALUES = 64
#: Finished jobs kept in memory (the oldest finished ones are forgotten first).
MAX_JOBS = 200
#: How often a worker reports progress / checks for cancellation (seconds).
POLL_S = 0.2
#: Runs of one job: a worker dying once restarts it (visibly); a second death fails it.
MAX_ATTEMPTS = 2
#: Shortest run of a job whose deadline passed while it was queued or set up (seconds).
MIN_RUN_S = 0.3


# ----------------------------------------------------------------------------- plans


@dataclass(frozen=True)
class WorkspacePlan:
    """One validated workspace computation (plain data, sent to a worker)."""

    kind: str
    geometry: Mapping[str, Any] | None
    spec: WorkspaceSpec
    box_lo: tuple[float, ...]
    box_hi: tuple[float, ...]
    cells: tuple[int, ...]
    method: Method
    beta: float | None
    points: int | None
    time_budget_s: float
    gg: W.GGParams
    seed: int
    cell_capacity: int
    axes: tuple[str, ...] = ()
    joint_names: tuple[str, ...] = ()
    #: wall-clock time (``time.time()``) by which the run must end: the time budget counts
    #: from the request (the click in the lab), queueing and set-up included
    deadline: float | None = None

    def build(self) -> tuple[W.Problem, W.CellGrid]:
        robot = robots.get(self.kind)
        g = robot.geometry(self.geometry)
        return robot.workspace_problem(g, self.spec), W.grid_from(self.box_lo, self.box_hi, self.cells)


def _box_entry(box: Mapping[str, Any], name: str) -> list[Any]:
    """``box.<name>``: a non-empty list with one entry per workspace axis (else FieldError)."""
    v = box.get(name)
    if not isinstance(v, list | tuple) or not v:
        raise FieldError(f"box.{name}", "required: a list with one entry per workspace axis")
    return list(v)


def plan_workspace(kind: str, body: Mapping[str, Any]) -> WorkspacePlan:
    """Validate a workspace request (the JSON of ``POST /robots/{kind}/workspace``, already
    structurally checked by pydantic); FieldError names the offending field."""
    robot = robots.get(kind)
    g = robot.geometry(body.get("geometry"))
    box = body.get("box") or {}
    lo, hi, cells = (_box_entry(box, name) for name in ("min", "max", "cells"))
    spec = WorkspaceSpec(
        type=body.get("type", "reachable"),
        orientation=body.get("orientation"),
        tolerance=body.get("tolerance"),
        constraint=body.get("constraint", "inequalities"),
        collisions=bool(body.get("collisions", True)),
        box_lo=tuple(float(v) for v in lo),
        box_hi=tuple(float(v) for v in hi),
        coordinates=body.get("coordinates", "actuated"),
    )
    problem = robot.workspace_problem(g, spec)  # validates type/orientation/tolerance now
    # a robot may refuse a map only when it runs (e.g. a too slow FK): probe it once here
    problem.map(problem.space.sample(np.random.default_rng(0), 2))
    axes = problem.axes
    for name, v in (("min", lo), ("max", hi), ("cells", cells)):
        if len(v) != len(axes):
            raise FieldError(f"box.{name}", f"needs {len(axes)} entries, one per axis {list(axes)}")
    grid = W.grid_from(lo, hi, cells)
    method = body.get("method", "gg")
    if method not in ("uniform", "beta", "gg"):
        raise FieldError("method", "must be 'uniform', 'beta' or 'gg'")
    beta = body.get("beta")
    if beta is not None and method != "beta":
        raise FieldError("beta", "only with method 'beta' (GG seeds use gg.seed_beta)")
    if method == "beta":
        beta = W.check_beta(0.1 if beta is None else beta, "beta")
    points = body.get("points")
    budget = body.get("time_budget_s")
    if points is not None:
        check_int(points, "points", 1, MAX_POINTS)
    if budget is not None:
        check_number(budget, "time_budget_s", 0.0, MAX_TIME_BUDGET_S, open_lo=True)
    if method != "gg" and points is None and budget is None:
        points = DEFAULT_POINTS
    if budget is None:
        budget = DEFAULT_GG_BUDGET_S if method == "gg" or points is not None else None
    gg_body = dict(body.get("gg") or {})
    if gg_body and method != "gg":
        raise FieldError("gg", "only with method 'gg'")
    try:
        gg = W.GGParams(**gg_body)
    except TypeError as exc:
        raise FieldError("gg", str(exc)) from None
    capacity = body.get("cell_capacity", gg.Nc if method == "gg" else 10)
    check_int(capacity, "cell_capacity", 1, 1000)
    if grid.size * (gg.Nc if method == "gg" else capacity) > W.MAX_SLOTS:
        raise FieldError("box.cells", f"cells x points per cell must be <= {W.MAX_SLOTS}")
    seed = body.get("seed", 0)
    check_int(seed, "seed", 0, 2**63 - 1)
    return WorkspacePlan(
        kind=kind,
        geometry=body.get("geometry"),
        spec=spec,
        box_lo=tuple(float(v) for v in lo),
        box_hi=tuple(float(v) for v in hi),
        cells=tuple(int(c) for c in cells),
        method=method,
        beta=beta,
        points=points,
        time_budget_s=float(budget) if budget is not None else MAX_TIME_BUDGET_S,
        gg=gg,
        seed=int(seed),
        cell_capacity=int(capacity),
        axes=tuple(axes),
        joint_names=tuple(problem.space.names),
    )


def suggest_box(
    kind: str,
    body: Mapping[str, Any],
    samples: int = 20_000,
    *,
    around: tuple[Sequence[float], float] | None = None,
    time_limit_s: float | None = None,
) -> dict[str, list]:
    """A box B around a quick classical sample of the workspace described by ``body`` (its
    ``box`` is ignored), for callers that do not know the extent (the lab).

    ``constraint="solve"`` samples the task-space axes: their box comes from the reachable
    workspace sampled through the FK, or, for a robot whose FK is too slow to sample (the
    Stewart), from IK samples in the cube ``around = (centre, half-width)`` (e.g. the current
    position and the robot's size). ``time_limit_s`` stops the sampling early (after at least
    one batch with a valid point)."""
    robot = robots.get(kind)
    g = robot.geometry(body.get("geometry"))
    probe = dict(body)
    spec = WorkspaceSpec(
        type=probe.get("type", "reachable"),
        orientation=probe.get("orientation"),
        tolerance=probe.get("tolerance"),
        constraint=probe.get("constraint", "inequalities"),
        collisions=bool(probe.get("collisions", True)),
        coordinates=probe.get("coordinates", "actuated"),
    )
    if spec.type == "constant-orientation" and spec.constraint == "solve":
        axes = robot.workspace_axes()
        try:  # the independent coordinates may be the position itself: bound the reachable one
            reach = robot.workspace_problem(g, WorkspaceSpec(collisions=spec.collisions))
            lo, hi = _sampled_box(reach, samples, time_limit_s)
        except FieldError as exc:
            if exc.field != "constraint" or around is None:
                raise
            centre, half = np.asarray(around[0], dtype=float)[: len(axes)], float(around[1])
            lo, hi = centre - half, centre + half
            # few samples of a large cube hit the workspace: search again in the box they
            # give, grown by half its size on every side
            limit = None if time_limit_s is None else time_limit_s / 2
            spec = replace(spec, box_lo=tuple(lo), box_hi=tuple(hi))
            lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, limit, beta=None)
            lo, hi = lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo)
            time_limit_s = limit
        spec = replace(spec, box_lo=tuple(lo), box_hi=tuple(hi))
        lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, time_limit_s, beta=None)
        d = len(axes)
        lo, hi = lo[:d], hi[:d]
    else:
        lo, hi = _sampled_box(robot.workspace_problem(g, spec), samples, time_limit_s)
    return {"min": [float(v) for v in lo], "max": [float(v) for v in hi]}


def workspace_modes(kind: str, geometry: Mapping[str, Any] | None = None) -> list[tuple[str, str]]:
    """The ``(type, constraint)`` pairs the robot can compute (a robot may refuse one, e.g.
    the Stewart refuses sampling its joints through the 40-path FK), each probed on two
    samples; a reachable workspace has no constraint (``""``)."""
    robot = robots.get(kind)
    g = robot.geometry(geometry)
    axes = robot.workspace_axes()
    x0 = np.zeros(len(robot.pose_names))
    orientation = {n: float(x0[robot.pose_names.index(n)]) for n in orientation_names(robot)}
    candidates = [("reachable", "", WorkspaceSpec())]
    if orientation:
        for constraint in ("inequalities", "solve"):
            spec = WorkspaceSpec(
                type="constant-orientation",
                orientation=orientation,
                constraint=constraint,
                box_lo=(0.0,) * len(axes),
                box_hi=(1.0,) * len(axes),
            )
            candidates.append(("constant-orientation", constraint, spec))
    out = []
    for type_, constraint, spec in candidates:
        try:
            problem = robot.workspace_problem(g, spec)
            problem.map(problem.space.sample(np.random.default_rng(0), 2))
        except FieldError:
            continue
        out.append((type_, constraint))
    return out


def _sampled_box(
    problem: W.Problem, samples: int, time_limit_s: float | None, beta: float | None = 0.1
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`kinematics.workspace.bounding_box` of up to ``samples`` samples, drawn in
    batches of 2,000 until ``time_limit_s`` (the union of the batches' boxes)."""
    if time_limit_s is None:
        return W.bounding_box(problem, samples, beta=beta)
    end = time.monotonic() + time_limit_s
    boxes: list[tuple[np.ndarray, np.ndarray]] = []
    done = 0
    while done < samples and (not boxes or time.monotonic() < end):
        n = min(2000, samples - done)
        try:
            boxes.append(W.bounding_box(problem, n, seed=len(boxes) + done, beta=beta))
        except FieldError as exc:
            if exc.field != "box":  # not just "no valid point in this batch"
                raise
        done += n
    if not boxes:
        raise FieldError("box", f"no valid point among {done} samples: give the box explicitly")
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def _sweep_bodies(
    kind: str, body: Mapping[str, Any], parameter: str, values: Sequence[float]
) -> list[dict[str, Any]]:
    """``body`` once per value of geometry ``parameter``; an invalid design is a FieldError
    naming ``values.<i>`` (and the value)."""
    robot = robots.get(kind)
    if not values:
        raise FieldError("values", "must not be empty")
    if len(values) > MAX_SWEEP_VALUES:
        raise FieldError("values", f"at most {MAX_SWEEP_VALUES} values")
    base = dict(body.get("geometry") or {})
    if parameter not in robot.geometry(base).__dataclass_fields__:
        names = sorted(robot.geometry(base).__dataclass_fields__)
        raise FieldError("parameter", f"unknown geometry field; expected one of {names}")
    bodies = []
    for i, v in enumerate(values):
        geometry = {**base, parameter: v}
        try:
            robot.geometry(geometry)
        except FieldError as exc:
            raise FieldError(
                f"values.{i}", f"{parameter} = {v:g} is not a valid design: {exc.message}"
            ) from None
        bodies.append({**body, "geometry": geometry})
    return bodies


def plan_sweep(
    kind: str, body: Mapping[str, Any], parameter: str, values: Sequence[float]
) -> list[WorkspacePlan]:
    """One plan per value of geometry ``parameter`` (the rest of ``body`` shared)."""
    plans = []
    for i, b in enumerate(_sweep_bodies(kind, body, parameter, values)):
        try:
            plans.append(plan_workspace(kind, b))
        except FieldError as exc:
            if exc.field.startswith("geometry"):
                raise FieldError(f"values.{i}", exc.message) from None
            raise
    return plans


def suggest_sweep_box(
    kind: str,
    body: Mapping[str, Any],
    parameter: str,
    values: Sequence[float],
    samples: int = 20_000,
    **options: Any,
) -> dict[str, list]:
    """One box B holding every design of a sweep (the union of :func:`suggest_box`, with
    its keyword ``options``, over the values), so that all of them share one grid and their
    boundaries can be overlaid."""
    bodies = _sweep_bodies(kind, body, parameter, values)
    boxes = [suggest_box(kind, b, samples, **options) for b in bodies]
    return {
        "min": [float(v) for v in np.min([b["min"] for b in boxes], axis=0)],
        "max": [float(v) for v in np.max([b["max"] for b in boxes], axis=0)],
    }


def sweep_values(start: float, stop: float, count: float, max_count: int = MAX_SWEEP_VALUES) -> list[float]:
    """``count`` evenly spaced values from ``start`` to ``stop`` (both included), for a sweep
    typed as a range; FieldError names ``from``, ``to`` or ``count``."""
    for name, v in (("from", start), ("to", stop)):
        if not np.isfinite(v):
            raise FieldError(name, "must be a finite number")
    if not start < stop:
        raise FieldError("to", f"must be greater than 'from' (got from = {start:g}, to = {stop:g})")
    if not np.isfinite(count) or int(count) != count or not 2 <= count <= max_count:
        raise FieldError("count", f"must be a whole number from 2 to {max_count} (got {count:g})")
    return [float(v) for v in np.linspace(start, stop, int(count))]


def sweep_range(
    kind: str, geometry: Mapping[str, Any] | None, parameter: str, spread: float = 0.2
) -> tuple[float, float]:
    """A default range around the current value of geometry ``parameter``: +-``spread``
    relative (absolute if the value is 0), each end halved towards the value until the design
    is valid (the value itself when no nearby design is)."""
    robot = robots.get(kind)
    v = float(getattr(robot.geometry(geometry), parameter))
    step = spread * (abs(v) or 1.0)
    ends = []
    for sign in (-1.0, 1.0):
        end = v
        for k in range(12):
            trial = float(f"{v + sign * step / 2**k:.6g}")  # readable in the GUI
            try:
                robot.geometry({**(geometry or {}), parameter: trial})
            except FieldError:
                continue
            end = trial
            break
        ends.append(end)
    return ends[0], ends[1]


def run_plan(
    plan: WorkspacePlan,
    progress: W.ProgressFn | None = None,
    cancel: W.CancelFn | None = None,
) -> W.WorkspaceResult:
    """Run one plan (in a worker, or inline in tests and scripts)."""
    problem, grid = plan.build()
    if plan.method == "gg":
        return W.gaussian_growth(
            problem,
            grid,
            plan.gg,
            time_budget_s=plan.time_budget_s,
            max_points=plan.points,
            seed=plan.seed,
            progress=progress,
            cancel=cancel,
        )
    return W.monte_carlo(
        problem,
        grid,
        beta=plan.beta if plan.method == "beta" else None,
        points=plan.points,
        time_budget_s=plan.time_budget_s,
        capacity=plan.cell_capacity,
        seed=plan.seed,
        progress=progress,
        cancel=cancel,
    )


def _task(plan: WorkspacePlan, job_id: str) -> W.WorkspaceResult:
    """The Dask task: run ``plan`` reporting progress and honouring cancellation, both via
    the scheduler's metadata store (``["parolab", id, "progress" | "cancel"]``)."""
    from distributed import get_client

    client = get_client()
    key = ["parolab", job_id, "attempts"]
    attempt = int(client.get_metadata(key, default=0)) + 1
    client.set_metadata(key, attempt)
    if attempt > MAX_ATTEMPTS:
        raise WorkerDied(f"the worker running this job died {attempt - 1} times; not retried again")
    client.set_metadata(["parolab", job_id, "started"], time.time())
    client.set_metadata(["parolab", job_id, "progress"], 0.0)
    last = {"p": 0.0, "c": 0.0, "cancelled": False}

    def progress(fraction: float) -> None:
        now = time.monotonic()
        if now - last["p"] >= POLL_S:
            last["p"] = now
            client.set_metadata(["parolab", job_id, "progress"], float(fraction))

    def cancel() -> bool:
        now = time.monotonic()
        if not last["cancelled"] and now - last["c"] >= POLL_S:
            last["c"] = now
            flag = client.get_metadata(["parolab", job_id, "cancel"], default=False)
            last["cancelled"] = bool(flag)
        return bool(last["cancelled"])

    if plan.deadline is not None:
        left = max(MIN_RUN_S, plan.deadline - time.time())
        plan = replace(plan, time_budget_s=min(plan.time_budget_s, left))
    result = run_plan(plan, progress, cancel)
    client.set_metadata(["parolab", job_id, "progress"], 1.0)
    return result


# ----------------------------------------------------------------------------- manager


class JobNotFound(KeyError):
    pass


class JobNotReady(RuntimeError):
    pass


class ClusterUnavailable(RuntimeError):
    pass


class WorkerDied(RuntimeError):
    """A job's worker died more often than :data:`MAX_ATTEMPTS` allows."""


class QueueFull(RuntimeError):
    """Too many queued or running jobs (per client or in total); retry after
    ``retry_after`` seconds."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


@dataclass
class _Job:
    id: str
    plan: WorkspacePlan | None
    future: Any = None
    created: float = field(default_factory=time.time)
    children: list[str] = field(default_factory=list)
    sweep: dict[str, Any] | None = None
    error: str | None = None
    cancel_requested: bool = False
    finished: bool = False
    #: client address that submitted the job (per-client queue cap)
    owner: str = ""
    #: result_json of the collected result and its stop reason (the arrays are in the store)
    summary: dict[str, Any] | None = None
    stopped: str | None = None
    fraction: float = 0.0
    attempts: int = 1

    @property
    def active(self) -> bool:
        """Queued or running (a local check: no scheduler round trip)."""
        return self.sweep is None and not self.finished and self.future is not None and not self.future.done()


class JobManager:
    """Submit, watch, cancel and fetch workspace jobs on a Dask cluster."""

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        security: Any = None,
        n_workers: int = 2,
        processes: bool = True,
        threads_per_worker: int = 1,
        max_per_client: int = MAX_SWEEP_VALUES,
        max_total: int = 2 * MAX_SWEEP_VALUES,
        results_budget_bytes: int = 512 * 1024 * 1024,
        data_dir: str | None = None,
    ) -> None:
        self.scheduler = scheduler
        #: mutual-TLS credentials (``app.dask_tls``): given for ``scheduler``, made at start
        #: for the LocalCluster
        self.security = security
        self.n_workers = n_workers
        self.processes = processes
        self.threads_per_worker = threads_per_worker
        self.client: Any = None
        self._cluster: Any = None
        self.start_error: str | None = None
        self._jobs: dict[str, _Job] = {}
        self.max_per_client = max_per_client
        self.max_total = max_total
        self.results = ResultStore(results_budget_bytes, data_dir)
        self._lock = threading.RLock()
        self._start_lock = threading.Lock()

    # -- lifecycle --------------------------------------------------------------------

    def start(self) -> None:
        """Connect to the scheduler, or start the LocalCluster (idempotent)."""
        with self._start_lock:
            if self.client is not None:
                return
            from distributed import Client, LocalCluster

            from app.dask_tls import local_security

            if self.scheduler:
                if self.security is None:
                    raise ValueError(f"--dask-scheduler {self.scheduler!r}: no TLS credentials")
                self.client = Client(self.scheduler, timeout="10s", security=self.security)
            else:
                self.security = local_security()
                self._cluster = LocalCluster(
                    n_workers=self.n_workers,
                    threads_per_worker=self.threads_per_worker,
                    processes=self.processes,
                    dashboard_address=None,
                    scheduler_port=0,
                    silence_logs=40,
                    security=self.security,
                )
                self.client = Client(self._cluster, security=self.security)
            self._warm_up_workers()

    def _warm_up_workers(self) -> None:
        """Compile the workspace kernels on every worker now rather than in the first job
        (one fire-and-forget task per worker; a job queues behind it at most ~15 s, once)."""
        from distributed import fire_and_forget

        for addr in self.client.scheduler_info().get("workers", {}):
            task = self.client.submit(W.warm_up, workers=[addr], allow_other_workers=False, pure=False)
            fire_and_forget(task)

    def start_in_background(self) -> threading.Thread:
        """Start the cluster without blocking (the server is usable meanwhile; a failure is
        kept in :attr:`start_error` and retried by the next job)."""

        def run() -> None:
            try:
                self.start()
            except Exception as exc:  # noqa: BLE001 - reported on the next submit
                self.start_error = f"{type(exc).__name__}: {exc}"

        t = threading.Thread(target=run, name="parolab-dask-start", daemon=True)
        t.start()
        return t

    def close(self) -> None:
        with self._start_lock:
            for job in list(self._jobs.values()):
                if not job.finished and job.future is not None:
                    self._request_cancel(job)
            if self.client is not None:
                self.client.close()
            if self._cluster is not None:
                self._cluster.close()
            self.client = self._cluster = None
            self.results.close()

    @property
    def started(self) -> bool:
        return self.client is not None

    # -- submission -------------------------------------------------------------------

    def check_capacity(self, owner: str, count: int = 1) -> None:
        """QueueFull unless ``count`` more jobs of ``owner`` fit under the per-client and the
        total caps of queued + running jobs."""
        with self._lock:
            active = [j for j in self._jobs.values() if j.active]
        mine = sum(j.owner == owner for j in active)
        retry = max(1, int(min((j.plan.time_budget_s for j in active if j.plan), default=1.0) // 10))
        if mine + count > self.max_per_client:
            raise QueueFull(
                f"{mine} of your jobs are queued or running (at most {self.max_per_client} per client)",
                retry,
            )
        if len(active) + count > self.max_total:
            raise QueueFull(f"{len(active)} jobs are queued or running (at most {self.max_total})", retry)

    def submit(self, plan: WorkspacePlan, owner: str = "") -> str:
        self.check_capacity(owner)
        return self._submit(plan, owner)

    def _submit(self, plan: WorkspacePlan, owner: str) -> str:
        if plan.deadline is None:  # the budget counts from now, a cluster start included
            plan = replace(plan, deadline=time.time() + plan.time_budget_s)
        try:
            self.start()
        except Exception as exc:  # noqa: BLE001 - any connection/cluster failure
            raise ClusterUnavailable(f"Dask cluster unavailable: {type(exc).__name__}: {exc}") from exc
        job = _Job(id=uuid.uuid4().hex[:12], plan=plan, owner=owner)
        job.future = self.client.submit(_task, plan, job.id, key=f"parolab-{job.id}", pure=False)
        self._add(job)
        return job.id

    def submit_workspace(self, kind: str, body: Mapping[str, Any], owner: str = "") -> str:
        return self.submit(plan_workspace(kind, body), owner)

    def submit_sweep(
        self, kind: str, body: Mapping[str, Any], parameter: str, values: Sequence[float], owner: str = ""
    ) -> tuple[str, list[str]]:
        plans = plan_sweep(kind, body, parameter, values)
        self.check_capacity(owner, len(plans))
        children = [self._submit(p, owner) for p in plans]
        sweep = _Job(id=uuid.uuid4().hex[:12], plan=None, children=children)
        sweep.sweep = {"parameter": parameter, "values": [float(v) for v in values]}
        self._add(sweep)
        return sweep.id, children

    def _add(self, job: _Job) -> None:
        """Register ``job``; past MAX_JOBS forget the oldest finished ones (a local check,
        no scheduler round trip per job)."""
        with self._lock:
            self._jobs[job.id] = job
            if len(self._jobs) > MAX_JOBS:
                kids = {c for j in self._jobs.values() for c in j.children}
                done = [
                    j for j in self._jobs.values() if j.sweep is None and not j.active and j.id not in kids
                ]
                for old in sorted(done, key=lambda j: j.created)[: len(self._jobs) - MAX_JOBS]:
                    self._jobs.pop(old.id, None)
                    self.results.drop(old.id)
                    if old.future is not None:
                        old.future.release()

    # -- queries ----------------------------------------------------------------------

    def _get(self, job_id: str) -> _Job:
        with self._lock:
            if job_id not in self._jobs:
                raise JobNotFound(job_id)
            return self._jobs[job_id]

    def _refresh(self, job: _Job) -> JobStatus:
        """Status of one (non-sweep) job, collecting its result when the future is done."""
        if job.sweep is not None:
            return self._sweep_status(job)[0]
        if not job.finished:
            st = job.future.status
            if st == "finished":
                try:
                    self._collect(job, job.future.result())
                except Exception as exc:  # noqa: BLE001 - any job failure is reported, not raised
                    job.error = f"{type(exc).__name__}: {exc}"
                job.finished = True
            elif st in ("error", "lost"):
                err = job.future.exception() if st == "error" else None
                job.error = f"{type(err).__name__}: {err}" if err else f"worker {st}"
                job.finished = True
            elif st == "cancelled":
                job.finished = True
            else:
                return "running" if self._progress(job) is not None else "queued"
            self._release(job)
        if job.error is not None:
            return "failed"
        if job.summary is None or job.stopped == "cancelled":
            return "cancelled"
        return "done"

    def _collect(self, job: _Job, result: W.WorkspaceResult) -> None:
        """Keep a finished result in the store and its JSON summary on the job."""
        job.summary = result_json(result, job.plan)
        job.stopped = result.status
        job.fraction = round(min(1.0, result.cells_reached / max(1, result.grid.size)), 6)
        self.results.put(job.id, result)

    def _release(self, job: _Job) -> None:
        """Drop the finished future (its result no longer pinned on a worker, and never
        silently recomputed if that worker dies) and note how many runs the job took."""
        if self.client is not None:
            job.attempts = max(1, int(self.client.get_metadata(["parolab", job.id, "attempts"], default=1)))
        job.future.release()

    def _progress(self, job: _Job) -> float | None:
        """Last progress reported by the worker; None while the job is queued."""
        p = self.client.get_metadata(["parolab", job.id, "progress"], default=None)
        return None if p is None else float(p)

    def status(self, job_id: str) -> dict[str, Any]:
        """``{"status", "progress", "result"?, "error"?}`` (sweeps add ``"jobs"``)."""
        job = self._get(job_id)
        with self._lock:
            if job.sweep is not None:
                return self._sweep_json(job)
            st = self._refresh(job)
            out: dict[str, Any] = {"job": job.id, "status": st, "progress": 0.0}
            started = self.client.get_metadata(["parolab", job.id, "started"], default=None)
            if started is not None:  # queueing and worker set-up before the run
                out["setup_s"] = round(max(0.0, float(started) - job.created), 3)
            if st == "running":
                out["progress"] = min(1.0, max(0.0, self._progress(job) or 0.0))
            elif st in ("done", "cancelled") and job.summary is not None:
                out["progress"] = 1.0 if st == "done" else job.fraction
                out["result"] = {**job.summary, "stored": self.results.where(job.id)}
            elif st == "failed":
                out["error"] = job.error
            if job.finished and job.attempts > 1:
                out["attempts"] = job.attempts
                out["note"] = (
                    "the worker running this job died; it was restarted from the beginning "
                    f"(run {job.attempts})"
                )
            return out

    def _sweep_status(self, job: _Job) -> tuple[JobStatus, list[JobStatus]]:
        kids = [self._refresh(self._get(c)) for c in job.children]
        if any(k in ("queued", "running") for k in kids):
            return ("running" if any(k != "queued" for k in kids) else "queued"), kids
        if any(k == "failed" for k in kids):
            return "failed", kids
        if any(k == "cancelled" for k in kids):
            return "cancelled", kids
        return "done", kids

    def _sweep_json(self, job: _Job) -> dict[str, Any]:
        st, _ = self._sweep_status(job)
        children = [self.status(c) for c in job.children]
        progress = float(np.mean([c["progress"] if c["status"] != "done" else 1.0 for c in children]))
        out: dict[str, Any] = {"job": job.id, "status": st, "progress": progress, "jobs": job.children}
        assert job.sweep is not None
        out["result"] = {
            **job.sweep,
            "results": [c.get("result") for c in children],
            "status": [c["status"] for c in children],
        }
        errors = [c.get("error") for c in children if c.get("error")]
        if errors:
            out["error"] = errors[0]
        return out

    def result(self, job_id: str) -> tuple[W.WorkspaceResult, WorkspacePlan]:
        """The (possibly partial, if cancelled) result; JobNotReady while it runs."""
        job = self._get(job_id)
        with self._lock:
            if job.sweep is not None:
                raise JobNotReady("a sweep has no points of its own; fetch each job in 'jobs'")
            st = self._refresh(job)
            result = self.results.get(job.id)
            if result is None or job.plan is None:
                raise JobNotReady(f"job is {st}" + (f": {job.error}" if job.error else ""))
            return result, job.plan

    def wait(self, job_id: str, timeout: float = 60.0) -> dict[str, Any]:
        """Poll until the job (or sweep) is finished; returns its status JSON."""
        end = time.monotonic() + timeout
        while True:
            s = self.status(job_id)
            if s["status"] in ("done", "failed", "cancelled") or time.monotonic() > end:
                return s
            time.sleep(0.05)

    # -- cancellation -----------------------------------------------------------------

    def cancel(self, job_id: str) -> dict[str, Any]:
        job = self._get(job_id)
        for j in [job, *(self._get(c) for c in job.children)]:
            if j.sweep is None and not j.finished:
                self._request_cancel(j)
        return self.status(job_id)

    def _request_cancel(self, job: _Job) -> None:
        job.cancel_requested = True
        self.client.set_metadata(["parolab", job.id, "cancel"], True)
        if job.future.status == "pending" and self._progress(job) is None:
            job.future.cancel()  # still queued: never starts


# ----------------------------------------------------------------------------- JSON + export


def result_json(r: W.WorkspaceResult, plan: WorkspacePlan | None = None) -> dict[str, Any]:
    out: dict[str, Any] = {
        "points": int(r.points.shape[0]),
        "cells_reached": r.cells_reached,
        "boundary_cells": r.boundary_cells,
        "seconds": round(float(r.seconds), 6),
        "generated": int(r.generated),
        "samples": int(r.samples),
        "method": r.method,
        "stopped": r.status,
    }
    if plan is not None:
        out["axes"] = list(plan.axes)
    return out


def export(r: W.WorkspaceResult, plan: WorkspacePlan, fmt: str, subset: str = "all") -> tuple[bytes, str]:
    """The points (or the boundary-cell centres) as ``npz``, ``csv`` or ``ply`` bytes (binary
    little-endian float32 x, y, z by trimesh; planar points get z = 0)."""
    if subset not in ("all", "boundary"):
        raise FieldError("subset", "must be 'all' or 'boundary'")
    axes = list(plan.axes)
    if subset == "boundary":
        pts, q = r.boundary_points(), None
    else:
        pts, q = r.points, r.joints
    if fmt == "npz":
        buf = io.BytesIO()
        arrays: dict[str, Any] = {
            "points": pts,
            "axes": np.array(axes),
            "box_min": r.grid.lo,
            "box_max": r.grid.hi,
            "cells": np.array(r.grid.cells),
            "counts": r.counts.reshape(r.grid.cells),
            "boundary": r.boundary,
        }
        if q is not None:
            arrays.update(joints=q, cell=r.cell, joint_names=np.array(plan.joint_names))
        np.savez_compressed(buf, **arrays)
        return buf.getvalue(), "application/octet-stream"
    if fmt == "csv":
        header = axes + (list(plan.joint_names) if q is not None else [])
        data = pts if q is None else np.hstack([pts, q])
        text = io.StringIO()
        np.savetxt(text, data, delimiter=",", header=",".join(header), comments="", fmt="%.9g")
        return text.getvalue().encode(), "text/csv"
    if fmt == "ply":
        import trimesh

        p3 = np.zeros((pts.shape[0], 3))
        p3[:, : pts.shape[1]] = pts
        ply = trimesh.PointCloud(p3).export(file_type="ply", encoding="binary")
        comment = f"comment ParoLab workspace ({r.method}); axes {' '.join(axes)}\nend_header\n"
        return ply.replace(b"end_header\n", comment.encode(), 1), "application/octet-stream"
    raise FieldError("format", "must be 'npz', 'csv' or 'ply'")


# ----------------------------------------------------------------------------- app wiring


def install(api: FastAPI, settings: Settings, manager: JobManager | None = None) -> JobManager:
    """Create the manager (no cluster yet: it starts on the first job, or at launch when
    ``python -m app`` calls :meth:`JobManager.start_in_background`) and mount the routers;
    the app's lifespan closes ``api.state.jobs`` on shutdown."""
    from app.api.routers import jobs as jobs_router
    from app.dask_tls import remote_security

    security = (
        remote_security(settings.dask_scheduler, settings.dask_tls) if settings.dask_scheduler else None
    )
    jobs = manager or JobManager(
        settings.dask_scheduler,
        security=security,
        max_per_client=settings.max_jobs_per_client,
        max_total=settings.max_jobs_total,
        results_budget_bytes=settings.results_memory_bytes,
        data_dir=settings.data_dir,
    )
    api.state.jobs = jobs
    api.include_router(jobs_router.router, prefix="/api/v1")
    api.include_router(jobs_router.robot_router, prefix="/api/v1")
    return jobs


__all__ = [
    "ClusterUnavailable",
    "JobManager",
    "JobNotFound",
    "JobNotReady",
    "QueueFull",
    "WorkerDied",
    "WorkspacePlan",
    "export",
    "install",
    "plan_sweep",
    "plan_workspace",
    "result_json",
    "run_plan",
    "suggest_box",
    "workspace_modes",
    "suggest_sweep_box",
    "sweep_range",
    "sweep_values",
]
