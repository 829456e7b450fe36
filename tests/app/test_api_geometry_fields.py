"""The REST robot listing carries each geometry field's unit and meaning."""

from __future__ import annotations


def test_listing_has_units_and_meanings(client):
    body = client.get("/api/v1/robots/hyrecro").json()
    assert body["geometry_fields"]["rho0"] == {"unit": "cm", "doc": "shortest actuator length rho0 (3.3)"}
    listing = client.get("/api/v1/robots").json()
    assert all(set(r["geometry_fields"]) == set(r["geometry"]) for r in listing)
