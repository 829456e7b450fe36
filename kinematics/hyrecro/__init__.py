"""HyReCRo biped climbing robot (thesis ch. 5): module FK, chain FK, PSIK, general IK and the
feasible regions R_f of Algorithm 1.

Frames and units (thesis figs. 5.1-5.3): every frame of leg j in {A, B} lies in the plane
Pi_j of the leg. Foot frame j: origin on the foot platform, +Y_j along the leg, +Z_j normal
to Pi_j. F_j is fixed to the core link, G_j to the platform of module 2, H_j to the hip
(a rotation theta_j about Y of G_j, eq. 5.16); H_B is at (t, 0, 0) in H_A (eq. 5.19).
``T_B_A`` is the 4x4 transform of foot B in the frame of foot A (eq. 5.41). Lengths are in
the units of the geometry (cm for the thesis designs), angles in radians.

The geometry is passed as the 6-tuple ``g = (b, p, rho0, drho, t, h)`` (thesis 5.1); the
caller (``robots.hyrecro``) validates it. Each leg has two symmetric 2RPR-PR modules
(a1 = -a2 = b, b1 = b2 = p): module i of leg j has actuator lengths (l_ij, r_ij) in
[rho0, rho0 + drho] and pose (phi_ij, y_ij) (eqs. 5.1-5.2).

Joint vectors are ordered ``JOINTS``; the intermediate coordinates (thesis 5.4.2) are
ordered ``INTERMEDIATE``. Everything is batch-first and never mutates its inputs.

The package, one concern per module (every public name is re-exported here):
:mod:`~kinematics.hyrecro.common` (orderings, tolerances), :mod:`~kinematics.hyrecro.modules`
(the 2RPR-PR modules), :mod:`~kinematics.hyrecro.chain` (frames and chain FK),
:mod:`~kinematics.hyrecro.psik` (PSIK), :mod:`~kinematics.hyrecro.ik` (general IK),
:mod:`~kinematics.hyrecro.feasible` (R_f), :mod:`~kinematics.hyrecro.euler` (ZXZ angles,
postures). :mod:`~kinematics.hyrecro.collision` (python-fcl cuboids) and
:mod:`~kinematics.hyrecro.workspace` (the compiled workspace maps) are imported on use.
"""

from __future__ import annotations

from kinematics.hyrecro.chain import (
    T_G_F,
    T_H_G,
    T_HB_HA,
    Forward,
    T_F_foot,
    T_H_foot,
    forward,
    invert_transform,
    leg_frames,
)
from kinematics.hyrecro.common import (
    CASE2_TOL,
    INTERMEDIATE,
    JOINTS,
    LIMIT_TOL,
    REAL_TOL,
    RF_CHUNK,
    Geometry,
    wrap,
)
from kinematics.hyrecro.euler import euler_zxz_from_matrix, euler_zxz_matrix, posture_at
from kinematics.hyrecro.feasible import FeasibleRegion, branches, feasible_region
from kinematics.hyrecro.ik import (
    Intermediate,
    Inverse,
    inverse,
    is_case2,
    joints_from_intermediate,
    phi_difference_B,
    solve_intermediate,
    y1_range,
)
from kinematics.hyrecro.modules import (
    ModuleForward,
    in_module_workspace,
    module_forward,
    module_inverse,
    module_workspace_outline,
    phi_limit,
    y_bounds,
)
from kinematics.hyrecro.psik import PSIK, psik, psik_pose, psik_workspace

__all__ = [
    "CASE2_TOL",
    "FeasibleRegion",
    "Forward",
    "Geometry",
    "INTERMEDIATE",
    "Intermediate",
    "Inverse",
    "JOINTS",
    "LIMIT_TOL",
    "ModuleForward",
    "PSIK",
    "REAL_TOL",
    "RF_CHUNK",
    "T_F_foot",
    "T_G_F",
    "T_HB_HA",
    "T_H_G",
    "T_H_foot",
    "branches",
    "euler_zxz_from_matrix",
    "euler_zxz_matrix",
    "feasible_region",
    "forward",
    "in_module_workspace",
    "inverse",
    "invert_transform",
    "is_case2",
    "joints_from_intermediate",
    "leg_frames",
    "module_forward",
    "module_inverse",
    "module_workspace_outline",
    "phi_difference_B",
    "phi_limit",
    "posture_at",
    "psik",
    "psik_pose",
    "psik_workspace",
    "solve_intermediate",
    "wrap",
    "y1_range",
    "y_bounds",
]
