"""Stewart-Gough platform (6-UPS) kinematics, thesis 4.3.1 and 7.3.1, eq. (7.9).

Frames and units: base frame W with +z up; ``a (6, 3)`` are the centres A_j of the universal
joints in W, ``b (6, 3)`` the centres B_j of the spherical joints in the platform frame
Sigma. Pose ``x = (x, y, z, alpha, beta, gamma)``: the origin P of Sigma in W and the XYZ
Euler angles, ``R = Rx(alpha) Ry(beta) Rz(gamma)`` (eq. 7.9). Joints: leg lengths
``rho_j = |R b_j + p - a_j|``. Lengths in metres, angles in radians.

Forward kinematics (:func:`forward`) finds *every* assembly mode, complex ones included,
without a starting guess: a parameter homotopy (Sommese & Wampler 2005, ch. 7) follows the
40 solutions of a generic complex Stewart platform (computed once per process with a
128-path total-degree homotopy, :func:`start_system`) to the target design and leg lengths.
The unknowns are Study's soma coordinates ``z = (e, g)`` in P^7 (Wampler 1996): rotation
quaternion ``e`` and ``g = p e / 2``, constrained by the Study quadric ``e . g = 0``; each leg
(7.9) multiplied by ``e . e`` is the homogeneous quadric

    c_j (e.e) + 4 g.g + 4 g.(e b_j) - 2 a_j.vec(e b_j e*) - 4 a_j.vec(g e*) = 0,
    c_j = a_j.a_j + b_j.b_j - rho_j^2,

so the system is seven quadrics on a random affine patch. The paths run in compiled code
(:mod:`kinematics._homotopy_kernels`); failed ones are tracked again along other routes,
poses at infinity are told apart by a projective end game, and the conjugate (and mirror)
images of every solution are checked (:mod:`kinematics.stewart._paths`).
:func:`forward_tracking` is the fast local solver that continues one assembly mode from the
previous pose (Newton); :func:`track_mode` continues one with the checks that it stayed the
same mode (contracting Newton steps, det J_pose keeping its sign), for the lab's sliders.

Modules: ``_euler`` (rotations), ``_legs`` (IK and Jacobians), ``_soma`` (soma coordinates
and leg quadrics), ``_start`` (the start system), ``_paths`` (tracking, checks and repairs),
``_forward`` (the complete FK), ``_tracking`` (the local solver), ``_mode`` (the checked
continuation of one mode), ``_slices`` (singularity
slices), ``_families`` (random designs by family, with their solution counts); everything
public is re-exported here.
"""

from kinematics.stewart._euler import euler_from_matrix, euler_matrix, wrap_angles
from kinematics.stewart._forward import MERGE_TOL, REAL_TOL, StewartForward, WarmStart, forward, warm_up
from kinematics.stewart._legs import (
    det_jpose,
    inverse,
    leg_vectors,
    pose_jacobian,
    twist_jacobian,
)
from kinematics.stewart._mode import track_mode
from kinematics.stewart._slices import (
    IDENTICALLY_SINGULAR,
    singularity_slice_joints,
    singularity_slice_pose,
)
from kinematics.stewart._soma import _leg_quadrics as _leg_quadrics
from kinematics.stewart._soma import pose_from_soma, soma_from_pose
from kinematics.stewart._start import GENERIC_COUNT, START_SEED, StartSystem, start_system
from kinematics.stewart._tracking import TrackedPose, forward_tracking, track_trajectory
from kinematics.stewart._tracking import _newton as _newton

__all__ = [
    "GENERIC_COUNT",
    "IDENTICALLY_SINGULAR",
    "MERGE_TOL",
    "REAL_TOL",
    "START_SEED",
    "StartSystem",
    "StewartForward",
    "TrackedPose",
    "WarmStart",
    "det_jpose",
    "euler_from_matrix",
    "euler_matrix",
    "forward",
    "forward_tracking",
    "inverse",
    "leg_vectors",
    "pose_from_soma",
    "pose_jacobian",
    "singularity_slice_joints",
    "singularity_slice_pose",
    "soma_from_pose",
    "start_system",
    "track_mode",
    "track_trajectory",
    "twist_jacobian",
    "warm_up",
    "wrap_angles",
]
