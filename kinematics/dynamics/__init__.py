"""Rigid-body dynamics and joint-space control of parallel robots (thesis 4.4.7).

:mod:`kinematics.dynamics.fivebar`: the constrained model of the 5R;
:mod:`kinematics.dynamics.control`: PID, computed torque, saturation;
:mod:`kinematics.dynamics.simulate`: the integrator (RK4 + coordinate projection) and the
run/trajectory data.
"""

from kinematics.dynamics.control import LAWS, Gains, Law
from kinematics.dynamics.fivebar import FiveBarInertia, FiveBarModel, FiveBarState
from kinematics.dynamics.simulate import (
    ConstrainedModel,
    ModeChange,
    Reference,
    Simulation,
    Trajectory,
    count_reflections,
)

__all__ = [
    "LAWS",
    "ConstrainedModel",
    "FiveBarInertia",
    "FiveBarModel",
    "FiveBarState",
    "Gains",
    "Law",
    "ModeChange",
    "Reference",
    "Simulation",
    "Trajectory",
    "count_reflections",
]
