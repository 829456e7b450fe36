"""Helpers shared by the planar robots 5R, 3RPR and 3RRR (option parsing, JSON of polylines)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, overload

import numpy as np

from kinematics import FieldError, check_int, check_number, rotations


class PlatformFrameXYPhi:
    """Mixin for planar robots with pose (x, y, phi): the lab's drag handle is the platform
    frame at (x, y, 0) turned by phi about +z, translating in x, y and rotating."""

    ee_dofs = ((True, True, False), True)

    def ee_frame(self, g: object, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xr = np.real(np.asarray(x, dtype=complex)).astype(float)
        return np.array([xr[0], xr[1], 0.0]), rotations.wxyz_from_yaw(float(xr[2]))

    def pose_from_frame(self, g: object, position: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
        return np.array([float(position[0]), float(position[1]), rotations.yaw_from_wxyz(wxyz)])


def check_options(options: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise FieldError(unknown[0], f"unknown option; expected one of {sorted(allowed)}")


def int_value(options: Mapping[str, Any], name: str, default: int, lo: int, hi: int) -> int:
    return check_int(options.get(name, default), name, lo, hi)


@overload
def float_value(options: Mapping[str, Any], name: str, default: float, lo: float, hi: float) -> float: ...


@overload
def float_value(
    options: Mapping[str, Any], name: str, default: None, lo: float, hi: float
) -> float | None: ...


def float_value(
    options: Mapping[str, Any], name: str, default: float | None, lo: float, hi: float
) -> float | None:
    """A finite number in [lo, hi] (or ``default`` when absent; ``None`` allowed as value
    only when the default is None)."""
    v = options.get(name, default)
    if v is None and default is None:
        return None
    return check_number(v, name, lo, hi)


def choice(options: Mapping[str, Any], name: str, default: str, allowed: Sequence[str]) -> str:
    v = options.get(name, default)
    if v not in allowed:
        raise FieldError(name, f"must be one of {list(allowed)}")
    return str(v)


def polylines(lines: Sequence[np.ndarray]) -> list[list[list[float]]]:
    """JSON of polylines ``(k, d)``."""
    return [np.asarray(ln, dtype=float).round(12).tolist() for ln in lines]
