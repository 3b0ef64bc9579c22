"""The certified method one pose at a time, in one compiled call (`_core.PoseSolver`), and the
streaming tracker that starts from the previous certified pose (`_core.Tracker`).

`bundle.solve(lengths)` and `bundle.tracker(...)` use these. The compiled path runs the same
steps as `solve_many` (cdprkit/cpp/include/cdprkit/pose_solver.hpp): network guess, the
calibrated box, the certified solve, widening ×4 while the box holds no pose, the rigid fit; so
both give the same status and pose. Python only checks the lengths; the Result comes made.
"""

from __future__ import annotations

import numpy as np

import cdprkit._core as _core

from .certified import WIDENING_FACTOR
from .interval import _options, interval_model, search_box, solver_params
from .results import DEFAULT_ACCURACY, Result

_core.set_result_type(Result)  # the compiled one-pose calls return this class, every field set


class PoseSolver:
    """`solve(lengths)` for one length vector (m,): the certified method's Result."""

    def __init__(self, geometry, reference, network, bound, cells=None):
        _, model = interval_model(geometry)
        grid = None if cells is None else (
            np.ascontiguousarray(cells.lower, dtype=float), np.ascontiguousarray(cells.upper, dtype=float),
            [int(v) for v in cells.shape], np.ascontiguousarray(cells.bound, dtype=float))
        self.num_cables = geometry.num_cables
        self._geometry = geometry
        self._compiled = _core.PoseSolver(
            model, network.compiled(), np.ascontiguousarray(geometry.platform_points),
            np.ascontiguousarray(np.asarray(bound, dtype=float).reshape(-1)),
            np.ascontiguousarray(search_box(geometry, None)), WIDENING_FACTOR, grid)
        self._default = self.params()
        self._params_cache: dict = {}

    def params(self, tolerance: float | None = None, accuracy: float = DEFAULT_ACCURACY, **options) -> _core.SolverParams:
        """The compiled options of a certified solve (fast_proof on unless given)."""
        merged = _options(self._geometry, accuracy, tolerance, options)
        merged.setdefault("fast_proof", True)
        merged.setdefault("enclose", _core.encloses(self.num_cables, merged["tolerance"]))  # as solve_many
        return solver_params(merged)

    def _cached_params(self, tolerance, accuracy, options: dict) -> _core.SolverParams:
        """params(...) built once per distinct set of options (a 1 kHz loop with a tolerance passes
        the same ones every call; building them costs more than the solve's Python share). The
        compiled call copies them, so one object serves every call."""
        try:
            # (types too: 1 and True are equal keys, but only one of them is a valid bool option)
            key = (tolerance, accuracy, tuple(sorted((k, type(v), v) for k, v in options.items()))) if options \
                else (tolerance, accuracy)
            params = self._params_cache.get(key)
        except TypeError:  # an unhashable option value: built each time
            return self.params(tolerance, accuracy, **options)
        if params is None:
            params = self.params(tolerance, accuracy, **options)  # raises on bad options: nothing cached
            if len(self._params_cache) >= 64:
                self._params_cache.clear()
            self._params_cache[key] = params
        return params

    def lengths(self, lengths) -> np.ndarray:
        values = np.asarray(lengths, dtype=np.float64)
        if values.shape != (self.num_cables,):
            raise ValueError(f"expected {self.num_cables} cable lengths, got shape {values.shape}")
        return values if values.flags.c_contiguous else np.ascontiguousarray(values)

    def solve(self, lengths, tolerance: float | None = None, accuracy: float = DEFAULT_ACCURACY, **options) -> Result:
        params = self._default if tolerance is None and not options and accuracy == DEFAULT_ACCURACY else \
            self._cached_params(tolerance, accuracy, options)
        try:  # a float64 vector goes straight in (the compiled call checks its length)
            return self._compiled.solve(lengths, params)  # a Result with every field, made in C++
        except TypeError:  # anything else: converted here, or refused with its shape
            return self._compiled.solve(self.lengths(lengths), params)

    def tracker(self, max_speed: float, max_angular_speed: float, tolerance: float | None = None,
                accuracy: float = DEFAULT_ACCURACY, predict: bool = True, **options) -> "Tracker":
        options.setdefault("reuse_rows", True)  # nearby poses: the last square subsystem while it stays good
        return Tracker(self, max_speed, max_angular_speed, self.params(tolerance, accuracy, **options), predict)


class Tracker:
    """Streaming certified solves: `solve(lengths, t)` for each sample, t in seconds.

    Each solve first searches a box around the previous certified (`unique`) pose, grown by what
    the speed limits allow in the elapsed time: every reference point moves at most
    max_speed·dt + max_angular_speed·dt·|b_k|. When that box does not give `unique` (the
    limits were exceeded, the first sample, time going back), it falls back to the certified
    method (network guess, widening), so the certificate is never weaker than `certified`'s:
    `unique` means exactly one pose in the box that was searched. With exact lengths and `predict`
    that box is the smallest cube around the pose predicted from the last two certified ones that
    holds the limits' box (docs/solvers.md); `at_once` counts the tracked solves it decided in one
    Krawczyk test. With a tolerance that box only gives the enclose path its start: the box it
    searches is its own U around the fitted pose, as in `certified`.
    """

    def __init__(self, solver: PoseSolver, max_speed: float, max_angular_speed: float, params: _core.SolverParams,
                 predict: bool = True):
        self._solver, self._params = solver, params
        self._compiled = _core.Tracker(solver._compiled, float(max_speed), float(max_angular_speed), bool(predict))

    def solve(self, lengths, t: float) -> Result:
        try:  # as in PoseSolver.solve
            return self._compiled.solve(lengths, t, self._params)
        except TypeError:
            return self._compiled.solve(self._solver.lengths(lengths), float(t), self._params)

    def reset(self) -> None:
        """Forget the previous pose: the next solve starts from the network's guess."""
        self._compiled.reset()

    @property
    def tracked(self) -> int:
        """Solves decided (unique) in the box around the previous pose."""
        return self._compiled.tracked

    @property
    def fallbacks(self) -> int:
        """Solves that needed the network's box (the first sample, limits exceeded, time going back)."""
        return self._compiled.fallbacks

    @property
    def at_once(self) -> int:
        """Tracked solves (exact lengths) decided by the one-box Krawczyk test, no branch and bound."""
        return self._compiled.at_once
