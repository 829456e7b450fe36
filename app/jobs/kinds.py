"""What the job manager needs from a kind of job: the :class:`JobPlan` protocol and its registry.

A plan is plain data (a frozen dataclass, pickled to a Dask worker) validated once on
submission. The manager and the worker only use what this protocol declares, so a new kind of
job (a path-planning simulation, an interior-barrier computation) is a new plan type passed
to :func:`register_plan`; the manager is not edited.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar

from kinematics.workspace import CancelFn, ProgressFn

# ``progress(fraction)`` is called by a running job with a fraction in [0, 1]; ``cancel()``
# is True once the job was asked to stop (it then returns a partial result).


class ResultCodec(Protocol):
    """How the result store sizes a result and spills it to a file and back."""

    def nbytes(self, result: Any) -> int: ...

    def save(self, result: Any, path: Path) -> None: ...

    def load(self, path: Path) -> Any: ...


class JobPlan(Protocol):
    """One validated job of some kind (a frozen dataclass; see :func:`register_plan`)."""

    #: the name of the job kind (a key of :data:`JOB_KINDS`)
    job_kind: ClassVar[str]
    #: formats accepted by :meth:`export`
    export_formats: ClassVar[tuple[str, ...]]
    #: sizes, saves and loads the results for the result store
    codec: ClassVar[ResultCodec]
    __dataclass_fields__: ClassVar[dict[str, Any]]
    #: the run must end within this many seconds (the worker shortens it to the deadline)
    time_budget_s: float
    #: wall-clock time (``time.time()``) by which the run must end; set by the manager
    deadline: float | None

    def run(self, progress: ProgressFn | None, cancel: CancelFn | None) -> Any:
        """Compute the result (on a worker), reporting progress and polling ``cancel``."""
        ...

    def result_json(self, result: Any) -> dict[str, Any]:
        """The JSON summary of a result; its ``"stopped"`` entry is the stop reason (the
        manager reports a job whose result stopped as ``"cancelled"`` as cancelled)."""
        ...

    def fraction(self, result: Any) -> float:
        """How much of the job a (possibly partial) result covers, in [0, 1]."""
        ...

    def export(self, result: Any, fmt: str, subset: str) -> tuple[bytes, str]:
        """``(bytes, media type)`` of the result in one of :attr:`export_formats`."""
        ...


#: job kind -> plan type, filled by :func:`register_plan`.
JOB_KINDS: dict[str, type] = {}

_REQUIRED = ("run", "result_json", "fraction", "export")
_P = TypeVar("_P", bound=type)


def register_plan(cls: _P) -> _P:
    """Register a plan type (usable as a class decorator); TypeError if it does not follow
    :class:`JobPlan` or its ``job_kind`` is taken by another type."""
    if not (dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen):  # type: ignore[attr-defined]
        raise TypeError(f"{cls.__name__}: a job plan must be a frozen dataclass")
    fields = {f.name for f in dataclasses.fields(cls)}
    missing = [n for n in ("time_budget_s", "deadline") if n not in fields]
    missing += [n for n in _REQUIRED if not callable(getattr(cls, n, None))]
    missing += [n for n in ("job_kind", "export_formats", "codec") if not hasattr(cls, n)]
    if missing:
        raise TypeError(f"{cls.__name__}: a job plan needs {missing}")
    kind = cls.job_kind  # type: ignore[attr-defined]
    if JOB_KINDS.get(kind, cls) is not cls:
        raise TypeError(f"job kind {kind!r} is already registered by {JOB_KINDS[kind].__name__}")
    JOB_KINDS[kind] = cls
    return cls


def check_registered(plan: object) -> None:
    """TypeError unless ``plan`` is an instance of a registered plan type."""
    if type(plan) not in JOB_KINDS.values():
        raise TypeError(f"{type(plan).__name__} is not a registered job plan (see app.jobs.register_plan)")
