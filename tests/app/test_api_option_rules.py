"""The options models of the REST verbs (app/api/options.py) and the robots' own option
checks (robots/) give the same rules: a Python caller of a robot's verb gets the defaults and
the bounds that a REST client gets.

For every entry of ``options.VERBS`` and ``options.SINGULARITIES``:

- the model's defaults written out give the robot's answer for no options;
- every numeric bound of the model is accepted by the robot at the bound and refused
  (FieldError naming the option) just outside it; a bound that the robot tightens with the
  design (:data:`DESIGN_BOUNDED`) is refused at the model's bound with that FieldError;
- every element of a list-valued option (the Delta and Stewart ``lo``/``hi`` pairs, the Taylor
  ``span`` and ``perturbation``) is walked the same way, bound by bound, the other elements
  left at a value inside every bound;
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

#: the Taylor analysis bounds its half-widths and perturbations by the design's scale
#: (robots/_taylor.py: |v| <= MAX_RELATIVE * scale, a half-width >= 1e-12 times that): the
#: model's bounds (0 excluded, MAX_OPTION) are refused at both ends with that FieldError
_TAYLOR_KINDS = [kind for (kind, verb) in options.VERBS if verb == "taylor-stability"]
DESIGN_BOUNDED.update(
    {
        (kind, "taylor-stability", name): "within the design's scale"
        for kind in _TAYLOR_KINDS
        for name in ("span", "perturbation")
    }
)

#: the options a list-valued option must be read with (the Delta's pairs: a pose slice)
LIST_CONTEXT: dict[tuple[str, str], dict[str, Any]] = {("delta", "singularities"): {"slice": "pose"}}
#: a list-valued option as long as another option (one entry per perturbed parameter)
LIST_LENGTH_OF = {"span": "perturb", "perturbation": "perturb"}
#: the other elements' value while one element is at its bound (inside every element bound)
OTHER_ELEMENT = 0.5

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
    #: for a list-valued option: the element at the bound, in a list of ``length``
    index: int | None = None
    length: int = 0

    def body(self, required: dict[str, Any], v: float) -> dict[str, Any]:
        """``required`` with the option at ``v`` (its element ``index`` at ``v``)."""
        x: int | float = int(v) if self.integer else v
        if self.index is None:
            return {**required, self.option: x}
        items: list[int | float] = [OTHER_ELEMENT] * self.length
        items[self.index] = x
        return {**required, self.option: items}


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


def _annotated_bounds(annotation: Any) -> tuple[type, list[Any]]:
    """(base type, bound metadata) of ``Annotated[base, ...]`` (or a bare type)."""
    if typing.get_origin(annotation) is not typing.Annotated:
        return (annotation if isinstance(annotation, type) else object), []
    base, *extra = typing.get_args(annotation)
    metadata: list[Any] = []
    for e in extra:
        metadata += list(e.metadata) if isinstance(e, FieldInfo) else [e]
    return base, metadata


def _list_elements(info: FieldInfo) -> tuple[type, list[Any], int | None]:
    """(element type, element bounds, fixed length or None) of a list-valued option (also
    inside ``X | list | None``); (object, [], None) for any other option."""
    for arm in [info.annotation, *typing.get_args(info.annotation)]:
        fixed = None
        if typing.get_origin(arm) is typing.Annotated:  # Pair: Annotated[list[...], length]
            arm, *extra = typing.get_args(arm)
            lengths = [m for e in extra for m in (e.metadata if isinstance(e, FieldInfo) else [e])]
            mins = [m.min_length for m in lengths if hasattr(m, "min_length")]
            maxs = [m.max_length for m in lengths if hasattr(m, "max_length")]
            fixed = mins[0] if mins and maxs and mins[0] == maxs[0] else None
        if typing.get_origin(arm) is list:
            (element,) = typing.get_args(arm)
            base, metadata = _annotated_bounds(element)
            return base, metadata, fixed
    return object, [], None


def _limits(name: str, base: type, metadata: list[Any]) -> Iterator[tuple[float, float]]:
    """(at the bound, just outside) for each bound in ``metadata``."""
    integer = base is int
    for m in metadata:
        if isinstance(m, Ge | Gt):
            lo = float(typing.cast(float, m.ge if isinstance(m, Ge) else m.gt))
            at = lo if isinstance(m, Ge) else (lo + 1 if integer else float(np.nextafter(lo, np.inf)))
            yield at, at - 1 if integer else float(np.nextafter(at, -np.inf))
        if isinstance(m, Le | Lt):
            hi = float(typing.cast(float, m.le if isinstance(m, Le) else m.lt))
            at = hi if isinstance(m, Le) else (hi - 1 if integer else float(np.nextafter(hi, -np.inf)))
            yield at, at + 1 if integer else float(np.nextafter(at, np.inf))


def _bounds(model: type[options.Options], required: dict[str, Any]) -> Iterator[Bound]:
    for name, info in model.model_fields.items():
        base, metadata = _scalar_bounds(info)
        if base in (int, float):
            for at, outside in _limits(name, base, metadata):
                yield Bound(name, at, outside, base is int)
            continue
        element, metadata, fixed = _list_elements(info)
        if element not in (int, float) or not metadata:
            continue
        length = fixed if fixed is not None else len(required[LIST_LENGTH_OF[name]])
        for i in range(length):
            for at, outside in _limits(name, element, metadata):
                yield Bound(name, at, outside, element is int, index=i, length=length)


def _bound_cases() -> Iterator[Any]:
    for kind, verb, model in ENTRIES:
        required = {**_required(kind, verb, model), **LIST_CONTEXT.get((kind, verb), {})}
        for b in _bounds(model, required):
            where = b.option if b.index is None else f"{b.option}.{b.index}"
            yield pytest.param(kind, verb, model, b, id=f"{kind}/{verb}/{where}={b.value:g}")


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
    required = {**_required(kind, verb, model), **LIST_CONTEXT.get((kind, verb), {})}
    # the robot names the element (span.1) or the option (lo): either way the option's name
    named = bound.option if bound.index is None else rf"{bound.option}(\.{bound.index})?\b"
    model.model_validate(bound.body(required, bound.value))
    with pytest.raises(ValueError, match=bound.option):
        model.model_validate(bound.body(required, bound.outside))
    inside = bound.body(required, bound.value)
    # the model's extreme bounds (MAX_OPTION, or an open 0) that the design tightens
    extreme = abs(bound.value) == MAX_OPTION or 0 < abs(bound.value) < 1e-300
    if (kind, verb, bound.option) in DESIGN_BOUNDED and extreme:
        with pytest.raises(FieldError, match=named):
            _run(kind, verb, inside, cancel=True)
    else:
        _run(kind, verb, inside, cancel=True)
    with pytest.raises(FieldError, match=named):
        _run(kind, verb, bound.body(required, bound.outside), cancel=True)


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
