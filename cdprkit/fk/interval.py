"""The interval solver (paper, section 3.2): branch and bound in the compiled core over the 3f
world coordinates of the reference points. See docs/interval.md for what each status certifies."""

from __future__ import annotations

import threading

import numpy as np

import cdprkit._core as _core
from ..model.geometry import Geometry, Workspace
from ..model.reference_points import ReferencePoints, choose_reference_points
from .results import DEFAULT_ACCURACY, Result, Results, Solution, empty_results, max_residuals

_MODELS: dict[str, tuple[ReferencePoints, object]] = {}
_WORKSPACE_BOXES: dict[tuple[str, int], np.ndarray] = {}
_LOCK = threading.Lock()
WORKSPACE_SPLIT = 4  # angle subdivisions per axis when enclosing the workspace (search_box)


def interval_model(geometry: Geometry) -> tuple[ReferencePoints, "_core.IntervalModel"]:
    """Reference points and the compiled distance-equation model of a geometry (cached by content)."""
    key = geometry.sha256
    with _LOCK:
        cached = _MODELS.get(key)
    if cached is None:
        reference = choose_reference_points(geometry)
        model = _core.IntervalModel(
            np.ascontiguousarray(geometry.anchors),
            np.ascontiguousarray(geometry.platform_points),
            np.ascontiguousarray(reference.conversion),
            np.ascontiguousarray(reference.points),
            reference.handedness,
        )
        cached = (reference, model)
        with _LOCK:
            _MODELS[key] = cached
    return cached


def search_box(geometry: Geometry, region=None, split: int = WORKSPACE_SPLIT) -> np.ndarray:
    """The (3f, 2) box of reference points that the interval solver searches.

    region: None (the geometry's workspace), a pose `Workspace` (enclosed by interval arithmetic:
    every pose of the region has its reference points in the box), or a (3f, 2) array of bounds in
    reference-point coordinates (rows x, y, z of P_1, then of P_2, ...), returned as is.
    """
    reference, model = interval_model(geometry)
    if region is None:  # the workspace's box, enclosed once per geometry (64 rotation sub-boxes)
        key = (geometry.sha256, split)
        with _LOCK:
            box = _WORKSPACE_BOXES.get(key)
        if box is None:
            w = geometry.workspace
            box = model.pose_region_box(w.position_min, w.position_max, w.rotation_min, w.rotation_max, split)
            box.setflags(write=False)
            with _LOCK:
                _WORKSPACE_BOXES[key] = box
        return box
    if isinstance(region, Workspace):
        return model.pose_region_box(
            region.position_min, region.position_max, region.rotation_min, region.rotation_max, split
        )
    box = np.array(region, dtype=float)
    n = 3 * reference.count
    if box.shape != (n, 2):
        raise ValueError(f"region must be a Workspace or a ({n}, 2) array of reference-point bounds, got {box.shape}")
    if not np.all(np.isfinite(box)) or np.any(box[:, 0] > box[:, 1]):
        raise ValueError("region bounds must be finite with lower <= upper")
    return box


def _check_lengths(geometry: Geometry, lengths) -> tuple[np.ndarray | None, str]:
    try:
        values = np.asarray(lengths, dtype=float)
    except (TypeError, ValueError):
        return None, "cable lengths must be numbers"
    if values.shape != (geometry.num_cables,):
        return None, f"expected {geometry.num_cables} cable lengths, got shape {values.shape}"
    if not np.all(np.isfinite(values)):
        return None, "cable lengths must be finite (no NaN or infinity)"
    if np.any(values < 0):
        return None, "cable lengths must be >= 0"
    return np.ascontiguousarray(values), ""


def fitted_poses(reference: ReferencePoints, points) -> tuple[np.ndarray, np.ndarray]:
    """points_to_pose of each row of reference points (N, f, 3), compiled: Horn's quaternion fit,
    the one-pose path's (the same least-squares pose, within 1e-9 m on noisy points, and several
    times faster than numpy's batched SVD). Positions (N, 3), rotations (N, 3, 3)."""
    points = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, reference.count, 3))
    return _core.rigid_fit(np.ascontiguousarray(reference.points, dtype=float), points)


def solver_params(options) -> "_core.SolverParams":
    """The compiled solver's options from a mapping of option names (`_core.SolverParams.FIELDS`)."""
    params = _core.SolverParams()
    for name, value in options.items():
        if name not in _core.SolverParams.FIELDS:
            valid = ", ".join(_core.SolverParams.FIELDS)
            raise ValueError(f"unknown solver option {name!r} (valid options: {valid})")
        try:
            setattr(params, name, value)
        except TypeError:
            kind = type(getattr(params, name)).__name__
            raise ValueError(f"solver option {name!r} must be a {kind}, got {value!r}") from None
    return params


def _options(geometry: Geometry, accuracy: float, tolerance, options: dict) -> dict:
    merged = dict(options)
    merged["accuracy"] = float(accuracy)
    merged["tolerance"] = float(geometry.cable_length_tolerance if tolerance is None else tolerance)
    if not merged["accuracy"] > 0 or not np.isfinite(merged["accuracy"]):
        raise ValueError(f"accuracy must be a positive number of metres, got {accuracy!r}")
    if not (np.isfinite(merged["tolerance"]) and merged["tolerance"] >= 0):
        raise ValueError(f"tolerance must be a finite number >= 0, got {tolerance!r}")
    return merged


def _solutions(raw: dict, reference: ReferencePoints) -> tuple[Solution, ...]:
    solutions = []
    for item in raw["solutions"]:
        box = np.asarray(item["box"])
        position, rotation = (a[0] for a in fitted_poses(reference, box.mean(axis=1)))
        solutions.append(Solution("proven" if item["proven"] else "undecided", position, rotation, box,
                                  np.asarray(item["position"]), np.asarray(item["domain"])))
    return tuple(solutions)


def _results(geometry: Geometry, lengths: np.ndarray, raws: list, problems: list[str], regions) -> Results:
    """Results of the compiled solver's per-sample dicts (rows with a problem are invalid_input)."""
    reference, _ = interval_model(geometry)
    out = empty_results("interval", len(lengths), interval=True)
    solutions, proofs = [], np.zeros(len(lengths), dtype=int)
    for k, (raw, problem) in enumerate(zip(raws, problems)):
        if problem:
            out["reason"][k] = problem
            solutions.append(())
            continue
        found = _solutions(raw, reference)
        solutions.append(found)
        out["status"][k], out["reason"][k] = raw["status"], raw["reason"]
        out["boxes"][k], out["time_s"][k], proofs[k] = int(raw["boxes"]), float(raw["time_s"]), int(raw["proofs"])
        if found:
            out["position"][k], out["rotation"][k], out["position_box"][k] = found[0].position, found[0].rotation, found[0].position_box
    out["max_residual"] = max_residuals(geometry, out["position"], out["rotation"], lengths)
    return Results(**out, solutions=tuple(solutions), proofs=proofs, regions=regions)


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
    values, problem = _check_lengths(geometry, lengths)
    if values is None:
        _options(geometry, accuracy, tolerance, options)  # bad options are refused whatever the lengths
        return Result(status="invalid_input", reason=problem, region=search_box(geometry, region))
    # One row of the batch (one thread runs it in the calling thread): one code path for both.
    return solve_batch(geometry, values[None], method, region, accuracy, tolerance, threads=1, **options)[0]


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
    """`solve` for many length vectors (N, m), in the compiled core with the GIL released.

    region: as for `solve` (shared by all rows), or an (N, 3f, 2) array with one reference-point
    box per row (the network path: a box around each guess). Results are in input order; rows
    with invalid lengths give invalid_input results without stopping the others.
    """
    _check_method(method)
    reference, model = interval_model(geometry)
    values = np.asarray(lengths, dtype=float)
    if values.ndim != 2 or values.shape[1] != geometry.num_cables:
        raise ValueError(f"lengths must be (N, {geometry.num_cables}), got {values.shape}")
    n = 3 * reference.count
    array = None if region is None or isinstance(region, Workspace) else np.asarray(region, dtype=float)
    if array is not None and array.ndim == 3:
        if array.shape != (len(values), n, 2):
            raise ValueError(f"per-sample regions must be ({len(values)}, {n}, 2), got {array.shape}")
        boxes = np.ascontiguousarray(array)
    else:
        boxes = np.ascontiguousarray(search_box(geometry, region))
    problems = [_check_lengths(geometry, row)[1] for row in values]
    safe = np.ascontiguousarray(np.where(np.isfinite(values) & (values >= 0), values, 0.0))
    raws = model.solve_batch(safe, boxes, solver_params(_options(geometry, accuracy, tolerance, options)), int(threads))
    regions = boxes if boxes.ndim == 3 else np.broadcast_to(boxes, (len(values),) + boxes.shape)
    return _results(geometry, values, raws, problems, regions)
