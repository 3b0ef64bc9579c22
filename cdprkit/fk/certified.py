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
from dataclasses import dataclass

import numpy as np

from .. import _core
from ..model.reference_points import points_to_pose
from ..model.rotations import angles_xyz
from .interval import _options, interval_model, search_box
from .lm import LMSolver
from .results import DEFAULT_ACCURACY

METHODS = ("certified", "nn-interval", "interval", "lm", "nn")
CERTIFYING = ("certified", "nn-interval", "interval")
PROVEN = ("unique", "multiple", "none", "inconsistent")  # statuses that are proofs (docs/interval.md)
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
    residuals: np.ndarray | None = None      # (m,) per-cable residuals of the least-squares pose
    worst_cable: int | None = None           # the cable that fits worst (index), None without a fit

    @property
    def certified(self) -> bool:
        return self.method in CERTIFYING and self.status in PROVEN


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
    # With a length tolerance (certified): the least-squares pose's per-cable residuals (N, m),
    # metres, fitted length minus measured (NaN without a fit), the cable that fits worst (N,)
    # (-1 without a fit), the XYZ angle enclosure (N, 3, 2) in radians, and whether injectivity
    # (at most one pose per exact length vector within the tolerance) was proven too (N,).
    residuals: np.ndarray | None = None
    worst_cable: np.ndarray | None = None
    angle_box: np.ndarray | None = None
    injective: np.ndarray | None = None
    tolerance: float | None = None  # the tolerance used (metres)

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
            residuals=None if self.residuals is None or np.isnan(self.residuals[k]).all() else self.residuals[k].copy(),
            worst_cable=None if self.worst_cable is None or self.worst_cable[k] < 0 else int(self.worst_cable[k]),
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


def least_squares_residuals(bundle, lengths, threads: int = 2) -> np.ndarray:
    """Per-cable residuals (N, m) of the weighted least-squares pose of each row of lengths, from
    the network's guess (metres; NaN where the fit failed or the lengths are invalid)."""
    geometry = bundle.geometry
    lengths, valid, _ = _validate(geometry, lengths)
    out = np.full(lengths.shape, np.nan)
    index = np.flatnonzero(valid)
    if len(index):
        reference, _ = interval_model(geometry)
        centre = bundle.predict_points(lengths[index], threads=threads).reshape(len(index), -1)
        regions = np.stack([centre, centre], axis=-1)
        params = _options(geometry, DEFAULT_ACCURACY, 1e-3, {"enclose": True, "fit_only": True})
        raw = _interval_arrays(geometry, reference, lengths[index], regions, params, threads)
        out[index] = raw["residuals"]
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
               prove_none: bool = False, **options) -> BatchResult:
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
    status = np.array(["invalid_input"] * n, dtype=object)
    position = np.full((n, 3), np.nan)
    rotation = np.full((n, 3, 3), np.nan)
    time_s = np.zeros(n)
    certifying = method in CERTIFYING
    boxes = np.zeros(n, dtype=int) if certifying else None
    width = np.full(n, np.nan) if certifying else None
    position_box = np.full((n, 3, 2), np.nan) if certifying else None
    iterations = np.zeros(n, dtype=int) if method == "lm" else None
    residuals = np.full((n, geometry.num_cables), np.nan) if certifying else None
    worst = np.full(n, -1, dtype=int) if certifying else None
    angle_box = np.full((n, 3, 2), np.nan) if certifying else None
    injective = np.zeros(n, dtype=bool) if certifying else None
    index = np.flatnonzero(valid)
    rows = lengths[index]
    used = float(geometry.cable_length_tolerance if tolerance is None else tolerance)

    def result(network_time: float = 0.0) -> BatchResult:
        return BatchResult(method, status, position, rotation, boxes, iterations, time_s,
                           _residual(geometry, position, rotation, lengths), width, tuple(reasons),
                           position_box, network_time, residuals, worst, angle_box, injective, used)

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
        # A length tolerance: witness and enclosure around the guess, no branching (docs/interval.md).
        params.setdefault("enclose", method == "certified" and params["tolerance"] > 0)
        results = _interval_arrays(geometry, reference, rows, regions, params, threads)
        if prove_none and params["enclose"]:  # the whole workspace for what fits nowhere near the guess
            again = np.flatnonzero(results["status"] == "inconsistent")
            if len(again):
                whole = np.broadcast_to(workspace_box, (len(again),) + workspace_box.shape)
                retry = _interval_arrays(geometry, reference, rows[again], whole,
                                         dict(params, fast_proof=False, enclose=False), threads)
                retry["time_s"] += results["time_s"][again]
                retry["boxes"] += results["boxes"][again]
                for key in ("residuals", "worst", "angle_box"):
                    retry[key] = results[key][again]
                for key in results:
                    results[key][again] = retry[key]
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
        residuals[index], worst[index] = results["residuals"], results["worst"]
        angle_box[index], injective[index] = results["angle_box"], results["injective"]
        time_s[index] = nn_time + results["time_s"]
        for k, reason in zip(index, results["reason"]):
            reasons[k] = reason
    return result(nn_time)


def _worst_cable(geometry, position, rotation, residuals, step: float = 1e-6) -> np.ndarray:
    """The cable that fits worst at least-squares poses: the largest standardised residual
    |r_k| / sqrt(1 - h_kk) (h: the hat matrix of the length Jacobian). For one outlier cable it is
    the most likely one (r = P e_k times the error, P = I - h, and |P_jk| <= sqrt(P_jj P_kk)); the
    plain residual is not, since the fit moves towards an outlier. Jacobian by central differences
    in position and small rotations."""
    k, m = residuals.shape
    J = np.empty((k, m, 6))
    for j in range(6):
        d = np.zeros(3)
        d[j % 3] = step
        if j < 3:
            plus, minus = (position + d, rotation), (position - d, rotation)
        else:
            turn = _rotation_vector(d)
            plus, minus = (position, turn @ rotation), (position, turn.T @ rotation)
        J[:, :, j] = (geometry.inverse_kinematics(*plus) - geometry.inverse_kinematics(*minus)) / (2 * step)
    gram = np.einsum("kmi,kmj->kij", J, J)
    ok = np.linalg.cond(gram) < 1e12
    h = np.ones((k, m))
    if ok.any():
        h[ok] = np.einsum("kmi,kij,kmj->km", J[ok], np.linalg.inv(gram[ok]), J[ok])
    standard = np.abs(residuals) / np.sqrt(np.maximum(1.0 - h, 1e-18))
    return np.argmax(np.where(ok[:, None], standard, np.abs(residuals)), axis=1)


def _rotation_vector(v) -> np.ndarray:
    """Rotation by the (small) rotation vector v (Rodrigues)."""
    angle = float(np.linalg.norm(v))
    if angle == 0.0:
        return np.eye(3)
    x, y, z = np.asarray(v) / angle
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _interval_arrays(geometry, reference, lengths, regions, params, threads) -> dict:
    """Compiled batch solve, flattened to arrays (no per-sample Python objects on the hot path)."""
    _, model = interval_model(geometry)
    raw = model.solve_batch_arrays(np.ascontiguousarray(lengths), np.ascontiguousarray(regions), params, int(threads))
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
        "injective": raw["injective"] > 0,
        "angle_box": np.ascontiguousarray(raw["pose_box"][:, 3:]),
        "residuals": np.full((k, geometry.num_cables), np.nan),
        "worst": np.full(k, -1, dtype=int),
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
    # The enclose path's least-squares pose: the reported pose (the witness, for unique; unproven
    # otherwise) and its residuals.
    fitted = np.flatnonzero(np.all(np.isfinite(raw["fit"]), axis=1))
    if len(fitted):
        pos, rot = points_to_pose(reference, raw["fit"][fitted].reshape(len(fitted), -1, 3))
        res = geometry.inverse_kinematics(pos, rot) - lengths[fitted]
        out["residuals"][fitted] = res
        out["worst"][fitted] = _worst_cable(geometry, pos, rot, res)
        shown = fitted[codes[fitted] != names.index("invalid_input")]
        sel = np.isin(fitted, shown)
        out["position"][shown], out["rotation"][shown] = pos[sel], rot[sel]
    return out
