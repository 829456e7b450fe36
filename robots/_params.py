"""Design parameters documented on the geometry dataclasses: unit and one-line meaning.

Each field of a robot's frozen geometry dataclass is declared with :func:`param`, which keeps
the unit and the meaning (thesis notation) in the field's metadata. The lab's Geometry tab,
the REST robot listing and error messages read them from there, so a new robot documents
its design in one place.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from kinematics import FieldError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance


def param(default: Any, unit: str, doc: str) -> Any:
    """A geometry field with default ``default``, its ``unit`` ("m", "cm", "rad", "u" for
    the arbitrary length unit of the thesis examples) and ``doc``, one line in thesis
    notation (e.g. "distance from the platform centre P to B1"); in a tuple field the
    element number is ``j`` (``"proximal link length a_j of leg j"``)."""
    return dataclasses.field(default=default, metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class GeometryEntry:
    """One editable number (or 3-vector) of a design.

    ``field``: the dataclass field; ``index``: ``None`` for a scalar field, else the position
    in a tuple field (the 3RRR's a_j, the Stewart's A_j rows); ``label``: the name shown to a
    student, numbered from 1 as in the thesis (``a1``, ``A3``); ``vector``: the entry is an
    [x, y, z] point."""

    field: str
    index: int | None
    label: str
    unit: str
    doc: str
    vector: bool = False

    def value(self, g: DataclassInstance) -> float | tuple[float, float, float]:
        v = getattr(g, self.field)
        return v if self.index is None else v[self.index]

    def replaced(self, g: DataclassInstance, value: Any) -> dict[str, Any]:
        """``{field: new value}`` for ``g`` with this entry set to ``value``."""
        if self.index is None:
            return {self.field: value}
        items = list(getattr(g, self.field))
        items[self.index] = value
        return {self.field: items}


def field_info(g: DataclassInstance, name: str) -> tuple[str, str]:
    """``(unit, doc)`` of geometry field ``name`` (empty strings when undocumented)."""
    f = {f.name: f for f in dataclasses.fields(g)}[name]
    return str(f.metadata.get("unit", "")), str(f.metadata.get("doc", ""))


def geometry_entries(g: DataclassInstance) -> tuple[GeometryEntry, ...]:
    """Every editable entry of geometry ``g``, in field order: scalar fields as they are,
    tuples of numbers one entry per element (``a1, a2, a3``), tuples of points one
    [x, y, z] entry per point."""
    out: list[GeometryEntry] = []
    for f in dataclasses.fields(g):
        unit, doc = field_info(g, f.name)
        v = getattr(g, f.name)
        if isinstance(v, bool):
            continue
        if not isinstance(v, tuple):
            out.append(GeometryEntry(f.name, None, f.name, unit, doc))
            continue
        vector = bool(v) and isinstance(v[0], tuple)
        for i in range(len(v)):
            label = f"{f.name.upper() if vector else f.name}{i + 1}"
            out.append(GeometryEntry(f.name, i, label, unit, _element_doc(doc, i + 1), vector))
    return tuple(out)


def _element_doc(doc: str, j: int) -> str:
    """``doc`` of a tuple field for element ``j``: "a_j of leg j" becomes "a2 of leg 2"."""
    return re.sub(r"\bj\b", str(j), re.sub(r"_j\b", str(j), doc))


def field_message(exc: FieldError) -> str:
    """A design error in words for a student: ``"geometry.l1" / "must be positive"`` becomes
    "l1 must be positive"."""
    name = exc.field.removeprefix("geometry").lstrip(".")
    if not name:
        return exc.message[:1].upper() + exc.message[1:]
    joiner = " " if exc.message.startswith(("must", "is ", "cannot")) else ": "
    return f"{name}{joiner}{exc.message}"


def length_unit(g: DataclassInstance) -> str:
    """The length unit of a design: the most common non-angle unit of its fields."""
    units = [u for f in dataclasses.fields(g) if (u := f.metadata.get("unit")) and u != "rad"]
    return max(set(units), key=units.count) if units else ""
