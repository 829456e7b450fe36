"""Workspaces by sampling (thesis ch. 6): classical Monte Carlo and Gaussian Growth (GG).

Robot-agnostic and pure numpy: a workspace :class:`Problem` is a sampling space (the joint
coordinates q, or the independent ones q_ind of 6.5.2.2) plus a batch map
``q (N, n) -> (points (N, m, d), valid (N, m))`` giving, for each sample, its m candidate
task-space points (one per assembly mode; m = 1 for HyReCRo's H+ mode) and whether each one
satisfies every constraint (real FK, joint limits of dependent joints, no collision, narrow
orientation inequalities 6.16, ...). The map is built by ``robots/`` (``Robot.workspace_problem``);
nothing here knows a robot.

Cell database (6.4.1, fig. 6.7): a box B split into ``cells = (nx, ny[, nz])`` equal cells;
each cell stores up to ``Nc`` points and the joint vectors that produced them (first come,
first served). Axes with a single cell are not discretised (the planar slab of 6.5.2.1), so
neighbourhoods (fig. 6.1b) are the 8 (2 active axes) or 26 (3 active axes) surrounding cells.
Neighbours outside B count as empty, so the faces of B that cut the workspace show up as
boundary.

Sampling (6.1, 6.13): bounded coordinates ``q = q_min + (q_max - q_min) r`` with r uniform or
U-shaped beta(beta, beta); unbounded revolute coordinates (6.2.1.1) always uniform, and
wrapped into ``[q_min, q_max)`` after Gaussian steps.
Gaussian Growth (Algorithm 3) runs batched, in rounds: :mod:`kinematics.workspace.growth`
lists where it differs from the serial pseudo-code.

The package, one concern per module (everything is re-exported here):

- :mod:`~kinematics.workspace.spaces`: the types (:class:`SamplingSpace`, :class:`CellGrid`,
  :class:`Problem`, :class:`GGParams`), the limits and :func:`grid_from`;
- :mod:`~kinematics.workspace.result`: :class:`WorkspaceResult` and its boundary cells;
- :mod:`~kinematics.workspace.database`: the cell database and the batched map evaluation;
- :mod:`~kinematics.workspace.classical`: classical Monte Carlo and :func:`bounding_box`;
- :mod:`~kinematics.workspace.growth`: Gaussian Growth, its serial reference and :func:`warm_up`;
- :mod:`~kinematics.workspace.checks`: validation of ``beta``.
"""

from __future__ import annotations

from kinematics.workspace.checks import check_beta
from kinematics.workspace.classical import bounding_box, monte_carlo
from kinematics.workspace.growth import gaussian_growth, gaussian_growth_reference, seed_stage, warm_up
from kinematics.workspace.result import WorkspaceResult, boundary_mask
from kinematics.workspace.spaces import (
    CHUNK_S,
    GG_ROUND_S,
    MAX_CELLS,
    MAX_SLOTS,
    CancelFn,
    CellGrid,
    GGParams,
    Problem,
    ProgressFn,
    SamplingSpace,
    Status,
    WorkspaceMap,
    grid_from,
)

__all__ = [
    "CHUNK_S",
    "GG_ROUND_S",
    "MAX_CELLS",
    "MAX_SLOTS",
    "CancelFn",
    "CellGrid",
    "GGParams",
    "Problem",
    "ProgressFn",
    "SamplingSpace",
    "Status",
    "WorkspaceMap",
    "WorkspaceResult",
    "boundary_mask",
    "bounding_box",
    "check_beta",
    "gaussian_growth",
    "gaussian_growth_reference",
    "grid_from",
    "monte_carlo",
    "seed_stage",
    "warm_up",
]
