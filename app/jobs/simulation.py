"""The dynamic-simulation job (thesis 4.4.7): a run longer than the synchronous bound of
``POST /robots/{kind}/simulate`` goes to a worker as a :class:`SimulationPlan`.

The plan holds the validated request (geometry and inertia dataclasses, joints, gains,
references); its result is a :class:`robots.dynamics.SimulationRun`, whose JSON summary is
the same time series the synchronous verb returns (``GET /jobs/{job}``), or a CSV export.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

import robots
from app.jobs.kinds import register_plan
from kinematics.dynamics import Gains, Law, ModeChange, Reference, Trajectory
from kinematics.workspace import CancelFn, ProgressFn
from robots import dynamics


def trajectory_json(robot: robots.Robot, out: dynamics.SimulationRun) -> dict[str, Any]:
    """The JSON of a run: named time series, the mode-change events, counts and timings."""
    tr = out.trajectory
    names = robot.joint_names
    return {
        "t": tr.t.tolist(),
        "joints": {n: tr.theta[:, i].tolist() for i, n in enumerate(names)},
        "pose": {n: tr.pose[:, i].tolist() for i, n in enumerate(robot.pose_names)},
        "assembly_mode": tr.mode.tolist(),
        "det_j": tr.det_j.tolist(),
        "effort": {n: tr.tau[:, i].tolist() for i, n in enumerate(names)},
        "energy": tr.energy.tolist(),
        "mode_changes": [{"t": c.t, "before": c.before, "after": c.after} for c in tr.mode_changes],
        "steps": tr.steps,
        "dt": tr.dt,
        "saturated": tr.saturated,
        "energy_drift": tr.energy_drift,
        "seconds": out.seconds,
    }


_ARRAYS = ("t", "theta", "q", "pose", "mode", "det_j", "tau", "energy")


class _RunCodec:
    """Spills a run to an ``.npz`` (its arrays, mode changes and scalars) and back."""

    def nbytes(self, result: dynamics.SimulationRun) -> int:
        return int(sum(getattr(result.trajectory, n).nbytes for n in _ARRAYS))

    def save(self, result: dynamics.SimulationRun, path: Path) -> None:
        tr = result.trajectory
        changes = np.array([[c.t, c.before, c.after] for c in tr.mode_changes], dtype=float).reshape(-1, 3)
        meta = {
            "steps": tr.steps,
            "dt": tr.dt,
            "saturated": tr.saturated,
            "seconds": result.seconds,
            "stopped": result.stopped,
            "steps_planned": result.steps_planned,
        }
        with open(path, "wb") as fh:
            np.savez(
                fh, changes=changes, meta=np.array(json.dumps(meta)), **{n: getattr(tr, n) for n in _ARRAYS}
            )

    def load(self, path: Path) -> dynamics.SimulationRun:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            changes = tuple(ModeChange(float(t), int(b), int(a)) for t, b, a in z["changes"])
            tr = Trajectory(
                **{n: z[n] for n in _ARRAYS},
                mode_changes=changes,
                steps=int(meta["steps"]),
                dt=float(meta["dt"]),
                saturated=float(meta["saturated"]),
            )
        return dynamics.SimulationRun(tr, float(meta["seconds"]), meta["stopped"], int(meta["steps_planned"]))


@register_plan
@dataclass(frozen=True)
class SimulationPlan:
    """A validated simulation request (see ``POST /robots/{kind}/simulate``)."""

    job_kind: ClassVar[str] = "simulation"
    export_formats: ClassVar[tuple[str, ...]] = ("csv",)
    codec: ClassVar[_RunCodec] = _RunCodec()

    kind: str
    geometry: Any
    inertia: dynamics.Inertia
    joints: tuple[float, ...]
    assembly_mode: int
    velocities: tuple[float, ...] | None
    references: tuple[Reference, ...]
    gains: Gains
    law: Law
    duration: float
    dt: float
    samples: int
    time_budget_s: float = 600.0
    deadline: float | None = None

    def run(self, progress: ProgressFn | None, cancel: CancelFn | None) -> dynamics.SimulationRun:
        robot = robots.get(self.kind)
        sim = dynamics.start(
            robot,
            self.geometry,
            self.inertia,
            self.joints,
            self.assembly_mode,
            self.gains,
            self.law,
            self.dt,
            self.velocities,
        )
        return dynamics.run(
            sim,
            self.duration,
            self.references,
            self.samples,
            progress=progress,
            cancel=cancel,
            deadline=self.deadline,
        )

    def result_json(self, result: dynamics.SimulationRun) -> dict[str, Any]:
        return {**trajectory_json(robots.get(self.kind), result), "stopped": result.stopped or None}

    def fraction(self, result: dynamics.SimulationRun) -> float:
        return min(1.0, result.trajectory.steps / max(result.steps_planned, 1))

    def export(self, result: dynamics.SimulationRun, fmt: str, subset: str) -> tuple[bytes, str]:
        """CSV: t, the joints, the pose, the mode label, det J and the efforts per row."""
        robot = robots.get(self.kind)
        tr = result.trajectory
        cols = np.column_stack([tr.t, tr.theta, tr.pose, tr.mode, tr.det_j, tr.tau])
        head = ["t", *robot.joint_names, *robot.pose_names, "assembly_mode", "det_j"]
        head += [f"tau_{n}" for n in robot.joint_names]
        buf = io.StringIO()
        np.savetxt(buf, cols, delimiter=",", header=",".join(head), comments="", fmt="%.9g")
        return buf.getvalue().encode(), "text/csv"
