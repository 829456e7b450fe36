"""The job manager: submit, watch, cancel and fetch jobs of any registered kind on a Dask
cluster.

:class:`JobManager` owns a ``distributed.Client``: by default on a ``LocalCluster`` started
with the server (2 worker processes, 1 thread each, no dashboard), or on an existing cluster
given by ``--dask-scheduler tls://host:port`` (its workers must have this package installed).
It only uses what :class:`app.jobs.kinds.JobPlan` declares, so a new kind of job needs no
edit here. Any exception inside a job (or a dead worker) makes that job ``failed`` with the
message; the server is untouched.
"""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from app.jobs.kinds import JobPlan, check_registered
from app.jobs.plans import plan_workspace
from app.jobs.sweeps import MAX_SWEEP_VALUES, plan_sweep
from app.jobs.worker import _task
from app.results import ResultStore
from kinematics import workspace as W

JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]

#: Finished jobs kept in memory (the oldest finished ones are forgotten first).
MAX_JOBS = 200


class JobNotFound(KeyError):
    pass


class JobNotReady(RuntimeError):
    pass


class ClusterUnavailable(RuntimeError):
    pass


class QueueFull(RuntimeError):
    """Too many queued or running jobs (per client or in total); retry after
    ``retry_after`` seconds."""

    def __init__(self, message: str, retry_after: int) -> None:
        super().__init__(message)
        self.retry_after = retry_after


@dataclass
class _Job:
    id: str
    plan: JobPlan | None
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
    """Submit, watch, cancel and fetch jobs (workspaces, sweeps of them, any registered kind)
    on a Dask cluster."""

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

    def submit(self, plan: JobPlan, owner: str = "") -> str:
        """Queue one job of any registered kind (TypeError for an unregistered plan type)."""
        check_registered(plan)
        self.check_capacity(owner)
        return self._submit(plan, owner)

    def _submit(self, plan: JobPlan, owner: str) -> str:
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

    def _collect(self, job: _Job, result: Any) -> None:
        """Keep a finished result in the store and its JSON summary on the job."""
        assert job.plan is not None
        job.summary = job.plan.result_json(result)
        job.stopped = job.summary["stopped"]
        job.fraction = job.plan.fraction(result)
        self.results.put(job.id, result, job.plan.codec)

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

    def result(self, job_id: str) -> tuple[Any, JobPlan]:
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
        if self.client is None:  # closed, or its scheduler went away: nothing left to tell
            return
        self.client.set_metadata(["parolab", job.id, "cancel"], True)
        if job.future.status == "pending" and self._progress(job) is None:
            job.future.cancel()  # still queued: never starts


# ----------------------------------------------------------------------------- JSON + export
