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

from ..model.geometry import Geometry
from .interval import interval_model, search_box, solve_interval, solve_interval_batch
from .results import DEFAULT_ACCURACY, STATUSES, Result, Results, Solution, SolveResult

GEOMETRY_METHODS = ("interval",)  # methods without a bundle; those on a bundle: cdprkit.fk.certified.METHODS


def _check_method(method: str) -> None:
    if method not in GEOMETRY_METHODS:
        raise ValueError(f"unknown method {method!r} (available: {', '.join(GEOMETRY_METHODS)})")


def solve(
    geometry: Geometry,
    lengths,
    method: str = "interval",
    region=None,
    accuracy: float = DEFAULT_ACCURACY,
    tolerance: float | None = None,
    **options,
) -> Result:
    """Every platform pose in `region` whose cable lengths are `lengths` (within the tolerance).

    region: None (the geometry's whole workspace), a pose `Workspace`, or a (3f, 2) box of
    reference-point coordinates (see `search_box`). accuracy: boxes narrower than this (metres)
    are not bisected further. tolerance: half-width of the cable-length intervals in metres
    (default: the geometry's cable_length_tolerance; 0 is treated as min_tolerance = 1e-10 m).
    Further options go to the compiled solver (max_boxes, max_time_s, hc4_ratio, bisector, buffer,
    newton_size, prove_size, ...; see docs/interval.md).
    """
    _check_method(method)
    return solve_interval(geometry, lengths, region=region, accuracy=accuracy, tolerance=tolerance, **options)


def solve_batch(
    geometry: Geometry,
    lengths,
    method: str = "interval",
    region=None,
    accuracy: float = DEFAULT_ACCURACY,
    tolerance: float | None = None,
    threads: int = 1,
    **options,
) -> Results:
    """`solve` for many length vectors (N, m) in the compiled core, GIL released, in input order.

    region: as for `solve` (shared by all rows), or an (N, 3f, 2) array with one reference-point
    box per row (the network path: a box around each guess).
    """
    _check_method(method)
    return solve_interval_batch(
        geometry, lengths, region=region, accuracy=accuracy, tolerance=tolerance, threads=threads, **options
    )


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
