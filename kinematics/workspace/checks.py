"""Validation of user input to the workspace engine (FieldError naming the field)."""

from __future__ import annotations

from kinematics._checks import check_number


def check_beta(value: object, field_name: str) -> float:
    """beta of (6.13): a number in (0, 1]."""
    return check_number(value, field_name, 0.0, 1.0, open_lo=True)
