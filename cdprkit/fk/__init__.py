"""Forward kinematics: `solve(geometry, lengths)` -> every pose in a region, with a certificate.

method="interval" runs the branch-and-bound interval solver of the compiled core (paper,
section 3.2). It finds every solution in the search region and says what it proved
(docs/interval.md gives the precise statements):

  unique         exactly one solution in the region, proven (existence and uniqueness)
  multiple       two or more distinct solutions, each proven, and nothing else in the region
  none           proven: no pose in the region has these cable lengths (within the tolerance)
  undecided      limits reached, or boxes at the accuracy that could be neither proven nor excluded
  invalid_input  NaN, infinite, negative or wrong-length lengths
"""

from __future__ import annotations

from .interval import GEOMETRY_METHODS, interval_model, search_box, solve, solve_batch
from .results import DEFAULT_ACCURACY, STATUSES, Result, Results, Solution, SolveResult

__all__ = [
    "DEFAULT_ACCURACY",
    "GEOMETRY_METHODS",
    "STATUSES",
    "Result",
    "Results",
    "Solution",
    "SolveResult",
    "interval_model",
    "search_box",
    "solve",
    "solve_batch",
]
