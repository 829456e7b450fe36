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
from app.jobs import JobManager, JobPlan
from app.settings import Settings
from robots._base import geometry_to_dict


class PlanOnlyJobs(JobManager):
    """A job manager that validates and plans jobs (workspaces, sweeps, simulations, barriers)
    but never starts a cluster (the fuzz test exercises the request checks of the job routes,
    not Dask)."""

    def __init__(self) -> None:
        super().__init__()
        self.plans: list[JobPlan] = []

    def start(self) -> None:
        return None

    def _submit(self, plan: JobPlan, owner: str) -> str:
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
    ("4bar", "configuration-space"): {"samples": 181},
    ("2ups-u", "real-plane"): {"samples": 61},
    ("3ups-pu", "special-singularities"): {},
    ("2ups-u", "taylor-stability"): {
        "point": {"alpha": 0.4, "beta": -1.5707963267948966},
        "perturb": ["a1y", "a2z"],
    },
    ("2rpr-pr", "taylor-stability"): {
        "point": {"phi": 3.141592653589793, "y": 0.0},
        "perturb": ["alpha", "beta"],
        "samples": 11,
        "check": 3,
        "perturbation": [0.01, -0.01],
    },
    ("3rpr", "taylor-stability"): {
        "parameters": {
            "c2": 1.4,
            "c3": 2,
            "d3": -1.5,
            "l1": 1.06,
            "l3": 1.1,
            "beta": 5.65,
            "rho3": 2.800304375,
        },
        "point": {"theta3": 1.953791747, "phi": 1.571336043},
        "perturb": ["rho3", "c2"],
        "span": [0.001, 0.001],
        "samples": 11,
    },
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


#: a dynamic simulation of the 5R (fig. 4.14's start, a reference outside the locus)
SIMULATE_5R: dict[str, Any] = {
    "inertia": {"m1": 1.0, "mP": 0.1, "J2": 0.1, "g": 9.81, "b": 0.1, "b_passive": 0.02},
    "start": {
        "joints": {"theta1": 0.0, "theta2": 3.14159},
        "assembly_mode": 0,
        "velocities": {"theta1": 0.1, "theta2": 0.0},
    },
    "references": [
        {"t": 0.0, "joints": {"theta1": 2.0, "theta2": -1.14}},
        {"t": 0.2, "joints": {"theta1": 0.9, "theta2": -2.24}},
    ],
    "gains": {"kp": 20.0, "ki": {"theta1": 1.0, "theta2": 1.0}, "kd": 5.0, "tau_max": 20.0},
    "law": "pid",
    "duration": 0.4,
    "dt": 0.002,
    "samples": 50,
}


def _simulate(kind: str) -> dict[str, Any] | None:
    """A simulate body for the robots with a dynamic model (the 3RRR and the Delta from their
    home joints in their first real assembly mode, towards a nearby reference)."""
    if kind == "5r":
        return SIMULATE_5R
    if kind not in ("3rrr", "delta"):
        return None
    r = robots.get(kind)
    home = r.home(r.default_geometry)
    mode = next(i for i, real in enumerate(r.fk(r.default_geometry, home).real) if real)
    ref = {n: float(v) + 0.2 for n, v in zip(r.joint_names, home, strict=True)}
    inertia = (
        {"m_prox": 0.2, "m_dist": 0.2, "m_platform": 0.5, "g": 9.81, "b": 0.01, "b_passive": 0.002}
        if kind == "3rrr"
        else {"m_arm": 0.2, "m_forearm": 0.1, "m_platform": 0.3, "g": 9.81, "b": 0.01}
    )
    return {
        "inertia": inertia,
        "start": {"joints": r.joints_dict(home), "assembly_mode": mode},
        "references": [{"t": 0.0, "joints": ref}],
        "gains": {"kp": 5.0, "ki": 0.5, "kd": 0.5, "tau_max": 2.0},
        "law": "pid",
        "duration": 0.3,
        "dt": 0.002,
        "samples": 50,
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
            if (kind, verb) in (("5r", "real-plane"), ("2ups-u", "real-plane")):
                body["joints"] = _home(kind)
            if (kind, verb) == ("stewart", "collisions"):
                body["pose"] = _real_pose(kind)
            if (kind, verb) == ("stewart", "fk-track"):
                body.update(joints=_home(kind), previous=_real_pose(kind))
            if (kind, verb) == ("hyrecro", "feasible-region"):
                body["pose"] = _real_pose(kind)
            out.append((f"{kind}/{verb}", f"/api/v1/robots/{kind}/{verb}", {"geometry": geo, **body}))
        simulate = _simulate(kind)
        if simulate is not None:
            out.append((f"{kind}/simulate", f"/api/v1/robots/{kind}/simulate", {"geometry": geo, **simulate}))
        if isinstance(r, robots.PlanningRobot):
            out.append((f"{kind}/plan", f"/api/v1/robots/{kind}/plan", _plan_body(kind, geo)))
    return out


def _plan_body(kind: str, geo: dict[str, Any]) -> dict[str, Any]:
    """A small plan from the home joints to a nearby goal (coarse lattice: the fuzzer
    mutates ``grid`` and ``clearance`` too)."""
    r = robots.get(kind)
    home = r.home(r.default_geometry)
    goal = r.joints_dict(home + 0.05)
    return {
        "geometry": geo,
        "start": {"joints": _home(kind)},
        "goal": {"joints": goal},
        "planner": "astar",
        "grid": 16,
        "clearance": 0.01,
    }
