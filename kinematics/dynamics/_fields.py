"""The fields of the inertia dataclasses (masses, inertias, gravity, friction): each carries
its unit and meaning, read back by :func:`field_info` for the REST API and the lab."""

from __future__ import annotations

from dataclasses import field, fields
from typing import Any


def inertia_field(default: float | None, unit: str, doc: str) -> Any:
    """A dataclass field with ``default`` and its ``unit`` and one-line ``doc``."""
    return field(default=default, metadata={"unit": unit, "doc": doc})


def inertia_info(cls: Any) -> dict[str, dict[str, str]]:
    """``{field: {"unit": ..., "doc": ...}}`` of an inertia dataclass."""
    return {f.name: {"unit": f.metadata["unit"], "doc": f.metadata["doc"]} for f in fields(cls)}
