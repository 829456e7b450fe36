"""Results out of the server: the JSON summary of a workspace and its files (npz, csv, ply);
:func:`export` for any job kind (through its plan)."""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

import numpy as np

from kinematics import FieldError
from kinematics import workspace as W

if TYPE_CHECKING:
    from app.jobs.kinds import JobPlan
    from app.jobs.plans import WorkspacePlan

#: Export formats of a workspace.
FORMATS = ("npz", "csv", "ply")


def result_json(r: W.WorkspaceResult, plan: WorkspacePlan | None = None) -> dict[str, Any]:
    """The JSON summary of a workspace (with its axes when the plan is given)."""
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


def export_workspace(
    r: W.WorkspaceResult, plan: WorkspacePlan, fmt: str, subset: str = "all"
) -> tuple[bytes, str]:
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
        raw = io.BytesIO()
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
        np.savez_compressed(raw, **arrays)
        return raw.getvalue(), "application/octet-stream"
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


def export(result: Any, plan: JobPlan, fmt: str, subset: str = "all") -> tuple[bytes, str]:
    """``(bytes, media type)`` of a finished job's result, by its plan (any job kind);
    FieldError names ``format`` when the kind has no such format."""
    if fmt not in plan.export_formats:
        names = [repr(f) for f in plan.export_formats]
        raise FieldError("format", "must be " + ", ".join(names[:-1]) + " or " + names[-1])
    return plan.export(result, fmt, subset)
