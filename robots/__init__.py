"""The robot registry: one module per robot, listed explicitly here.

A robot added to :data:`REGISTRY` appears in the REST API, the lab's robot list and the
parametrized tests without edits to ``app/``.
"""

from __future__ import annotations

from typing import Any

from robots._base import (
    MAX_BATCH,
    Box,
    FKSolutions,
    IKSolutions,
    JointSpec,
    Polygon,
    PoseSpec,
    Primitive,
    Robot,
    Segment,
    SingularityCurve,
    Sphere,
    geometry_to_dict,
    scalar_fields,
)
from robots._contracts import (
    CuspFinder,
    ModeTracking,
    PlanarWorkspace,
    PlanarWorkspaceMap,
    RealPlane,
    SliceSingularities,
    TaylorAnalysis,
    WorkspaceSlice,
)
from robots._params import GeometryEntry, field_message, geometry_entries, length_unit
from robots._planning import EndpointSpec, PlanningRobot, PlanResult
from robots._workspace import WorkspaceSpec, orientation_names
from robots.delta import Delta, DeltaGeometry
from robots.fivebar import FiveBar, FiveBarGeometry
from robots.fourbar import FourBar, FourBarGeometry
from robots.hyrecro import HyReCRo, HyReCRoGeometry
from robots.rprpr import RPRPR, RPRPRGeometry
from robots.stewart import Stewart, StewartGeometry
from robots.threerpr import ThreeRPR, ThreeRPRGeometry
from robots.threerrr import ThreeRRR, ThreeRRRGeometry
from robots.tricept import Tricept, TriceptGeometry
from robots.upsu import UPSU, UPSUGeometry

#: kind -> robot instance, in the order the lab lists them.
REGISTRY: dict[str, Robot[Any]] = {
    r.kind: r
    for r in (
        RPRPR(),
        HyReCRo(),
        FiveBar(),
        ThreeRPR(),
        ThreeRRR(),
        Delta(),
        Stewart(),
        FourBar(),
        UPSU(),
        Tricept(),
    )
}


def get(kind: str) -> Robot[Any]:
    """The registered robot ``kind``; ``KeyError`` if unknown."""
    return REGISTRY[kind]


__all__ = [
    "MAX_BATCH",
    "REGISTRY",
    "Box",
    "CuspFinder",
    "ModeTracking",
    "Delta",
    "DeltaGeometry",
    "EndpointSpec",
    "FiveBar",
    "FiveBarGeometry",
    "FourBar",
    "FourBarGeometry",
    "FKSolutions",
    "GeometryEntry",
    "HyReCRo",
    "HyReCRoGeometry",
    "IKSolutions",
    "JointSpec",
    "PlanResult",
    "PlanarWorkspace",
    "PlanarWorkspaceMap",
    "PlanningRobot",
    "Polygon",
    "PoseSpec",
    "Primitive",
    "RPRPR",
    "RealPlane",
    "RPRPRGeometry",
    "Robot",
    "Segment",
    "SliceSingularities",
    "TaylorAnalysis",
    "SingularityCurve",
    "Sphere",
    "WorkspaceSlice",
    "Stewart",
    "StewartGeometry",
    "ThreeRPR",
    "ThreeRPRGeometry",
    "ThreeRRR",
    "ThreeRRRGeometry",
    "Tricept",
    "TriceptGeometry",
    "UPSU",
    "UPSUGeometry",
    "WorkspaceSpec",
    "field_message",
    "geometry_entries",
    "geometry_to_dict",
    "length_unit",
    "orientation_names",
    "scalar_fields",
    "get",
]
