"""The solvers a user calls on a bundle: `bundle.solve(lengths, method=...)` and `solve_many`.

  nn           the network alone: pose from the predicted reference points; uncertified
  nn-interval  the paper's algorithm: branch and bound over guess ± calibrated bound, widened
               step by step up to the whole workspace when that box holds no solution
  interval     branch and bound over the whole workspace, no network
  lm           Levenberg-Marquardt from the network's guess (compiled casadi code); uncertified
  certified    (default) nn-interval with a fast first step: Newton from the guess and one Krawczyk
               test on the whole calibrated box; branch and bound only where that test fails.
               With a length tolerance > 0 (noisy lengths): the enclose path instead, a witness
               pose and an enclosure of every pose within the tolerance in a pose box around the
               guess grown with the tolerance; unique, or inconsistent (proven: none fits there)

The certified statuses mean exactly what they mean for the interval solver (docs/interval.md),
about the box that was finally searched: `unique` = exactly one pose in it fits the lengths within
the tolerance (enclose path: some pose fits, and all that fit are in the one enclosure). Times are per pose: the network's batch time divided by the batch size plus the
compiled solver's own time for that pose.
"""

from __future__ import annotations

import time

import numpy as np

import cdprkit._core as _core
from ..model.rotations import angles_xyz
from .interval import _options, fitted_poses, interval_model, search_box, solver_params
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


def least_squares_residuals(bundle, lengths, threads: int = 2) -> np.ndarray:
    """Per-cable residuals (N, m) of the weighted least-squares pose of each row of lengths, from
    the network's guess (metres; NaN where the fit failed or the lengths are invalid)."""
    geometry = bundle.geometry
    lengths, valid, _ = _validate(geometry, lengths)
    out = np.full(lengths.shape, np.nan)
    index = np.flatnonzero(valid)
    if len(index):
        centre = bundle.predict_points(lengths[index], threads=threads).reshape(len(index), -1)
        params = _options(geometry, DEFAULT_ACCURACY, 1e-3, {"enclose": True, "fit_only": True})
        out[index] = _compiled(geometry, lengths[index], np.stack([centre, centre], axis=-1), params, threads).residuals
    return out


def estimate_tolerance(bundle, lengths, factor: float = 4.0, threads: int = 2) -> float:
    """A length tolerance for noisy lengths, from the lengths themselves: `factor` times the noise
    level that the least-squares residuals show. With m cables and 6 degrees of freedom the sum of
    squared residuals of one sample is sigma^2 times a chi-square with m - 6 degrees of freedom; the
    median over the samples (robust to outliers such as a slipped cable) gives sigma. Not a proof of
    anything: the statuses are proven about whatever tolerance is used."""
    residuals = least_squares_residuals(bundle, lengths, threads)
    ok = np.all(np.isfinite(residuals), axis=1)
    dof = bundle.geometry.num_cables - 6
    if not ok.any() or dof < 1:
        raise ValueError("cannot estimate a tolerance: no least-squares fit (or no more cables than 6)")
    chi2_median = dof * (1.0 - 2.0 / (9.0 * dof)) ** 3  # Wilson-Hilferty
    sigma = float(np.sqrt(np.median(np.sum(residuals[ok] ** 2, axis=1)) / chi2_median))
    return factor * sigma


def solve_many(bundle, lengths, method: str = "certified", tolerance: float | str | None = None,
               accuracy: float = DEFAULT_ACCURACY, threads: int = 2, start_points=None,
               prove_none: bool = False, **options) -> Results:
    """Solve every row of lengths (N, m) with one method; see the module doc for the methods.

    start_points: optional (N, f, 3) reference points to start from instead of the network's guess
    (rows with NaN use the network), for example the previous pose along a log (tracking). The
    certificate does not depend on the start: a start far off only costs widening steps.
    tolerance: metres, None (the geometry's) or "auto" (`estimate_tolerance` on these lengths).
    With a positive tolerance `certified` proves statuses about the poses within it around the
    guess (unique, or inconsistent: none fits there); prove_none=True then searches the whole
    workspace for the inconsistent ones (none, or what it finds there).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (available: {', '.join(METHODS)})")
    geometry = bundle.geometry
    if isinstance(tolerance, str):
        if tolerance != "auto":
            raise ValueError(f"tolerance must be a number of metres or 'auto', got {tolerance!r}")
        tolerance = estimate_tolerance(bundle, lengths, threads=threads)
    lengths, valid, reasons = _validate(geometry, lengths)
    n = len(lengths)
    certifying = method in CERTIFYING
    out = empty_results(method, n, interval=certifying, iterations=method == "lm", m=geometry.num_cables)
    out["tolerance"] = float(geometry.cable_length_tolerance if tolerance is None else tolerance)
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
            guess_position, guess_rotation = fitted_poses(bundle.reference, points)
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
        # A length tolerance: witness and enclosure around the guess, no branching (docs/interval.md).
        # (It fits six pose coordinates: robots with fewer cables keep the branch and bound.)
        params.setdefault("enclose", method == "certified" and _core.encloses(geometry.num_cables, params["tolerance"]))
        solved = _search(bundle, method, rows, None if method == "interval" else points, params, threads)
        if prove_none and params["enclose"]:  # the whole workspace for what fits nowhere near the guess
            again = np.flatnonzero(solved.status == "inconsistent")
            if len(again):
                retry = _search(bundle, "interval", rows[again], None, dict(params, fast_proof=False, enclose=False), threads)
                for name in ("residuals", "worst_cable", "angle_box"):  # the fit's figures stay
                    getattr(retry, name)[:] = getattr(solved, name)[again]
                solved = _retried(solved, again, retry)
        solved.time_s[:] += nn_time
        for name in ("status", "position", "rotation", "position_box", "boxes", "time_s", "reason",
                     "residuals", "worst_cable", "angle_box", "injective"):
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
        results = _retried(results, again, retry)
        factor *= WIDENING_FACTOR


def _retried(results: Results, again: np.ndarray, retry: Results) -> Results:
    """`results` with the rows `again` replaced by their retry, which also pays the first try's
    time and boxes (a sample's figures count every search it took)."""
    retry.time_s[:] += results.time_s[again]
    retry.boxes[:] += results.boxes[again]
    return Results.interleave([(np.arange(len(results)), results), (again, retry)], len(results))


def _compiled(geometry, lengths, regions, params, threads) -> Results:
    """The compiled batch solve as Results (arrays only: no per-sample Python objects on the hot
    path); the pose is the rigid fit of the middle of the first solution box. Each time_s also
    counts its share of the poses' fits and residuals, as lm's counts the fit of its start pose
    (and the one-pose path its own): a time is the time to a pose."""
    reference, model = interval_model(geometry)
    raw = model.solve_batch_arrays(np.ascontiguousarray(lengths), np.ascontiguousarray(regions),
                                   solver_params(params), int(threads))
    start = time.perf_counter()
    out = empty_results("interval", len(lengths), interval=True, m=geometry.num_cables)
    codes = raw["status"].astype(int)
    out["status"] = np.asarray(_core.STATUS_NAMES, dtype=object)[codes]
    out["reason"] = np.asarray(raw["reason"], dtype=object)
    out["boxes"] = raw["boxes"].astype(int)
    out["time_s"] = raw["time_s"]
    # The rows with a pose: where the compiled call fitted one to the first solution box's middle
    # (a solution box and a status that reports a pose; cpp/include/cdprkit/pose_solver.hpp).
    has = np.flatnonzero(np.isfinite(raw["pose_position"][:, 0]))
    if len(has):
        out["position"][has], out["rotation"][has] = raw["pose_position"][has], raw["pose_rotation"][has]
        out["position_box"][has] = raw["position"][has]
    out["injective"] = raw["injective"] > 0
    out["angle_box"] = np.ascontiguousarray(raw["pose_box"][:, 3:])
    # The enclose path's pose (the witness for unique, else the least-squares pose, unproven) and
    # its residuals.
    fitted = np.flatnonzero(np.all(np.isfinite(raw["fit"]), axis=1))
    if len(fitted):
        pos, rot = fitted_poses(reference, raw["fit"][fitted])
        res = geometry.inverse_kinematics(pos, rot) - lengths[fitted]
        out["residuals"][fitted] = res
        out["worst_cable"][fitted] = _worst_cable(geometry, pos, rot, res)
        out["position"][fitted], out["rotation"][fitted] = pos, rot
    if len(lengths):
        out["time_s"] = out["time_s"] + (raw["post_s"] + time.perf_counter() - start) / len(lengths)
    return Results(**out)


def _worst_cable(geometry, position, rotation, residuals) -> np.ndarray:
    """The cable that fits worst at each least-squares pose: the largest standardised residual
    (compiled, `worst_cable` in cpp/include/cdprkit/solver.hpp; the one-pose path uses the same)."""
    return _core.worst_cable(np.ascontiguousarray(geometry.anchors), np.ascontiguousarray(geometry.platform_points),
                             np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(rotation, dtype=float),
                             np.ascontiguousarray(residuals, dtype=float))
