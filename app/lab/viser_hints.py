"""One type-hint table per viser props class, not one per handle.

viser 1.1.1 evaluates ``typing.get_type_hints`` of a handle's props class the first time
each handle is assigned a property (a ``cached_property`` per handle). The lab creates
thousands of handles (every board label, curve and ghost), so building a tab spent about
12 % of its CPU time re-evaluating the same annotations (4.0 of 33.8 CPU seconds in the
30-client profile of ``bench_classroom.py``). :func:`install` makes the table per class:
the hints of a class never change, and viser only reads them.

Each assignment then casts the value by comparing its hint with ``npt.NDArray[np.float16]``,
``npt.NDArray[np.float32]``, ... which viser builds anew on every call (a ``typing``
subscription each): :func:`install` also makes that cast compare with aliases built once (a
third of the cast's time; the cast is done for every array a slider move writes).
"""

from __future__ import annotations

import typing
from typing import Any

import numpy as np
import numpy.typing as npt
from viser import _assignable_props_api as _props

_HINTS: dict[type, dict[str, Any]] = {}


def props_hints(cls: type) -> dict[str, Any]:
    """The (shared, read-only) type hints of viser props class ``cls``."""
    hints = _HINTS.get(cls)
    if hints is None:  # two threads may both evaluate it: the first stored one wins
        hints = _HINTS.setdefault(cls, typing.get_type_hints(cls))
    return hints


def _shared_hints(self: Any) -> dict[str, Any]:
    return props_hints(type(self._impl.props))


_F16, _F32, _F64, _U8 = (
    npt.NDArray[np.float16],
    npt.NDArray[np.float32],
    npt.NDArray[np.float64],
    npt.NDArray[np.uint8],
)


def _cast_value_recursive(self: Any, hint: Any, value: Any, prop_name: str) -> Any:
    """viser 1.1.1's ``AssignablePropsBase._cast_value_recursive``, the same casts, with the
    array hints built once."""
    if hint == _F16:
        return np.asarray(value).astype(np.float16)
    if hint == _F32:
        return np.asarray(value).astype(np.float32)
    if hint == _F64:
        return np.asarray(value).astype(np.float64)
    if hint == _U8 and "color" in prop_name:
        return _props.colors_to_uint8(value)
    if isinstance(value, np.ndarray):
        return value
    args = getattr(hint, "__args__", None)
    if (
        isinstance(value, tuple)
        and getattr(hint, "__origin__", None) is tuple
        and args is not None
        and len(args) == 2
        and args[1] is ...
    ):
        return tuple(_cast_value_recursive(self, args[0], item, prop_name) for item in value)
    return value


def install() -> None:
    """Make every handle read its props class's shared hints, and cast assigned values
    with hints built once (idempotent)."""
    base = _props.AssignablePropsBase
    if not isinstance(base.__dict__.get("_prop_hints"), property):
        base._prop_hints = property(_shared_hints)  # type: ignore[assignment,method-assign]
    base._cast_value_recursive = _cast_value_recursive  # type: ignore[method-assign]
