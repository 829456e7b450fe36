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
        arr = np.array(value, dtype=dtype, copy=True)
    except (TypeError, ValueError) as exc:
        raise FieldError(field, f"must be numeric ({exc})") from None
    if n is not None and (arr.ndim == 0 or arr.shape[-1] != n):
        raise FieldError(field, f"must have shape (*batch, {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FieldError(field, "must be finite (no NaN or infinity)")
    return arr


def check_positive(value: Any, field: str, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a finite float that is > 0 (or >= 0 with ``allow_zero``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise FieldError(field, f"must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v):
        raise FieldError(field, "must be finite")
    if v < 0 or (v == 0 and not allow_zero):
        raise FieldError(field, "must be positive" if not allow_zero else "must be >= 0")
    return v


def check_finite(value: Any, field: str) -> float:
    """Return ``value`` as a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise FieldError(field, f"must be a number, got {type(value).__name__}")
    v = float(value)
    if not np.isfinite(v):
        raise FieldError(field, "must be finite")
    return v
