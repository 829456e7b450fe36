"""One type-hint table per viser props class, not one per handle.

viser 1.1.1 evaluates ``typing.get_type_hints`` of a handle's props class the first time
each handle is assigned a property (a ``cached_property`` per handle). The lab creates
thousands of handles (every board label, curve and ghost), so building a tab spent about
12 % of its CPU time re-evaluating the same annotations (4.0 of 33.8 CPU seconds in the
30-client profile of ``bench_classroom.py``). :func:`install` makes the table per class:
the hints of a class never change, and viser only reads them.
"""

from __future__ import annotations

import typing
from typing import Any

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


def install() -> None:
    """Make every handle read its props class's shared hints (idempotent)."""
    base = _props.AssignablePropsBase
    if not isinstance(base.__dict__.get("_prop_hints"), property):
        base._prop_hints = property(_shared_hints)  # type: ignore[assignment,method-assign]
