"""The options models of the REST verbs (app/api/options.py) and the robots' own option
checks (robots/) give the same rules: a Python caller of a robot's verb gets the defaults and
the bounds that a REST client gets.

For every entry of ``options.VERBS`` and ``options.SINGULARITIES``:

- the model's defaults written out give the robot's answer for no options;
- every numeric bound of the model is accepted by the robot at the bound and refused
  (FieldError naming the option) just outside it; a bound that the robot tightens with the
  design (:data:`DESIGN_BOUNDED`) is refused at the model's bound with that FieldError;
- a choice outside a ``Literal`` is refused by the robot.

The robot runs under a cancellation that is already requested: a long verb stops at its first
checkpoint (after its options are checked, which the refusals prove), so a bound of many
samples costs no computation.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import pytest
from annotated_types import Ge, Gt, Le, Lt
from api_bodies import EXTRA_BODIES
from pydantic.fields import FieldInfo

import robots
from app.api import options
from kinematics import FieldError
from kinematics.cancel import Cancelled, cancellable
from robots._base import MAX_OPTION

#: (kind, verb, option) whose robot check is tighter than the model: a range of the design
#: (the joint limits, the design's scale), refused at the model's magnitude bound MAX_OPTION
DESIGN_BOUNDED: dict[tuple[str, str, str], str] = {
    ("hyrecro", "psik", "mu"): "a length within the design's scale ceiling",
    ("hyrecro", "psik", "y1"): "a length within the design's scale ceiling",
    ("hyrecro", "psik", "y2"): "a length within the design's scale ceiling",
    ("3ups-pu", "singularities", "value"): "a leg length within the design's scale",
    ("3rpr", "singularities", "value"): "inside the fixed joint's limits",
    ("3rpr", "analytic", "value"): "inside the fixed joint's limits",
    ("3rpr", "cusps", "value"): "inside the fixed joint's limits",
}

ENTRIES: list[tuple[str, str, type[options.Options]]] = [
    *((kind, verb, model) for (kind, verb), model in options.VERBS.items()),
    *((kind, "singularities", model) for kind, model in options.SINGULARITIES.items()),
]


@cache
def _required(kind: str, verb: str, model: type[options.Options]) -> dict[str, Any]:
    """The required options of a valid body (the others left to their defaults): the bodies
    of tests/app/api_bodies.py, with the joints at home and the pose of the first real FK
    solution there."""
    robot = robots.get(kind)
    g = robot.default_geometry
    home = robot.home(g)
    sols = robot.fk(g, home)
    pose = robot.pose_dict(sols.pose[int(np.flatnonzero(sols.real)[0])])
    at_home = {"joints": robot.joints_dict(home), "pose": pose, "previous": pose}
    body = {**at_home, **EXTRA_BODIES.get((kind, verb), {})}
    return {k: body[k] for k, f in model.model_fields.items() if f.is_required()}


def _run(kind: str, verb: str, values: dict[str, Any], *, cancel: bool) -> Any:
    """The robot's verb on its default design, as a Python caller runs it (under a requested
    cancellation when ``cancel``: the result is then ``Cancelled`` once the options passed)."""
    robot = robots.get(kind)
    g = robot.default_geometry
    with cancellable(lambda: cancel):
        try:
            if verb == "singularities":
                curves = robot.singularities(g, **dict(values))
                return [(c.type, np.round(c.joints, 9).tolist()) for c in curves]
            return robot.extra_verbs()[verb](g, dict(values))
        except Cancelled:
            return Cancelled


@dataclass(frozen=True)
class Bound:
    option: str
    value: float
    outside: float
    integer: bool


def _scalar_bounds(info: FieldInfo) -> tuple[type, list[Any]]:
    """(int or float, the bound metadata) of a scalar option, looking inside ``X | None``."""
    annotation = info.annotation
    metadata = list(info.metadata)
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if args and typing.get_origin(annotation) in (typing.Union, types.UnionType):
        if len(args) != 1:
            return object, []
        inner = args[0]
        if typing.get_origin(inner) is typing.Annotated:
            base, *extra = typing.get_args(inner)
            for e in extra:
                metadata += list(e.metadata) if isinstance(e, FieldInfo) else [e]
            return base, metadata
        return inner, metadata
    return annotation if isinstance(annotation, type) else object, metadata


def _bounds(model: type[options.Options]) -> Iterator[Bound]:
    for name, info in model.model_fields.items():
        base, metadata = _scalar_bounds(info)
        if base not in (int, float):
            continue
        integer = base is int
        for m in metadata:
            if isinstance(m, Ge | Gt):
                lo = float(typing.cast(float, m.ge if isinstance(m, Ge) else m.gt))
                at = lo if isinstance(m, Ge) else (lo + 1 if integer else float(np.nextafter(lo, np.inf)))
                yield Bound(name, at, at - 1 if integer else float(np.nextafter(at, -np.inf)), integer)
            if isinstance(m, Le | Lt):
                hi = float(typing.cast(float, m.le if isinstance(m, Le) else m.lt))
                at = hi if isinstance(m, Le) else (hi - 1 if integer else float(np.nextafter(hi, -np.inf)))
                yield Bound(name, at, at + 1 if integer else float(np.nextafter(at, np.inf)), integer)


def _bound_cases() -> Iterator[Any]:
    for kind, verb, model in ENTRIES:
        for b in _bounds(model):
            yield pytest.param(kind, verb, model, b, id=f"{kind}/{verb}/{b.option}={b.value:g}")


@pytest.mark.parametrize(("kind", "verb", "model"), [pytest.param(*e, id=f"{e[0]}/{e[1]}") for e in ENTRIES])
def test_the_model_defaults_give_the_robot_defaults(
    kind: str, verb: str, model: type[options.Options]
) -> None:
    required = _required(kind, verb, model)
    written = options.option_values(model.model_validate(required))
    assert _run(kind, verb, written, cancel=False) == _run(kind, verb, required, cancel=False)


@pytest.mark.parametrize(("kind", "verb", "model", "bound"), list(_bound_cases()))
def test_the_robot_accepts_the_model_bound_and_refuses_just_outside(
    kind: str, verb: str, model: type[options.Options], bound: Bound
) -> None:
    required = _required(kind, verb, model)

    def value(v: float) -> int | float:
        return int(v) if bound.integer else v

    model.model_validate({**required, bound.option: value(bound.value)})
    with pytest.raises(ValueError, match=bound.option):
        model.model_validate({**required, bound.option: value(bound.outside)})
    inside = {**required, bound.option: value(bound.value)}
    if (kind, verb, bound.option) in DESIGN_BOUNDED and abs(bound.value) == MAX_OPTION:
        with pytest.raises(FieldError, match=bound.option):
            _run(kind, verb, inside, cancel=True)
    else:
        _run(kind, verb, inside, cancel=True)
    with pytest.raises(FieldError, match=bound.option):
        _run(kind, verb, {**required, bound.option: value(bound.outside)}, cancel=True)


def _literal_cases() -> Iterator[Any]:
    for kind, verb, model in ENTRIES:
        for name, info in model.model_fields.items():
            args = [a for a in typing.get_args(info.annotation) if a is not type(None)] or [info.annotation]
            if any(
                typing.get_origin(a) is typing.Literal and isinstance(typing.get_args(a)[0], str)
                for a in args
            ):
                yield pytest.param(kind, verb, model, name, id=f"{kind}/{verb}/{name}")


@pytest.mark.parametrize(("kind", "verb", "model", "option"), list(_literal_cases()))
def test_the_robot_refuses_a_choice_the_model_refuses(
    kind: str, verb: str, model: type[options.Options], option: str
) -> None:
    with pytest.raises(FieldError, match=option):
        _run(kind, verb, {**_required(kind, verb, model), option: "zz-choice"}, cancel=True)
