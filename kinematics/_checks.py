"""Validation at the boundary, once (pytransform3d ``check_*`` style).

Raise :class:`FieldError` (a ``ValueError``) naming the offending field; the REST layer turns
it into a 422 whose ``loc`` is that field.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class FieldError(ValueError):
    """Invalid input; ``field`` names the offending field (dotted path allowed)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def check_batch(value: Any, n: int | None, field: str, *, dtype: type = float) -> np.ndarray:
    """Return ``value`` as a new finite float array shaped ``(*batch, n)``.

    ``n=None`` accepts any trailing size. Raises :class:`FieldError` on strings, ragged
    input, wrong trailing size, NaN or infinity.
    """
    try:
        arr: np.ndarray = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError, OverflowError) as exc:
        raise FieldError(field, f"must be numeric ({exc})") from None
    if n is not None and (arr.ndim == 0 or arr.shape[-1] != n):
        raise FieldError(field, f"must have shape (*batch, {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FieldError(field, "must be finite (no NaN or infinity)")
    return arr


def _as_float(value: Any, field: str) -> float:
    """``value`` as a finite float; FieldError for non-numbers, NaN, infinity and integers
    too large for a float (a 400-digit JSON integer)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise FieldError(field, f"must be a number, got {type(value).__name__}")
    try:
        v = float(value)
    except OverflowError:
        raise FieldError(field, "must be finite (too large for a float)") from None
    if not np.isfinite(v):
        raise FieldError(field, "must be finite")
    return v


def check_positive(value: Any, field: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float that is > 0 (or >= 0 with ``allow_zero``)."""
    v = _as_float(value, field)
    if v < 0 or (v == 0 and not allow_zero):
        raise FieldError(field, "must be positive" if not allow_zero else "must be >= 0")
    return v


def check_finite(value: Any, field: str) -> float:
    """Return ``value`` as a finite float."""
    return _as_float(value, field)


def check_range(values: np.ndarray, lo: np.ndarray, hi: np.ndarray, fields: list[str]) -> None:
    """FieldError naming the first of ``fields`` (one per last-axis column of ``values``)
    whose value lies outside its declared range ``[lo, hi]``; a column whose ``lo`` is
    positive is a length, and a value <= 0 there is refused as such."""
    bad = (values < lo) | (values > hi)
    if not np.any(bad):
        return
    col = int(np.argmax(np.any(bad.reshape(-1, bad.shape[-1]), axis=0)))
    if lo[col] > 0 and np.any(values[..., col] <= 0):
        raise FieldError(fields[col], "must be positive (a length)")
    raise FieldError(fields[col], f"must lie in the declared range [{lo[col]:.6g}, {hi[col]:.6g}]")


def check_int(value: Any, field: str, lo: int, hi: int) -> int:
    """Return ``value`` as an int in ``[lo, hi]`` (bools and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not lo <= value <= hi:
        raise FieldError(field, f"must be an integer in [{lo}, {hi}]")
    return int(value)


def check_number(value: Any, field: str, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """Return ``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``)."""
    v = _as_float(value, field)
    if v > hi or v < lo or (open_lo and v == lo):
        raise FieldError(field, f"must be in {'(' if open_lo else '['}{lo:g}, {hi:g}]")
    return v
