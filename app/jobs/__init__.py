"""Jobs on dask.distributed: workspaces (thesis ch. 6) as cancellable background work.

The package, one concern per module (everything is re-exported here, so
``from app.jobs import X`` is the import to use):

- :mod:`app.jobs.kinds`: the :class:`JobPlan` protocol a kind of job follows, and its registry;
- :mod:`app.jobs.plans`: the workspace job: :class:`WorkspacePlan`, validated once on
  submission by :func:`plan_workspace` (bad input is a 422, never a failed job), the box
  suggested for it and :func:`run_plan`;
- :mod:`app.jobs.sweeps`: design sweeps, one workspace job per value of a geometric parameter;
- :mod:`app.jobs.worker`: the Dask task, reporting progress and polling for cancellation
  through the scheduler's metadata store (a cancelled job returns its partial result);
- :mod:`app.jobs.manager`: :class:`JobManager` (cluster, queue caps, status, cancel, results);
- :mod:`app.jobs.exports`: JSON summaries and files of the results;
- :mod:`app.jobs.wiring`: :func:`install` on the FastAPI app.

The manager is created by :func:`install` (no cluster at import), started at launch by
``python -m app`` (:meth:`JobManager.start_in_background`) or lazily on the first job, and
closed by the app's lifespan.

Adding a kind of job (e.g. a path-planning simulation) needs no edit to the manager:

1. write its plan as a frozen dataclass with the fields ``time_budget_s: float`` and
   ``deadline: float | None = None`` and the class attributes ``job_kind`` (a unique name),
   ``export_formats`` and ``codec`` (a :class:`ResultCodec`: size, save and load a result
   for the result store);
2. give it the methods ``run(progress, cancel) -> result`` (runs on a worker; call
   ``progress(fraction)`` and stop with a partial result once ``cancel()`` is true),
   ``result_json(result)`` (a JSON dict whose ``"stopped"`` is the stop reason),
   ``fraction(result)`` and ``export(result, fmt, subset) -> (bytes, media type)``;
3. decorate it with :func:`register_plan`, validate requests into it in a ``plan_*``
   function (a :class:`kinematics.FieldError` naming the field), and pass the plan to
   :meth:`JobManager.submit`; :meth:`JobManager.status`, :meth:`JobManager.cancel`,
   :meth:`JobManager.result` and :func:`export` then work for it unchanged.

:class:`WorkspacePlan` in :mod:`app.jobs.plans` is the worked example.
"""

from __future__ import annotations

from app.jobs.exports import FORMATS, export, export_workspace, result_json
from app.jobs.kinds import JOB_KINDS, JobPlan, ResultCodec, check_registered, register_plan
from app.jobs.manager import (
    MAX_JOBS,
    ClusterUnavailable,
    JobManager,
    JobNotFound,
    JobNotReady,
    JobStatus,
    QueueFull,
)
from app.jobs.plans import (
    DEFAULT_GG_BUDGET_S,
    DEFAULT_POINTS,
    MAX_POINTS,
    MAX_TIME_BUDGET_S,
    Method,
    WorkspacePlan,
    plan_workspace,
    run_plan,
    suggest_box,
    workspace_modes,
)
from app.jobs.sweeps import (
    MAX_SWEEP_VALUES,
    plan_sweep,
    suggest_sweep_box,
    sweep_range,
    sweep_values,
)
from app.jobs.wiring import install
from app.jobs.worker import MAX_ATTEMPTS, MIN_RUN_S, POLL_S, WorkerDied

__all__ = [
    "DEFAULT_GG_BUDGET_S",
    "DEFAULT_POINTS",
    "FORMATS",
    "JOB_KINDS",
    "MAX_ATTEMPTS",
    "MAX_JOBS",
    "MAX_POINTS",
    "MAX_SWEEP_VALUES",
    "MAX_TIME_BUDGET_S",
    "MIN_RUN_S",
    "POLL_S",
    "ClusterUnavailable",
    "JobManager",
    "JobNotFound",
    "JobNotReady",
    "JobPlan",
    "JobStatus",
    "Method",
    "QueueFull",
    "ResultCodec",
    "WorkerDied",
    "WorkspacePlan",
    "check_registered",
    "register_plan",
    "export",
    "export_workspace",
    "install",
    "plan_sweep",
    "plan_workspace",
    "result_json",
    "run_plan",
    "suggest_box",
    "suggest_sweep_box",
    "sweep_range",
    "sweep_values",
    "workspace_modes",
]
