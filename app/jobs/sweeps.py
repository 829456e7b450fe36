"""Design sweeps (5.3.2, 6.2.1.3): one geometric parameter over a list of values, one
workspace job per value, all submitted at once so they fan out over the cluster's workers."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

import robots
from app.jobs.plans import WorkspacePlan, plan_workspace, suggest_box
from kinematics import FieldError

#: Most values in one design sweep (one job each).
MAX_SWEEP_VALUES = 64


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


def sweep_values(start: float, stop: float, count: int, max_count: int = MAX_SWEEP_VALUES) -> list[float]:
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
