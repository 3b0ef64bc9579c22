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
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..model.reference_points import points_to_pose
from ..model.rotations import angles_xyz
from .interval import _options, interval_model, search_box, solver_params
from .lm import LMSolver
from .results import CERTIFYING_STATUSES, DEFAULT_ACCURACY

METHODS = ("certified", "nn-interval", "interval", "lm", "nn")
CERTIFYING = ("certified", "nn-interval", "interval")
WIDENING_FACTOR = 4.0
_LM_SOLVERS: dict[str, LMSolver] = {}


@dataclass(frozen=True)
class PoseResult:
    """One solved sample. `position`/`rotation` are None when there is no pose to report."""

    method: str
    status: str
    position: np.ndarray | None
    rotation: np.ndarray | None
    boxes: int | None             # interval methods: boxes processed
    iterations: int | None        # lm: iterations
    time_s: float
    max_residual: float           # largest |l_i(pose) - l_i| over the cables, metres (nan: no pose)
    enclosure_width: float | None  # widest side of the certified position enclosure, metres
    reason: str = ""
    position_box: np.ndarray | None = None  # (3, 2) enclosure of the position (interval methods)

    @property
    def certified(self) -> bool:
        return self.method in CERTIFYING and self.status in CERTIFYING_STATUSES


@dataclass(frozen=True)
class BatchResult:
    """Results of `solve_many`, arrays in input order (NaN where a sample has no pose)."""

    method: str
    status: np.ndarray            # (N,) str
    position: np.ndarray          # (N, 3)
    rotation: np.ndarray          # (N, 3, 3)
    boxes: np.ndarray | None      # (N,) int, interval methods
    iterations: np.ndarray | None  # (N,) int, lm
    time_s: np.ndarray            # (N,)
    max_residual: np.ndarray      # (N,)
    enclosure_width: np.ndarray | None  # (N,), interval methods
    reason: tuple[str, ...]
    position_box: np.ndarray | None = None  # (N, 3, 2) certified enclosure of the position, interval methods
    network_time_s: float = 0.0   # the network's share of each time_s (its batch time / batch size)

    def __len__(self) -> int:
        return len(self.status)

    def __getitem__(self, k: int) -> PoseResult:
        has_pose = bool(np.all(np.isfinite(self.position[k])))
        pick = lambda a, cast: None if a is None else cast(a[k])  # noqa: E731
        return PoseResult(
            method=self.method,
            status=str(self.status[k]),
            position=self.position[k].copy() if has_pose else None,
            rotation=self.rotation[k].copy() if has_pose else None,
            boxes=pick(self.boxes, int),
            iterations=pick(self.iterations, int),
            time_s=float(self.time_s[k]),
            max_residual=float(self.max_residual[k]),
            enclosure_width=pick(self.enclosure_width, float),
            reason=self.reason[k],
            position_box=None if self.position_box is None or not has_pose else self.position_box[k].copy(),
        )

    def counts(self) -> dict[str, int]:
        names, counts = np.unique(self.status, return_counts=True)
        return {str(n): int(c) for n, c in zip(names, counts)}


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


def _residual(geometry, position, rotation, lengths) -> np.ndarray:
    out = np.full(len(lengths), np.nan)
    ok = np.all(np.isfinite(position), axis=1)
    if ok.any():
        out[ok] = np.max(np.abs(geometry.inverse_kinematics(position[ok], rotation[ok]) - lengths[ok]), axis=1)
    return out


def solve_many(bundle, lengths, method: str = "certified", tolerance: float | None = None,
               accuracy: float = DEFAULT_ACCURACY, threads: int = 2, start_points=None,
               **options) -> BatchResult:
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
    status = np.array(["invalid_input"] * n, dtype=object)
    position = np.full((n, 3), np.nan)
    rotation = np.full((n, 3, 3), np.nan)
    time_s = np.zeros(n)
    certifying = method in CERTIFYING
    boxes = np.zeros(n, dtype=int) if certifying else None
    width = np.full(n, np.nan) if certifying else None
    position_box = np.full((n, 3, 2), np.nan) if certifying else None
    iterations = np.zeros(n, dtype=int) if method == "lm" else None
    index = np.flatnonzero(valid)
    rows = lengths[index]

    def result(network_time: float = 0.0) -> BatchResult:
        return BatchResult(method, status, position, rotation, boxes, iterations, time_s,
                           _residual(geometry, position, rotation, lengths), width, tuple(reasons),
                           position_box, network_time)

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
        out = lm_solver(geometry).solve_batch(rows, start_x, threads=threads)
        status[index] = [out.status_name(k) for k in range(len(index))]
        position[index], rotation[index] = out.position, out.rotation
        iterations[index] = out.iterations
        time_s[index] = nn_time + out.time_s
    else:
        reference, _ = interval_model(geometry)
        workspace_box = search_box(geometry, None)
        if method == "interval":
            regions = np.broadcast_to(workspace_box, (len(index),) + workspace_box.shape)
        else:
            centre = points.reshape(len(index), -1)
            half = np.broadcast_to(np.asarray(bundle.bound, dtype=float).reshape(-1), centre.shape)
            regions = np.stack([centre - half, centre + half], axis=-1)
        params = _options(geometry, accuracy, tolerance, options)
        params.setdefault("fast_proof", method == "certified")
        results = _interval_arrays(geometry, reference, rows, regions, params, threads)
        # Widen where the box around the guess holds no pose: the network erred beyond its bound.
        factor = WIDENING_FACTOR
        while method != "interval":
            again = np.flatnonzero((results["status"] == "none") & ~results["whole"])
            if not len(again):
                break
            # Centred on the guess, clipped into the workspace box so that the two always meet.
            centre = np.clip(0.5 * (regions[again, :, 0] + regions[again, :, 1]), workspace_box[:, 0], workspace_box[:, 1])
            half = factor * np.asarray(bundle.bound, dtype=float).reshape(-1)
            wide = np.stack([np.maximum(centre - half, workspace_box[:, 0]),
                             np.minimum(centre + half, workspace_box[:, 1])], axis=-1)
            whole = np.all(wide[:, :, 0] <= workspace_box[:, 0], axis=1) & np.all(wide[:, :, 1] >= workspace_box[:, 1], axis=1)
            retry = _interval_arrays(geometry, reference, rows[again], wide, dict(params, fast_proof=False), threads)
            retry["whole"] |= whole
            retry["time_s"] += results["time_s"][again]
            retry["boxes"] += results["boxes"][again]
            for key in results:
                results[key][again] = retry[key]
            factor *= WIDENING_FACTOR
        status[index] = results["status"]
        position[index], rotation[index] = results["position"], results["rotation"]
        boxes[index], width[index] = results["boxes"], results["width"]
        position_box[index] = results["position_box"]
        time_s[index] = nn_time + results["time_s"]
        for k, reason in zip(index, results["reason"]):
            reasons[k] = reason
    return result(nn_time)


def _interval_arrays(geometry, reference, lengths, regions, params, threads) -> dict:
    """Compiled batch solve, flattened to arrays (no per-sample Python objects on the hot path)."""
    _, model = interval_model(geometry)
    raw = model.solve_batch_arrays(np.ascontiguousarray(lengths), np.ascontiguousarray(regions),
                                   solver_params(params), int(threads))
    k = len(lengths)
    codes = raw["status"].astype(int)
    status = np.asarray(_core.STATUS_NAMES, dtype=object)[codes]
    out = {
        "status": status,
        "reason": np.asarray(raw["reason"], dtype=object),
        "boxes": raw["boxes"].astype(int),
        "time_s": raw["time_s"],
        "whole": np.zeros(k, dtype=bool),
        "position": np.full((k, 3), np.nan),
        "rotation": np.full((k, 3, 3), np.nan),
        "width": np.full(k, np.nan),
        "position_box": np.full((k, 3, 2), np.nan),
    }
    names = _core.STATUS_NAMES
    with_pose = (codes == names.index("unique")) | (codes == names.index("multiple")) | (codes == names.index("undecided"))
    has = np.flatnonzero((raw["solutions"] > 0) & with_pose)
    if len(has):
        mids = raw["box"][has].mean(axis=2)
        pos, rot = points_to_pose(reference, mids.reshape(len(has), -1, 3))
        out["position"][has], out["rotation"][has] = pos, rot
        boxes = raw["position"][has]
        out["position_box"][has] = boxes
        out["width"][has] = np.max(boxes[:, :, 1] - boxes[:, :, 0], axis=1)
    return out
