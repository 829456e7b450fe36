"""Valid request bodies for every REST route of every registered robot (the seeds that the
fuzz test mutates and the extremes tests start from)."""

from __future__ import annotations

import dataclasses
import uuid
from functools import cache
from typing import Any

from fastapi.testclient import TestClient

import robots
from app.api import create_app
from app.jobs import JobManager, WorkspacePlan
from app.settings import Settings
from robots._base import geometry_to_dict


class PlanOnlyJobs(JobManager):
    """A job manager that validates and plans workspaces but never starts a cluster (the
    fuzz test exercises the request checks of the job routes, not Dask)."""

    def __init__(self) -> None:
        super().__init__()
        self.plans: list[WorkspacePlan] = []

    def start(self) -> None:
        return None

    def _submit(self, plan: WorkspacePlan, owner: str) -> str:
        self.plans.append(plan)
        return uuid.uuid4().hex[:12]

    def close(self) -> None:
        return None


@cache
def client() -> TestClient:
    app = create_app(Settings())
    app.state.jobs = PlanOnlyJobs()
    return TestClient(app, raise_server_exceptions=False)


def _home(kind: str) -> dict[str, float]:
    r = robots.get(kind)
    return r.joints_dict(r.home(r.default_geometry))


@cache
def _real_pose(kind: str) -> dict[str, Any]:
    """The pose of the first real FK solution at the robot's home joints."""
    sols = client().post(f"/api/v1/robots/{kind}/fk", json={"joints": _home(kind)}).json()["solutions"]
    return next(s["pose"] for s in sols if s["real"])


def _geometry(kind: str) -> dict[str, Any]:
    r = robots.get(kind)
    return geometry_to_dict(r.default_geometry)


#: workspace options per robot beyond the defaults (the Stewart FK is too slow to sample)
WORKSPACE_OPTIONS: dict[str, dict[str, Any]] = {
    "stewart": {
        "type": "constant-orientation",
        "constraint": "solve",
        "orientation": {"alpha": 0.0, "beta": 0.0, "gamma": 0.0},
    }
}


def _workspace(kind: str) -> dict[str, Any]:
    from app.jobs import suggest_box

    options = WORKSPACE_OPTIONS.get(kind, {})
    if kind == "stewart":  # a box around the home pose (the reachable box needs the FK)
        x = _real_pose(kind)
        b = {"min": [x[a] - 0.2 for a in "xyz"], "max": [x[a] + 0.2 for a in "xyz"]}
    else:
        b = suggest_box(kind, options, samples=2000)
    return {**options, "box": {**b, "cells": [8] * len(b["min"])}}


EXTRA_BODIES: dict[tuple[str, str], dict[str, Any]] = {
    ("hyrecro", "psik"): {"fixed_foot": "A", "mu": 90, "omega": 1.5, "y1": 20, "y2": 20},
    ("hyrecro", "feasible-region"): {"samples": 500, "seed": 0},
    ("hyrecro", "psik-workspace"): {"samples": 500, "seed": 0},
    ("hyrecro", "module-workspace"): {},
    ("5r", "task-plane"): {"samples": 41},
    ("5r", "real-plane"): {},
    ("5r", "joint-plane"): {"samples": 31},
    ("3rpr", "analytic"): {"fixed": "rho2", "value": 1.0},
    ("3rpr", "cusps"): {"fixed": "rho1", "value": 0.4},
    ("3rpr", "planar-workspace"): {"phi": 0.0, "samples": 41},
    ("3rpr", "transition"): {"path": "rho2-circle", "steps": 61},
    ("3rrr", "cusps"): {"fixed": "alpha1", "value": -1.5, "samples": 81},
    ("3rrr", "planar-workspace"): {"phi": 0.0, "samples": 41},
    ("stewart", "collisions"): {},
    ("stewart", "fk-track"): {},
}


#: valid interior-barrier bodies (thesis 7.3.1, 7.3.3, 7.4) on small grids
BARRIER_BODIES: dict[str, dict[str, Any]] = {
    "stewart": {
        "grid": {"min": [-0.41, 0.41], "max": [0.15, 0.81], "counts": [8, 8]},
        "n_s": 50,
        "fixed": {"x": 0.3, "alpha": 0.63, "beta": 0.0},
        "collisions": True,
    },
    "3rrr": {
        "grid": {"min": [0.0, -0.19], "max": [0.5, 0.41], "counts": [8, 8]},
        "n_s": 40,
        "sigma_c": 1.5,
        "sigma_m": 2.0,
    },
    "hyrecro": {
        "grid": {"min": [-80.0, -50.0], "max": [80.0, 50.0], "counts": [6, 6]},
        "n_a": 500,
        "orientation": "same",
    },
}


def route_bodies() -> list[tuple[str, str, dict[str, Any]]]:
    """(id, path, valid body) for every POST route of every robot."""
    out = []
    for kind, r in robots.REGISTRY.items():
        geo = _geometry(kind)
        out.append((f"{kind}/fk", f"/api/v1/robots/{kind}/fk", {"geometry": geo, "joints": _home(kind)}))
        out.append((f"{kind}/ik", f"/api/v1/robots/{kind}/ik", {"geometry": geo, "pose": _real_pose(kind)}))
        out.append((f"{kind}/singularities", f"/api/v1/robots/{kind}/singularities", {"geometry": geo}))
        ws = {"geometry": geo, **_workspace(kind), "method": "uniform", "points": 1000, "seed": 0}
        out.append((f"{kind}/workspace", f"/api/v1/robots/{kind}/workspace", ws))
        scalar = next(
            f.name for f in dataclasses.fields(r.default_geometry) if isinstance(geo[f.name], float)
        )
        sweep = {**ws, "parameter": scalar, "values": [geo[scalar], geo[scalar] * 1.05]}
        out.append((f"{kind}/workspace-sweep", f"/api/v1/robots/{kind}/workspace-sweep", sweep))
        if kind in BARRIER_BODIES:
            body = {"geometry": geo, **BARRIER_BODIES[kind]}
            out.append((f"{kind}/barriers", f"/api/v1/robots/{kind}/barriers", body))
        for verb in r.extra_verbs():
            body = dict(EXTRA_BODIES[(kind, verb)])
            if (kind, verb) == ("5r", "real-plane"):
                body["joints"] = _home(kind)
            if (kind, verb) == ("stewart", "collisions"):
                body["pose"] = _real_pose(kind)
            if (kind, verb) == ("stewart", "fk-track"):
                body.update(joints=_home(kind), previous=_real_pose(kind))
            if (kind, verb) == ("hyrecro", "feasible-region"):
                body["pose"] = _real_pose(kind)
            out.append((f"{kind}/{verb}", f"/api/v1/robots/{kind}/{verb}", {"geometry": geo, **body}))
    return out
