"""numba's compiled kernels made ready ahead of use.

- :func:`warm_up_stewart`: the Stewart FK's kernels and start system, in a background thread
  at start, one process at a time: the main process and every lab worker warm up, and a file
  lock lets the first compile numba's kernels into its on-disk cache while the others wait
  and then load them (three processes compiling at once on a fresh checkout took 3x the CPU).
- :func:`warm_all` (``python -m app.warmup``): the build step of the compiled code. Every
  ``cache=True`` kernel is compiled once into numba's on-disk cache by a tiny run of each
  computation that uses it (FK, workspaces, barriers, planning, dynamics), so that later
  processes -- the server, its Dask workers, a test run -- load machine code instead of each
  compiling it (a fresh checkout otherwise compiles inside the first job or test that needs a
  kernel, in every process that needs it at the same time). ``make test`` runs it once per
  checkout; ``--list`` prints the kernels and signatures the cache holds.
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

try:
    import fcntl
except ImportError:  # not POSIX: no lock, each process compiles or loads on its own
    fcntl = None  # type: ignore[assignment]

#: the lock file, shared by the processes of one machine
LOCK_PATH = os.path.join(tempfile.gettempdir(), "parolab-stewart-warm-up.lock")


def warm_up_stewart(lock_path: str = LOCK_PATH) -> float:
    """:func:`kinematics.stewart.warm_up` under an exclusive lock on ``lock_path``; returns
    its seconds (the wait for another process's compile not included)."""
    from kinematics.stewart import warm_up

    if fcntl is None:
        return warm_up()
    with open(lock_path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            return warm_up()
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


# ------------------------------------------------------------------------ the build step


def _workspace_jobs() -> None:
    """Tiny workspace jobs (HyReCRo's actuated, intermediate and constant-orientation maps,
    and the engine's cell bookkeeping for 2 and 3 axes)."""
    from app.jobs.plans import plan_workspace, run_plan, suggest_box
    from robots._hyrecro_workspace import R_TRANSITION

    rz = {"T": R_TRANSITION.tolist()}
    box3 = {"min": [-70.0, -30.0, -45.0], "max": [70.0, 70.0, 45.0]}
    plane = {"type": "constant-orientation", "orientation": rz}
    extra: dict[str, list[dict[str, Any]]] = {
        "hyrecro": [
            {"coordinates": "intermediate", "box": box3},
            {**plane, "constraint": "solve", "box": {"min": [-70.0, -30.0], "max": [70.0, 70.0]}},
            {**plane, "constraint": "inequalities", "box": box3},
        ],
    }
    # the engine's kernels take the same array types for every robot: a planar (2 axes) and a
    # spatial (3 axes) robot, plus HyReCRo, whose maps are kernels of their own
    for kind in ("2rpr-pr", "delta", "hyrecro"):
        bodies = [{}, *extra.get(kind, [])]
        for options in bodies:
            options = dict(options)
            box = options.pop("box", None) or suggest_box(kind, options, samples=500)
            cells = [8] * len(box["min"])
            # uniform sampling only (the GG engine's kernels are the engine step's), 1 s at most
            # (the narrow inequalities keep ~3e-6 of the samples: 300 points would take minutes)
            body = {**options, "method": "uniform", "points": 300, "time_budget_s": 1.0}
            body = {**body, "box": {**box, "cells": cells}, "seed": 0}
            run_plan(plan_workspace(kind, body))


def _barrier_jobs() -> None:
    """A tiny barrier job of each kind: the 3RRR and the Stewart (r = 1, with and without
    collisions; r = 2) and HyReCRo."""
    from app.barriers import plan_barriers

    rrr = {"grid": {"min": [0.15, -0.05], "max": [0.35, 0.15], "counts": [4, 3]}, "n_s": 20}
    stewart = {"grid": {"min": [-0.41, 0.41], "max": [0.15, 0.81], "counts": [3, 3]}, "n_s": 20}
    bodies = [
        ("3rrr", rrr),
        ("3rrr", {**rrr, "collisions": True}),
        ("stewart", stewart),
        ("stewart", {**stewart, "collisions": True}),
        ("stewart", {**stewart, "r": 2, "n_s": 8}),
        ("hyrecro", {"grid": {"min": [-80.0, -50.0], "max": [80.0, 50.0], "counts": [3, 3]}, "n_a": 50}),
    ]
    for kind, body in bodies:
        plan_barriers(kind, body).run()


def _plans() -> None:
    """A short plan of every robot that plans paths, on a coarse lattice."""
    import robots
    from robots import EndpointSpec, PlanningRobot

    for robot in robots.REGISTRY.values():
        if not isinstance(robot, PlanningRobot):
            continue
        g = robot.default_geometry
        home = robot.home(g)
        start, goal = EndpointSpec(joints=home), EndpointSpec(joints=home + 0.05)
        robot.plan(g, start, goal, grid=16, clearance=0.01)
        robot.plan(g, start, goal, planner="naive", clearance=0.01)


def _solvers() -> None:
    """The FK of every robot at its home joints (the 3RPR's polynomial roots and Newton
    polish, the Stewart's path tracker), the Stewart's joint-space singularity slice (its
    continuation) and the 3RRR dynamics."""
    import robots
    from kinematics.dynamics.threerrr import warm_up as warm_up_3rrr
    from kinematics.hyrecro.workspace import cubic_largest_real_root
    from kinematics.stewart import warm_up

    warm_up()
    warm_up_3rrr()
    cubic_largest_real_root(np.array([1.0, -3.0]), np.array([0.5, 2.0]), np.array([-1.0, 0.25]))
    for robot in robots.REGISTRY.values():
        g = robot.default_geometry
        robot.fk(g, robot.home(g))
    stewart = robots.get("stewart")
    stewart.singularities(stewart.default_geometry, slice="joints", axes=["rho1", "rho2"])


#: (name, step) in the order they run
STEPS: tuple[tuple[str, Callable[[], object]], ...] = (
    ("FK solvers and 3RRR dynamics", _solvers),
    ("workspace engine", lambda: __import__("kinematics.workspace", fromlist=["warm_up"]).warm_up()),
    ("workspace jobs", _workspace_jobs),
    ("barrier jobs", _barrier_jobs),
    ("path planning", _plans),
)


def warm_all(report: Callable[[str], object] = print) -> float:
    """Run every :data:`STEPS` once (compiling or loading the kernels they use); returns the
    seconds taken."""
    t0 = time.perf_counter()
    for name, step in STEPS:
        t = time.perf_counter()
        step()
        report(f"numba warm-up: {name} {time.perf_counter() - t:.1f} s")
    return time.perf_counter() - t0


def _cache_roots() -> list[Path]:
    """Where numba keeps the on-disk cache of the kernels (``NUMBA_CACHE_DIR``, else each
    module's ``__pycache__``)."""
    custom = os.environ.get("NUMBA_CACHE_DIR")
    if custom:
        return [Path(custom)]
    import kinematics

    return [Path(kinematics.__file__).parent]


def cached_kernels(roots: list[Path] | None = None) -> Iterator[tuple[str, str]]:
    """``(kernel, signature)`` of every compiled overload in numba's on-disk cache under
    ``roots`` (default :func:`_cache_roots`); an index of another numba version is skipped."""
    import numba

    for root in roots if roots is not None else _cache_roots():
        for index in sorted(root.rglob("*.nbi")):
            with open(index, "rb") as f:
                if pickle.load(f) != numba.__version__:
                    continue
                _stamp, overloads = pickle.loads(f.read())
            # <module>.<function>-<line>.py311.nbi in the package's __pycache__
            name = index.name.split(".py3")[0].rsplit("-", 1)[0]
            kernel = f"{index.parent.parent.name}/{name}"
            for key in overloads:
                yield kernel, str(key[0])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.warmup", description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="print the cached kernels and signatures")
    args = parser.parse_args(argv)
    if args.list:
        for kernel, sig in sorted(set(cached_kernels())):
            print(f"{kernel} {sig}")
        return 0
    cpu = time.process_time()
    seconds = warm_all()
    n = len(set(cached_kernels()))
    print(f"numba warm-up: {seconds:.1f} s ({time.process_time() - cpu:.1f} s CPU), {n} cached overloads")
    return 0


if __name__ == "__main__":
    sys.exit(main())
