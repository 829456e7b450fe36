"""Pydantic request/response schemas of REST API v1 (structure only; values are validated
by ``robots/`` once, which raises FieldError -> 422 naming the field)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema

#: ``{name: number | [numbers]}``: documented for schema-driven clients; the names and the
#: declared ranges are checked by ``robots/`` (one FieldError naming the field)
_NUMBERS = {"anyOf": [{"type": "number"}, {"type": "array", "items": {"type": "number"}, "minItems": 1}]}
Named = Annotated[dict[str, Any], WithJsonSchema({"type": "object", "additionalProperties": _NUMBERS})]
#: geometry overrides: numbers, or arrays of numbers / of number triples (Stewart a, b)
_GEOMETRY_VALUE = {"anyOf": [{"type": "number"}, {"type": "array", "items": {}}]}
Geometry = Annotated[
    dict[str, Any] | None,
    WithJsonSchema(
        {"anyOf": [{"type": "object", "additionalProperties": _GEOMETRY_VALUE}, {"type": "null"}]}
    ),
]


class _Model(BaseModel):
    model_config = ConfigDict(allow_inf_nan=False, extra="forbid")


class JointInfo(BaseModel):
    name: str
    min: float
    max: float
    unit: str


class RobotInfo(BaseModel):
    kind: str
    name: str
    joints: list[JointInfo]
    pose: list[str]
    geometry: dict[str, Any]
    #: unit and one-line meaning (thesis notation) of each geometry field
    geometry_fields: dict[str, dict[str, str]] = {}
    presets: dict[str, dict[str, Any]]


class FKRequest(_Model):
    geometry: Geometry = Field(None, description="overrides of the default design")
    joints: Named = Field(
        ..., description="{name: number} or {name: [numbers]} (a batch, all of equal length)"
    )
    track: bool = Field(False, description="batch only: keep solution labels continuous along the batch")


class FKSolution(BaseModel):
    model_config = ConfigDict(extra="allow")
    pose: dict[str, Any]
    imag: dict[str, Any]
    real: bool
    multiplicity: int | None = None


class FKResponse(BaseModel):
    solutions: list[FKSolution] | None = None
    batch: list[list[FKSolution]] | None = None
    joints_within_limits: bool | list[bool] = Field(
        ..., description="whether the given joints lie inside the joint limits (one per batch row)"
    )


class IKRequest(_Model):
    """Extra top-level fields are robot-specific IK options (e.g. HyReCRo's ``decision``
    and ``branch``): forwarded to ``Robot.ik`` as the keyword-only arguments it declares;
    any other field is a 422 naming it."""

    model_config = ConfigDict(allow_inf_nan=False, extra="allow")
    geometry: Geometry = None
    pose: dict[str, Any] = Field(..., description="{name: number | [numbers]} (HyReCRo: {T: 4x4})")


class IKSolution(BaseModel):
    model_config = ConfigDict(extra="allow")
    joints: dict[str, float]
    real: bool
    within_limits: bool


class IKResponse(BaseModel):
    solutions: list[IKSolution] | None = None
    batch: list[list[IKSolution]] | None = None


class SingularityPoint(BaseModel):
    joints: dict[str, float]
    pose: dict[str, Any]


class SingularityCurveOut(BaseModel):
    type: Literal["parallel", "serial"]
    label: str = ""
    points: list[SingularityPoint]


class SingularitiesResponse(BaseModel):
    curves: list[SingularityCurveOut]
