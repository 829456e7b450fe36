"""The options of every robot verb as one pydantic model per (robot kind, verb).

Each model forbids unknown fields, types each option and bounds it with the limits that
do not depend on the design (a number of samples, a choice of names); a bad option is a
422 naming the field, and the model documents the body in OpenAPI. The limits that depend
on the design (a slice value inside the joint limits, a point of the design's scale) stay
in ``robots/``, which raises FieldError (also a 422 naming the field).

The routes pass the validated options on as a dict without the unset ones
(:func:`option_values`), so a robot's own default applies where the model has none.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool

from app.api.schemas import Geometry, Named
from robots._base import MAX_ANGLE, MAX_OPTION
from robots.hyrecro import MAX_SAMPLES as HYRECRO_MAX_SAMPLES
from robots.hyrecro import MAX_SEED as HYRECRO_MAX_SEED
from robots.tricept import MIN_SLICE_VALUE as TRICEPT_MIN_SLICE_VALUE

Number = Annotated[float, Field(strict=True, ge=-MAX_OPTION, le=MAX_OPTION)]
Pair = Annotated[list[Number], Field(min_length=2, max_length=2)]
Angle = Annotated[float, Field(strict=True, ge=-MAX_ANGLE, le=MAX_ANGLE, description="rad")]
#: a platform orientation of the planar workspaces (rad)
Orientation = Annotated[float, Field(strict=True, ge=-2 * math.pi, le=2 * math.pi, description="rad")]


class Options(BaseModel):
    """The common part of every verb body: the design overrides."""

    model_config = ConfigDict(allow_inf_nan=False, extra="forbid")
    geometry: Geometry = Field(None, description="overrides of the default design")


def option_values(options: Options) -> dict[str, Any]:
    """The verb's options (``geometry`` apart) as the dict the robot's handler reads: unset
    and null options left out (the handler's defaults apply)."""
    return options.model_dump(exclude={"geometry"}, exclude_none=True)


def _samples(default: int, lo: int, hi: int, doc: str = "grid size") -> Any:
    return Field(default, strict=True, ge=lo, le=hi, description=f"{doc} ({lo}..{hi})")


# -- singularities -----------------------------------------------------------------------


class NoOptions(Options):
    pass


class BranchSamples(Options):
    """2RPR-PR, HyReCRo: the singularity branches (3.23) sampled over phi in [-pi, pi]."""

    samples: int = _samples(721, 16, 20000, "phi samples")


class FiveBarSingularities(Options):
    samples: int = _samples(181, 32, 721)


class UPSUSingularities(Options):
    samples: int = _samples(181, 32, 361)


class ThreeRPRSlice(Options):
    """A slice rho_fixed = value of the joint space (value inside the joint's limits)."""

    fixed: Literal["rho1", "rho2", "rho3"] = "rho2"
    value: Number | None = Field(None, description="the fixed joint's value (default: home)")
    samples: int = _samples(151, 48, 361)


class ThreeRRRSlice(Options):
    """A slice alpha_fixed = value of the joint space."""

    fixed: Literal["alpha1", "alpha2", "alpha3"] = "alpha1"
    value: float | None = Field(None, strict=True, ge=-math.pi, le=math.pi, description="rad (default: home)")
    samples: int = _samples(121, 48, 241)


class TriceptSlice(Options):
    """3UPS-PU: the slice l_fixed = value of the joint space (value positive)."""

    fixed: Literal["l1", "l2", "l3"] = "l3"
    value: float | None = Field(
        None, strict=True, ge=TRICEPT_MIN_SLICE_VALUE, le=MAX_OPTION, description="(default: home)"
    )
    samples: int = _samples(121, 32, 361)


class DeltaSingularities(Options):
    slice: Literal["joints", "pose"] = "joints"
    fixed: Literal["theta1", "theta2", "theta3"] | None = Field(
        None, description="joint slice (default theta3)"
    )
    value: Number | None = Field(None, description="the fixed coordinate (default: home / 0)")
    axes: list[Literal["x", "y", "z"]] | None = Field(
        None, min_length=2, max_length=2, description="pose slice: two pose names (default x, z)"
    )
    lo: Number | Pair | None = Field(None, description="joint slice: a number; pose slice: a pair")
    hi: Number | Pair | None = Field(None, description="as lo")
    samples: int = _samples(181, 16, 600)


class StewartSingularities(Options):
    slice: Literal["pose", "joints"] = "pose"
    axes: list[str] | None = Field(
        None, min_length=2, max_length=2, description="two pose names, or two joint names"
    )
    at: dict[str, Number] | None = Field(None, description="the fixed coordinates (pose or joints)")
    lo: Pair | None = None
    hi: Pair | None = None
    samples: int = _samples(100, 16, 400, "pose slice grid")


# -- other verbs -------------------------------------------------------------------------


class FiveBarTaskPlane(Options):
    samples: int = _samples(161, 32, 401)


class FiveBarJointPlane(Options):
    samples: int = _samples(121, 16, 361)


class FourBarConfigurationSpace(Options):
    samples: int = _samples(361, 16, 4001, "samples of the input angle")


class OneJointVector(Options):
    joints: Named = Field(..., description="{name: number}: one joint vector")


class UPSURealPlane(OneJointVector):
    samples: int = _samples(181, 32, 361)


class PlanarWorkspace(Options):
    phi: Orientation | None = Field(None, description="platform orientation (rad); default: every phi")
    samples: int = _samples(121, 32, 301)


class ThreeRPRTransition(Options):
    path: Literal["t0", "rho2-circle"] = "t0"
    steps: int = _samples(240, 16, 2000, "path steps")


class TaylorStability(Options):
    """Second-order Taylor analysis of an isolated singularity (thesis 3.6)."""

    point: dict[str, Number] = Field(..., description="the singular output point {name: value}")
    perturb: list[str] = Field(..., min_length=1, max_length=2, description="one or two parameters")
    parameters: dict[str, Number] | None = Field(None, description="overrides of the design parameters g")
    span: list[Annotated[float, Field(strict=True, gt=0.0, le=MAX_OPTION)]] | None = Field(
        None, min_length=1, max_length=2, description="perturbation half-widths (default 0.01)"
    )
    samples: int = _samples(41, 3, 101, "sign-map samples per axis")
    check: int = Field(0, strict=True, ge=0, le=15, description="perturbed loci compared with the prediction")
    perturbation: list[Number] | None = Field(None, min_length=1, max_length=2)


class HyReCRoPSIK(Options):
    """PSIK (5.20)-(5.29)."""

    fixed_foot: Literal["A", "B"]
    mu: Number
    omega: Angle
    y1: Number
    y2: Number


class HyReCRoFeasibleRegion(Options):
    pose: Named = Field(..., description="{T: 4x4}")
    samples: int = _samples(50_000, 1, HYRECRO_MAX_SAMPLES, "Monte Carlo samples")
    seed: int = Field(0, strict=True, ge=0, le=HYRECRO_MAX_SEED)
    collisions: StrictBool = False


class HyReCRoPSIKWorkspace(Options):
    samples: int = _samples(20_000, 1, HYRECRO_MAX_SAMPLES, "Monte Carlo samples")
    seed: int = Field(0, strict=True, ge=0, le=HYRECRO_MAX_SEED)


class HyReCRoBranch(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sigma1: Literal[-1, 1] | None = Field(None, description="Case 1 only (R33^2 != 1)")
    sigma2: Literal[-1, 1]


class HyReCRoIK(Options):
    """General IK (5.4): every branch, the redundancy resolved by ``decision`` (closed form)
    or by the posture nearest ``reference``."""

    pose: Named = Field(..., description="{T: 4x4} (T_B/A, eq. 5.41), or {T: [4x4, ...]} (a batch)")
    decision: dict[str, Number] | None = Field(
        None, description="{phi1B, yB, y1A, y1B} (+ phi2B when R33^2 = 1): the decision variables"
    )
    branch: HyReCRoBranch | None = Field(None, description="one branch {sigma1, sigma2} (default: all)")
    reference: Named | None = Field(
        None, description="joints the resolved posture stays nearest (default home)"
    )


class StewartTrack(Options):
    joints: Named = Field(..., description="{name: number | [numbers]}")
    previous: Named = Field(..., description="the previous pose, one per joint vector")


class StewartCollisions(Options):
    pose: Named = Field(..., description="one pose {name: number}")


#: the singularities options of each robot kind
SINGULARITIES: dict[str, type[Options]] = {
    "2rpr-pr": BranchSamples,
    "5r": FiveBarSingularities,
    "3rpr": ThreeRPRSlice,
    "3rrr": ThreeRRRSlice,
    "delta": DeltaSingularities,
    "stewart": StewartSingularities,
    "hyrecro": BranchSamples,
    "4bar": NoOptions,
    "2ups-u": UPSUSingularities,
    "3ups-pu": TriceptSlice,
}

#: the options of each robot-specific verb
VERBS: dict[tuple[str, str], type[Options]] = {
    ("2rpr-pr", "taylor-stability"): TaylorStability,
    ("5r", "task-plane"): FiveBarTaskPlane,
    ("5r", "real-plane"): OneJointVector,
    ("5r", "joint-plane"): FiveBarJointPlane,
    ("3rpr", "planar-workspace"): PlanarWorkspace,
    ("3rpr", "analytic"): ThreeRPRSlice,
    ("3rpr", "transition"): ThreeRPRTransition,
    ("3rpr", "cusps"): ThreeRPRSlice,
    ("3rpr", "taylor-stability"): TaylorStability,
    ("3rrr", "planar-workspace"): PlanarWorkspace,
    ("3rrr", "cusps"): ThreeRRRSlice,
    ("stewart", "fk-track"): StewartTrack,
    ("stewart", "collisions"): StewartCollisions,
    ("hyrecro", "psik"): HyReCRoPSIK,
    ("hyrecro", "feasible-region"): HyReCRoFeasibleRegion,
    ("hyrecro", "psik-workspace"): HyReCRoPSIKWorkspace,
    ("hyrecro", "module-workspace"): NoOptions,
    ("4bar", "configuration-space"): FourBarConfigurationSpace,
    ("2ups-u", "real-plane"): UPSURealPlane,
    ("2ups-u", "taylor-stability"): TaylorStability,
    ("3ups-pu", "special-singularities"): NoOptions,
}

#: the IK options of the robots whose ``ik`` takes keyword options
IK: dict[str, type[Options]] = {"hyrecro": HyReCRoIK}
