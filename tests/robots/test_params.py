"""Design parameters carry their unit and meaning; design errors read as words."""

from __future__ import annotations

import dataclasses

import pytest

import robots
from kinematics import FieldError
from robots import field_message, geometry_entries


@pytest.mark.parametrize("kind", list(robots.REGISTRY))
def test_every_geometry_field_has_unit_and_meaning(kind):
    g = robots.get(kind).default_geometry
    for f in dataclasses.fields(g):
        unit = f.metadata.get("unit")
        # an integer choice (the four-bar's driven angle) is dimensionless: no unit
        choice = unit == "" and type(getattr(g, f.name)) is int
        assert unit in ("u", "m", "cm", "rad") or choice, (kind, f.name)
        assert len(f.metadata.get("doc", "")) > 8, (kind, f.name)
    labels = [e.label for e in geometry_entries(g)]
    assert len(labels) == len(set(labels))


def test_tuple_fields_are_one_entry_per_element():
    g = robots.get("3rrr").default_geometry
    entries = {e.label: e for e in geometry_entries(g)}
    assert entries["b2"].doc == "distal link length b2 of leg 2"
    assert entries["b2"].replaced(g, 0.3) == {"b": [0.22, 0.3, 0.22]}
    stewart = robots.get("stewart").default_geometry
    a4 = {e.label: e for e in geometry_entries(stewart)}["A4"]
    assert a4.vector and a4.value(stewart) == stewart.a[3]


def test_field_message_names_the_parameter_not_the_path():
    with pytest.raises(FieldError) as err:
        robots.get("5r").geometry({"l1": -1.0})
    assert field_message(err.value) == "l1 must be positive"
    assert (
        field_message(FieldError("geometry.lb", "la + lb must exceed |R - r|"))
        == "lb: la + lb must exceed |R - r|"
    )
    assert field_message(FieldError("geometry", "must be an object")) == "Must be an object"


def test_robot_listing_documents_each_geometry_field():
    info = robots.get("3rrr").describe()
    assert info["geometry_fields"]["a"] == {"unit": "m", "doc": "proximal link length a_j of leg j"}
    assert set(info["geometry_fields"]) == set(info["geometry"])
