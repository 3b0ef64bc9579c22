"""The solvers a user calls on a bundle: `bundle.solve(lengths, method=...)` and `solve_many`.

  nn           the network alone: pose from the predicted reference points; uncertified
  nn-interval  the paper's algorithm: branch and bound over guess ± calibrated bound, widened
               step by step up to the whole workspace when that box holds no solution
  interval     branch and bound over the whole workspace, no network
  lm           Levenberg-Marquardt from the network's guess (compiled casadi code); uncertified
  certified    (default) nn-interval with a fast first step: Newton from the guess and one Krawczyk
               test on the whole calibrated box; branch and bound only where that test fails

The certified statuses mean exactly what they mean for the interval solver (docs/interval.md),
about the box that was finally searched: `unique` = exactly one pose in it fits the lengths within
the tolerance. Times are per pose: the network's batch time divided by the batch size plus the
compiled solver's own time for that pose.
"""

from __future__ import annotations

import time

import numpy as np

import cdprkit._core as _core
from ..model.reference_points import points_to_pose
from ..model.rotations import angles_xyz
from .interval import _options, interval_model, search_box, solver_params
from .lm import LMSolver
from .results import CERTIFYING_METHODS, DEFAULT_ACCURACY, Results, empty_results, max_residuals

# Every method on a bundle, in the order of the paper's Table 1 (the order `cdprkit bench` reports).
METHODS = ("interval", "nn-interval", "certified", "lm", "nn")
CERTIFYING = CERTIFYING_METHODS  # the methods whose statuses are interval certificates
WIDENING_FACTOR = 4.0
_LM_SOLVERS: dict[str, LMSolver] = {}


def lm_solver(geometry) -> LMSolver:
    solver = _LM_SOLVERS.get(geometry.sha256)
    if solver is None:
        solver = _LM_SOLVERS[geometry.sha256] = LMSolver(geometry)
    return solver


def _validate(geometry, lengths) -> tuple[np.ndarray, np.ndarray, list[str]]:
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim != 2 or lengths.shape[1] != geometry.num_cables:
        raise ValueError(f"lengths must be (N, {geometry.num_cables}) for {geometry.name}, got {lengths.shape}")
    finite = np.all(np.isfinite(lengths), axis=1)
    valid = finite & np.all(lengths >= 0, axis=1)
    reasons = ["" if ok else ("cable lengths must be finite (no NaN or infinity)" if not fin else
                              "cable lengths must be >= 0") for ok, fin in zip(valid, finite)]
    return lengths, valid, reasons


def solve_many(bundle, lengths, method: str = "certified", tolerance: float | None = None,
               accuracy: float = DEFAULT_ACCURACY, threads: int = 2, start_points=None,
               **options) -> Results:
    """Solve every row of lengths (N, m) with one method; see the module doc for the methods.

    start_points: optional (N, f, 3) reference points to start from instead of the network's guess
    (rows with NaN use the network), for example the previous pose along a log (tracking). The
    certificate does not depend on the start: a start far off only costs widening steps.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (available: {', '.join(METHODS)})")
    geometry = bundle.geometry
    lengths, valid, reasons = _validate(geometry, lengths)
    n = len(lengths)
    certifying = method in CERTIFYING
    out = empty_results(method, n, interval=certifying, iterations=method == "lm")
    out["reason"][:] = reasons
    status, position, rotation, time_s = out["status"], out["position"], out["rotation"], out["time_s"]
    index = np.flatnonzero(valid)
    rows = lengths[index]

    def result(network_time: float = 0.0) -> Results:
        out["max_residual"] = max_residuals(geometry, position, rotation, lengths)
        return Results(**out, network_time_s=network_time)

    if not len(index):  # nothing valid to solve
        return result()
    nn_time = 0.0
    if method != "interval":
        start = time.perf_counter()
        f = bundle.reference.count
        points = np.full((len(index), f, 3), np.nan)
        if start_points is not None:
            points[:] = np.asarray(start_points, dtype=float).reshape(n, f, 3)[index]
        missing = ~np.all(np.isfinite(points), axis=(1, 2))
        if missing.any():
            points[missing] = bundle.predict_points(rows[missing], threads=threads)
        if method in ("nn", "lm"):  # these need the pose; the interval methods work on the points
            guess_position, guess_rotation = points_to_pose(bundle.reference, points)
        nn_time = (time.perf_counter() - start) / len(index)

    if method == "nn":
        status[index] = "uncertified"
        position[index], rotation[index] = guess_position, guess_rotation
        time_s[index] = nn_time
    elif method == "lm":
        start_x = np.hstack([guess_position, angles_xyz(guess_rotation)])
        lm = lm_solver(geometry).solve_batch(rows, start_x, threads=threads)
        status[index] = [lm.status_name(k) for k in range(len(index))]
        position[index], rotation[index] = lm.position, lm.rotation
        out["iterations"][index] = lm.iterations
        time_s[index] = nn_time + lm.time_s
    else:
        params = _options(geometry, accuracy, tolerance, options)
        params.setdefault("fast_proof", method == "certified")
        solved = _search(bundle, method, rows, None if method == "interval" else points, params, threads)
        solved.time_s[:] += nn_time
        for name in ("status", "position", "rotation", "position_box", "boxes", "time_s", "reason"):
            out[name][index] = getattr(solved, name)
    return result(nn_time)


def _search(bundle, method, rows, points, params, threads) -> Results:
    """The interval search of each row: the whole workspace (points None), or the calibrated box
    around each guess, widened x4 step by step where it holds no pose (the network erred beyond
    its bound) until the box covers the workspace."""
    geometry = bundle.geometry
    workspace_box = search_box(geometry, None)
    if points is None:
        return _compiled(geometry, rows, np.broadcast_to(workspace_box, (len(rows),) + workspace_box.shape), params, threads)
    centre = points.reshape(len(rows), -1)
    half = bundle.bound_for(points).reshape(centre.shape)
    regions = np.stack([centre - half, centre + half], axis=-1)
    results = _compiled(geometry, rows, regions, params, threads)
    whole = np.zeros(len(rows), dtype=bool)
    factor = WIDENING_FACTOR
    while True:
        again = np.flatnonzero((results.status == "none") & ~whole)
        if not len(again):
            return results
        # Centred on the guess, clipped into the workspace box so that the two always meet.
        centre = np.clip(0.5 * (regions[again, :, 0] + regions[again, :, 1]), workspace_box[:, 0], workspace_box[:, 1])
        half = factor * np.asarray(bundle.bound, dtype=float).reshape(-1)
        wide = np.stack([np.maximum(centre - half, workspace_box[:, 0]),
                         np.minimum(centre + half, workspace_box[:, 1])], axis=-1)
        whole[again] = np.all(wide[:, :, 0] <= workspace_box[:, 0], axis=1) & np.all(wide[:, :, 1] >= workspace_box[:, 1], axis=1)
        retry = _compiled(geometry, rows[again], wide, dict(params, fast_proof=False), threads)
        retry.time_s[:] += results.time_s[again]
        retry.boxes[:] += results.boxes[again]
        results = Results.interleave([(np.arange(len(rows)), results), (again, retry)], len(rows))
        factor *= WIDENING_FACTOR


def _compiled(geometry, lengths, regions, params, threads) -> Results:
    """The compiled batch solve as Results (arrays only: no per-sample Python objects on the hot
    path); the pose is the middle of the first solution box."""
    reference, model = interval_model(geometry)
    raw = model.solve_batch_arrays(np.ascontiguousarray(lengths), np.ascontiguousarray(regions),
                                   solver_params(params), int(threads))
    out = empty_results("interval", len(lengths), interval=True)
    codes = raw["status"].astype(int)
    out["status"] = np.asarray(_core.STATUS_NAMES, dtype=object)[codes]
    out["reason"] = np.asarray(raw["reason"], dtype=object)
    out["boxes"] = raw["boxes"].astype(int)
    out["time_s"] = raw["time_s"]
    names = _core.STATUS_NAMES
    with_pose = (codes == names.index("unique")) | (codes == names.index("multiple")) | (codes == names.index("undecided"))
    has = np.flatnonzero((raw["solutions"] > 0) & with_pose)
    if len(has):
        mids = raw["box"][has].mean(axis=2)
        out["position"][has], out["rotation"][has] = points_to_pose(reference, mids.reshape(len(has), -1, 3))
        out["position_box"][has] = raw["position"][has]
    return Results(**out)
