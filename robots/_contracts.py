"""What the lab's shared boards require of a robot beyond :class:`robots.Robot`: small
Protocols a robot declares by subclassing them (``class ThreeRPR(Robot[G], CuspFinder[G])``),
so that mypy checks its signatures, and the lab finds with ``isinstance``.

Results are frozen dataclasses; each method name has one signature across robots.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from kinematics import taylor as T
    from kinematics.tracking import ModeTrack
    from robots._base import SingularityCurve

G_contra = TypeVar("G_contra", bound="DataclassInstance", contravariant=True)


@dataclass(frozen=True)
class PlanarWorkspaceMap:
    """A planar workspace on a grid: centres ``x (nx,)``, ``y (ny,)``, ``mask (nx, ny)``
    (reachable cells), its border polylines ``(k, 2)`` and, at constant orientation, the
    parallel-singularity curves ``(k, 2)`` inside it (none when not computed)."""

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray
    boundary: list[np.ndarray]
    singular: list[np.ndarray] = field(default_factory=list)

    @property
    def area(self) -> float:
        """Area of the reachable cells (grid cell size times their count)."""
        return float(self.mask.sum() * (self.x[1] - self.x[0]) * (self.y[1] - self.y[0]))


@runtime_checkable
class SliceSingularities(Protocol[G_contra]):
    """The singularity locus in the joint-space slice ``q[fixed] = value`` (fig. 4.10c):
    the lab's slice board. ``fixed`` is a joint name; ``samples`` the grid per axis."""

    def singularities(
        self, g: G_contra, *, fixed: str, value: float, samples: int
    ) -> list[SingularityCurve]: ...


@runtime_checkable
class ModeTracking(Protocol[G_contra]):
    """Continue the real assembly mode at pose ``previous (k,)`` to joints ``q (n,)`` with a
    verdict that it stayed the same mode (``success`` False when that is not certain): the
    lab moves the displayed mode this way and refreshes the complete FK in the background."""

    def track_mode(self, g: G_contra, previous: np.ndarray, q: np.ndarray) -> ModeTrack: ...


@runtime_checkable
class CuspFinder(Protocol[G_contra]):
    """Cusps (triple FK solutions) of the joint-space slice ``q[fixed] = value``: joints
    ``(m, n)``. ``fixed`` is a joint index."""

    def cusps(self, g: G_contra, fixed: int, value: float) -> np.ndarray: ...


@runtime_checkable
class PlanarWorkspace(Protocol[G_contra]):
    """The planar workspace at constant orientation ``phi`` (rad) or, with ``phi=None``, the
    reachable one (figs. 4.10a-b): the lab's workspace board."""

    def planar_workspace(self, g: G_contra, phi: float | None) -> PlanarWorkspaceMap: ...


@runtime_checkable
class TaylorAnalysis(Protocol[G_contra]):
    """The second-order Taylor analysis of an isolated singularity (3.6.1): the lab's Taylor
    panel. ``taylor_examples``: the singular points offered, by name (their ``perturb``
    parameter names and ``span``); ``taylor_stability`` answers the ``taylor-stability`` verb."""

    taylor_examples: ClassVar[dict[str, dict[str, Any]]]

    def taylor_model(self) -> T.Model: ...

    def taylor_stability(self, g: G_contra, body: Mapping[str, Any]) -> dict[str, Any]: ...


@dataclass(frozen=True)
class RealPlane:
    """The real plane of a two-joint robot for one joint vector (thesis 4.4.3): two families
    of constraint curves, polylines ``(k, 2)``, whose real intersections ``(m, 2)`` are the
    assembly modes, and named points ``(2,)`` drawn with them (the 5R's B1, B2)."""

    first: list[np.ndarray]
    second: list[np.ndarray]
    intersections: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    points: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class WorkspaceSlice:
    """A constant-orientation workspace slice on a grid: axes ``u (nu,)``, ``v (nv,)`` and
    ``inside (nu, nv)`` (reachable, within the joint limits and free of collisions);
    ``modes``: how many working modes reach each cell (when counted); ``colliding``: within
    the limits but in collision (when checked); ``boundary``: polylines ``(k, 2)`` where a
    joint reaches a limit (when traced)."""

    u: np.ndarray
    v: np.ndarray
    inside: np.ndarray
    modes: np.ndarray | None = None
    colliding: np.ndarray | None = None
    boundary: list[np.ndarray] = field(default_factory=list)
