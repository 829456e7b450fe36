"""Pure numpy/scipy kinematics: batch-first functions, no GUI, web or serial imports.

Every public function takes arrays shaped ``(*batch, n)`` and returns arrays shaped
``(*batch, ...)``; inputs are never mutated. Docstrings cite the thesis (Peidró, 2018)
equation they implement.
"""

from kinematics._checks import FieldError, check_batch, check_finite, check_positive

__all__ = ["FieldError", "check_batch", "check_finite", "check_positive"]
