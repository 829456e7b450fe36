"""Lab panels: generic ones for every robot, plus optional robot-specific ones.

How to add a panel
------------------
A panel is a class constructed as ``Panel(session)`` (see :class:`app.lab.session.Session`).
In ``__init__`` it adds its GUI (ideally inside ``session.tabs.add_tab(...)`` or a
``session.client.gui.add_folder(...)``) and its scene nodes (under its own path, e.g.
``/panels/<name>/...``, or on a board from ``session.board(name, xrange=..., yrange=...,
title=..., xlabel=..., ylabel=...)``), then calls ``session.on_change(self.update)``.
``update(changed)`` is called after every redraw with a subset of
``{"q", "geometry", "selection"}``; it must be cheap (it runs on every slider event) and
must not do maths itself: ask ``session.robot`` (``robots/``) for data. Background work
runs in a worker from ``session.add_worker(job, on_error)``, whose job writes to the tab only
inside ``with worker.drawing():`` (the tab's one alive guard). ``close()`` releases threads
or jobs. Useful session state: ``robot``, ``g`` (geometry), ``q`` (joints), ``fk``
(all FK solutions at ``q``), ``order`` (label -> solution index, tracked), ``selected``
(label), ``x`` (selected pose), ``set_joints``, ``set_pose``, ``select``, ``set_geometry``,
``notify``, ``lock``, ``app`` (the LabServer: settings and shared services).

Register robot-specific panels in :data:`ROBOT_PANELS` under the robot kind, and panels
that apply to every robot in :data:`GENERIC_PANELS` (each entry may decline a robot by
returning False from its ``applies(robot)`` staticmethod).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

from app.lab.panels.barriers import BarriersPanel
from app.lab.panels.complex_plane import ComplexPlanePanel
from app.lab.panels.delta import DeltaPanel
from app.lab.panels.dynamics import DynamicsPanel
from app.lab.panels.fivebar import FiveBarPanel
from app.lab.panels.fourbar import FourBarPanel
from app.lab.panels.hyrecro import HyReCRoPanel
from app.lab.panels.joint_plane import JointPlanePanel
from app.lab.panels.planning import PlanningPanel
from app.lab.panels.real_robot import RealRobotPanel
from app.lab.panels.rprpr import RPRPRPanel
from app.lab.panels.stewart import StewartPanel
from app.lab.panels.taylor import TaylorPanel
from app.lab.panels.threerpr import ThreeRPRPanel
from app.lab.panels.threerrr import ThreeRRRPanel
from app.lab.panels.tricept import TriceptPanel
from app.lab.panels.upsu import UPSUPanel
from app.lab.panels.workspace import WorkspacePanel

if TYPE_CHECKING:
    from app.lab.session import Session
    from robots import Robot


class Panel(Protocol):
    def update(self, changed: set[str]) -> None: ...

    def close(self) -> None: ...


PanelFactory = Callable[["Session"], Panel]

#: panels offered for every robot whose ``applies(robot)`` is true, in this order
GENERIC_PANELS: list[type] = [ComplexPlanePanel, JointPlanePanel, WorkspacePanel, RealRobotPanel]
#: the research tools that start empty until run (interior barriers, path planning, Taylor
#: stability, the dynamic simulation, which draws on the joint plane): offered after the
#: robot's own panels, so that a robot's first plot is one that shows something at once
ANALYSIS_PANELS: list[type] = [BarriersPanel, PlanningPanel, TaylorPanel, DynamicsPanel]

#: robot kind -> extra panels
ROBOT_PANELS: dict[str, list[type]] = {
    "2rpr-pr": [RPRPRPanel],
    "5r": [FiveBarPanel],
    "3rpr": [ThreeRPRPanel],
    "3rrr": [ThreeRRRPanel],
    "hyrecro": [HyReCRoPanel],
    "delta": [DeltaPanel],
    "stewart": [StewartPanel],
    "4bar": [FourBarPanel],
    "2ups-u": [UPSUPanel],
    "3ups-pu": [TriceptPanel],
}


def panels_for(robot: Robot) -> list[PanelFactory]:
    def offered(panels: list[type]) -> list[type]:
        return [p for p in panels if getattr(p, "applies", lambda r: True)(robot)]

    return [*offered(GENERIC_PANELS), *ROBOT_PANELS.get(robot.kind, []), *offered(ANALYSIS_PANELS)]
