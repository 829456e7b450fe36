"""Pure numpy/scipy kinematics: batch-first functions, no GUI, web or serial imports.

Every public function takes arrays shaped ``(*batch, n)`` and returns arrays shaped
``(*batch, ...)``; inputs are never mutated. Docstrings cite the thesis (Peidró, 2018)
equation they implement.

Some hot paths are compiled with numba (plain Python over arrays, same inputs and outputs):
the workspace engine's rounds (:mod:`kinematics._workspace_kernels`), the HyReCRo
workspace maps (:mod:`kinematics.hyrecro.workspace`; a workspace run evaluates ~1e8 attempts),
the Stewart FK's path tracker (:mod:`kinematics._homotopy_kernels`), the Newton polish of
the three-circle FK of the 3RPR and 3RRR (:mod:`kinematics._circle_kernels`) and the A* search
of :mod:`kinematics.planning` (each checked against a numpy or plain-Python reference).
Their parallel loops need a thread-safe threading layer (OpenMP or TBB, never numba's
workqueue, which aborts the process when two threads, e.g. two lab jobs, launch kernels at
once): it is selected here, before any kernel runs.
"""

import numba

from kinematics._checks import (
    FieldError,
    check_batch,
    check_finite,
    check_int,
    check_number,
    check_positive,
    check_range,
)

numba.config.THREADING_LAYER = "threadsafe"  # type: ignore[attr-defined]  # set by numba.config at import

__all__ = [
    "FieldError",
    "check_batch",
    "check_finite",
    "check_int",
    "check_number",
    "check_positive",
    "check_range",
]
