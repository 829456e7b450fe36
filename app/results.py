"""Finished job results under a memory budget.

:class:`ResultStore` keeps the newest results in memory up to ``budget_bytes``; older ones
spill to ``<data_dir>/<job>.npz`` (uncompressed: a 2 M point workspace writes in well under
a second) and are read back when fetched. Each result is put with the codec of its job
kind (:class:`app.jobs.kinds.ResultCodec`); :data:`WORKSPACE_CODEC` is the workspaces' one.
A job's status says where its result lives (``"stored": "memory" | "disk"``).
"""

from __future__ import annotations

import tempfile
import threading
from collections import OrderedDict
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from kinematics import workspace as W

if TYPE_CHECKING:
    from app.jobs.kinds import ResultCodec

Where = Literal["memory", "disk"]


def result_nbytes(r: W.WorkspaceResult) -> int:
    """Bytes held by the arrays of a result."""
    return int(sum(a.nbytes for a in (r.points, r.joints, r.cell, r.counts)))


def save_result(r: W.WorkspaceResult, path: Path) -> None:
    """Write every field of ``r`` to an npz file at ``path``."""
    keys = sorted(r.stats)
    np.savez(
        path,
        points=r.points,
        joints=r.joints,
        cell=r.cell,
        counts=r.counts,
        box_min=r.grid.lo,
        box_max=r.grid.hi,
        cells=np.array(r.grid.cells),
        scalars=np.array([r.samples, r.generated], dtype=np.int64),
        seconds=np.array(r.seconds),
        method=np.array(r.method),
        status=np.array(r.status),
        stats_keys=np.array(keys, dtype=str),
        stats_values=np.array([float(r.stats[k]) for k in keys], dtype=float),
    )


def load_result(path: Path) -> W.WorkspaceResult:
    """The result written by :func:`save_result`."""
    with np.load(path, allow_pickle=False) as f:
        grid = W.CellGrid(f["box_min"], f["box_max"], tuple(int(c) for c in f["cells"]))
        samples, generated = (int(v) for v in f["scalars"])
        stats = {str(k): float(v) for k, v in zip(f["stats_keys"], f["stats_values"], strict=True)}
        return W.WorkspaceResult(
            grid=grid,
            points=f["points"],
            joints=f["joints"],
            cell=f["cell"],
            counts=f["counts"],
            samples=samples,
            generated=generated,
            seconds=float(f["seconds"]),
            method=str(f["method"]),
            status=str(f["status"]),  # type: ignore[arg-type]
            stats=stats,
        )


class _WorkspaceCodec:
    """:class:`app.jobs.kinds.ResultCodec` of a :class:`kinematics.workspace.WorkspaceResult`."""

    def nbytes(self, result: W.WorkspaceResult) -> int:
        return result_nbytes(result)

    def save(self, result: W.WorkspaceResult, path: Path) -> None:
        save_result(result, path)

    def load(self, path: Path) -> W.WorkspaceResult:
        return load_result(path)


WORKSPACE_CODEC = _WorkspaceCodec()


class ResultStore:
    """Results by job id: in memory up to ``budget_bytes`` (newest kept), the rest on disk."""

    def __init__(self, budget_bytes: int, data_dir: str | Path | None = None) -> None:
        self.budget_bytes = int(budget_bytes)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if data_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="parolab-results-")
            data_dir = self._tmp.name
        self.dir = Path(data_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._memory: OrderedDict[str, tuple[Any, ResultCodec]] = OrderedDict()
        self._disk: dict[str, tuple[Path, ResultCodec]] = {}
        self._lock = threading.Lock()

    @property
    def memory_bytes(self) -> int:
        with self._lock:
            return sum(codec.nbytes(r) for r, codec in self._memory.values())

    def put(self, job_id: str, result: Any, codec: ResultCodec = WORKSPACE_CODEC) -> None:
        """Keep ``result``; spill the oldest in-memory results while over the budget."""
        with self._lock:
            self._memory[job_id] = (result, codec)
            total = sum(c.nbytes(r) for r, c in self._memory.values())
            while total > self.budget_bytes and self._memory:
                old_id, (old, old_codec) = self._memory.popitem(last=False)
                path = self.dir / f"{old_id}.npz"
                old_codec.save(old, path)
                self._disk[old_id] = (path, old_codec)
                total -= old_codec.nbytes(old)

    def get(self, job_id: str) -> Any:
        """The result (read from disk if it was spilled), or None if there is none."""
        with self._lock:
            if job_id in self._memory:
                return self._memory[job_id][0]
            spilled = self._disk.get(job_id)
        return spilled[1].load(spilled[0]) if spilled is not None else None

    def where(self, job_id: str) -> Where | None:
        with self._lock:
            if job_id in self._memory:
                return "memory"
            return "disk" if job_id in self._disk else None

    def drop(self, job_id: str) -> None:
        """Forget a result (and delete its file)."""
        with self._lock:
            self._memory.pop(job_id, None)
            spilled = self._disk.pop(job_id, None)
        if spilled is not None:
            spilled[0].unlink(missing_ok=True)

    def close(self) -> None:
        with self._lock:
            self._memory.clear()
            for path, _ in self._disk.values():
                path.unlink(missing_ok=True)
            self._disk.clear()
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
