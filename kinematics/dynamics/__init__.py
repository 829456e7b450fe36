"""Rigid-body dynamics and joint-space control of parallel robots (thesis 4.4.7).

:mod:`kinematics.dynamics.fivebar`, :mod:`kinematics.dynamics.threerrr`: the constrained
models of the 5R and the 3RRR;
:mod:`kinematics.dynamics.control`: PID, computed torque, saturation;
:mod:`kinematics.dynamics.simulate`: the integrator (RK4 + coordinate projection) and the
run/trajectory data.
"""

from kinematics.dynamics.control import LAWS, Gains, Law
from kinematics.dynamics.fivebar import FiveBarInertia, FiveBarModel, ModelState
from kinematics.dynamics.simulate import (
    ConstrainedModel,
    ModeChange,
    Reference,
    Simulation,
    Trajectory,
    count_reflections,
)
from kinematics.dynamics.threerrr import ThreeRRRInertia, ThreeRRRModel

__all__ = [
    "LAWS",
    "ConstrainedModel",
    "FiveBarInertia",
    "FiveBarModel",
    "ModelState",
    "Gains",
    "Law",
    "ModeChange",
    "Reference",
    "Simulation",
    "ThreeRRRInertia",
    "ThreeRRRModel",
    "Trajectory",
    "count_reflections",
]
