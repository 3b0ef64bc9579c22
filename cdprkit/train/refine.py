"""The second training pass: where the first fit is poor, spend what is left of the budget where the error is.

The refine stage evaluates the first network on fresh held-out poses (seeded, drawn in the test box,
never the calibration test split), overall and per workspace cell (a grid over the true positions).
The fit is *poor* when its held-out maximum exceeds `refine.target` times the platform radius: the
certified path's one-shot proof (Newton, then one Krawczyk test on the whole box) succeeds when the
box half-width is about 1-3 % of the platform radius or less, and falls back to branch and bound
beyond that (measured on CaRoCa, IPAnema 1, IPAnema 3 and FAST, docs/pipeline.md), so the radius
is the scale that decides whether a fit is good enough to be fast.

When the fit is poor and the cost model (`sizing.py`, the same as for the first pass) says the
remaining budget affords it, it retrains once with the first affordable of, in this order:

- `samples`: the errors are concentrated (the worst cell's maximum is `concentration` times the
  median cell's or more): more training poses in those cells of the training box (the boundary
  cells reach into the grown training box), as many as the budget affords, at most doubling them;
- `degree`: one polynomial degree more, within the monomial, memory and samples-per-monomial rules;
- `epochs`: the MLP was still improving when its epochs ran out: a longer MLP phase.

Where the errors are not concentrated, `degree` comes first. The retrained network is kept only if
its held-out maximum is lower. The choice is a pure function of the stage's inputs (no timing), so
the stage's key (its own section, the sizing budget, the geometry's numbers and the upstream keys)
decides it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.conditioning import platform_radius
from ..model.geometry import Geometry, Workspace
from ..model.reference_points import ReferencePoints, pose_to_points
from ..model.rotations import rotation_xyz
from ..model.sampling import sample_poses
from . import sizing
from . import stages as st

MIN_EXTRA = 0.1           # extra samples below this fraction of the first pass's are not worth a refit


@dataclass(frozen=True)
class Plan:
    choice: str                    # none, samples, degree, epochs
    reason: str
    train: dict | None = None      # the train section of the retrain
    extra: int = 0                 # extra samples (choice samples)
    cells: tuple = ()              # flat indices of the cells they go into
    estimated_s: float = 0.0


def platform_scale(geometry: Geometry) -> float:
    """The platform radius (as the conditioning's: largest distance of a platform point from their
    centroid); a point-like platform falls back to the workspace's largest position span."""
    radius = platform_radius(geometry)
    if radius > 0:
        return radius
    return float(np.max(geometry.workspace.position_max - geometry.workspace.position_min))


def held_out(geometry: Geometry, sample_params: dict, poses: int, seed: int) -> dict[str, np.ndarray]:
    """Fresh seeded poses in the test box (the workspace) and their lengths."""
    test_box = st.regions(geometry, sample_params)[1]
    positions, angles = sample_poses(test_box, poses, seed)
    return {"positions": positions, "angles": angles, "lengths": geometry.inverse_kinematics_xyz(positions, angles)}


def _cell_index(positions: np.ndarray, box: Workspace, per_axis: int) -> np.ndarray:
    span = np.where(box.position_max > box.position_min, box.position_max - box.position_min, 1.0)
    ijk = np.clip(np.floor((positions - box.position_min) / span * per_axis).astype(int), 0, per_axis - 1)
    return np.ravel_multi_index(ijk.T, (per_axis,) * 3)


def errors(network, reference: ReferencePoints, poses: dict, box: Workspace, per_axis: int) -> dict:
    """Held-out maximum and mean error (metres) and the maximum per position cell (NaN: empty cell)."""
    truth = pose_to_points(reference, poses["positions"], rotation_xyz(poses["angles"]))
    worst = np.abs(network(poses["lengths"]) - truth).reshape(len(truth), -1).max(axis=1)
    cell = _cell_index(poses["positions"], box, per_axis)
    counts = np.bincount(cell, minlength=per_axis**3)
    maxima = np.full(per_axis**3, -np.inf)
    np.maximum.at(maxima, cell, worst)
    return {"max": float(worst.max()), "mean": float(worst.mean()),
            "cell_max": [float(v) if c else None for v, c in zip(maxima, counts)], "cell_poses": counts.tolist()}


def _cost(n: int, degree: int, epochs: int, m: int, train: dict, outputs: int) -> float:
    """Estimated seconds of one training run (polynomial fit + `epochs` MLP epochs), sizing's cost model."""
    poly = sizing.polynomial_seconds(n, sizing.monomials(m, degree), train["skip_reweightings"]) if degree else 0.0
    return poly + epochs * sizing.mlp_epoch_seconds(n, m, train, outputs)


def plan(first: dict, history: dict, n: int, m: int, outputs: int, train: dict, refine: dict, budget: dict,
         scale: float) -> Plan:
    """What the second pass does, and why (see the module doc)."""
    target = refine["target"] * scale
    seen = f"held-out maximum {first['max'] * 1e3:.3g} mm"
    if first["max"] <= target:
        return Plan("none", f"no second pass: {seen} <= {target * 1e3:.3g} mm ({refine['target']:g} x the platform radius {scale:.3g} m)")
    degree = train["skip_degree"]
    epochs_run = max(int(history.get("epochs_run", 0)), 1)
    left = budget["training_seconds"] - _cost(n, degree, epochs_run, m, train, outputs)
    poor = f"{seen} > {target * 1e3:.3g} mm ({refine['target']:g} x the platform radius {scale:.3g} m)"
    if left <= 0:
        return Plan("none", f"first fit poor ({poor}) but no budget left (first pass estimated at "
                            f"{budget['training_seconds'] - left:.0f} s of {budget['training_seconds']:g} s)")
    cells = np.array([np.nan if v is None else v for v in first["cell_max"]], dtype=float)
    median = float(np.nanmedian(cells))
    worst_ratio = float(np.nanmax(cells)) / max(median, 1e-300)
    concentrated = worst_ratio >= refine["concentration"]
    retrain = dict(train, epochs=epochs_run)  # as many MLP epochs as the first pass ran: the cost stays bounded
    options = []

    def samples() -> Plan | None:
        if not concentrated:
            options.append(f"samples: the errors are spread (worst cell {worst_ratio:.1f} x the median cell)")
            return None
        per_sample = _cost(1, degree, epochs_run, m, train, outputs)
        extra = int(min(n, left / per_sample - n))
        if extra < MIN_EXTRA * n:
            options.append(f"samples: {MIN_EXTRA:.0%} more poses do not fit the {left:.0f} s left")
            return None
        hot = tuple(int(k) for k in np.flatnonzero(cells >= refine["concentration"] * median))
        return Plan("samples", f"second pass: {poor}, concentrated (worst cell {worst_ratio:.1f} x the median cell): "
                               f"{extra} more training poses in the {len(hot)} worst of {len(cells)} cells",
                    retrain, extra, hot, _cost(n + extra, degree, epochs_run, m, train, outputs))

    def higher_degree() -> Plan | None:
        d = degree + 1
        count = sizing.monomials(m, d)
        cost = _cost(n, d, epochs_run, m, train, outputs)
        if d > sizing.MAX_DEGREE:
            options.append(f"degree {d}: above the highest degree, {sizing.MAX_DEGREE}")
        elif count > sizing.MAX_MONOMIALS or sizing.polynomial_bytes(count) > budget["memory_gb"] * 1e9:
            options.append(f"degree {d}: {count} monomials exceed the size or memory caps")
        elif n < sizing.SAMPLES_PER_MONOMIAL * count:
            options.append(f"degree {d}: {n} poses are fewer than {sizing.SAMPLES_PER_MONOMIAL} per monomial ({count})")
        elif cost > left:
            options.append(f"degree {d}: ~{cost:.0f} s, more than the {left:.0f} s left")
        else:
            return Plan("degree", f"second pass: {poor}, spread over the workspace (worst cell {worst_ratio:.1f} x the "
                                  f"median cell): polynomial degree {degree} -> {d} ({count} monomials)",
                        dict(retrain, skip_degree=d), estimated_s=cost)
        return None

    def longer_mlp() -> Plan | None:
        if history.get("stopped_early") or int(history.get("best_epoch", 0)) < epochs_run:
            options.append("epochs: the MLP had stopped improving")
            return None
        per_epoch = sizing.mlp_epoch_seconds(n, m, train, outputs)
        epochs = int(min(4 * epochs_run, (left - _cost(n, degree, 0, m, train, outputs)) // max(per_epoch, 1e-9)))
        if epochs <= epochs_run:
            options.append(f"epochs: more than {epochs_run} epochs do not fit the {left:.0f} s left")
            return None
        return Plan("epochs", f"second pass: {poor}; the MLP was still improving at its last epoch: "
                              f"{epochs_run} -> {epochs} epochs", dict(train, epochs=epochs),
                    estimated_s=_cost(n, degree, epochs, m, train, outputs))

    for option in ((samples, higher_degree, longer_mlp) if concentrated else (higher_degree, longer_mlp, samples)):
        chosen = option()
        if chosen is not None:
            return chosen
    return Plan("none", f"first fit poor ({poor}) but no second pass fits: " + "; ".join(options))


def extra_samples(geometry: Geometry, sample_params: dict, cells: tuple, count: int, per_axis: int, seed: int) -> dict:
    """`count` training poses spread over the given cells of the training box (grown workspace)."""
    box = st.regions(geometry, sample_params)[0]
    lo, span = box.position_min, (box.position_max - box.position_min) / per_axis
    parts = {"positions": [], "angles": []}
    seeds = np.random.SeedSequence(seed).generate_state(len(cells))
    for k, (cell, s) in enumerate(zip(cells, seeds)):
        share = count // len(cells) + (1 if k < count % len(cells) else 0)
        corner = lo + np.array(np.unravel_index(cell, (per_axis,) * 3)) * span
        positions, angles = sample_poses(Workspace(corner, corner + span, box.rotation_min, box.rotation_max), share, int(s))
        parts["positions"].append(positions)
        parts["angles"].append(angles)
    positions, angles = np.vstack(parts["positions"]), np.vstack(parts["angles"])
    return {"positions": positions, "angles": angles, "lengths": geometry.inverse_kinematics_xyz(positions, angles)}


def refine(geometry: Geometry, samples: dict, reference: ReferencePoints, network, history: dict, params: dict,
           progress: bool = True, threads: int | None = None):
    """(TrainingResult of the retrain or None, the record of what was decided and measured).

    `params` holds the `refine`, `sizing`, `train` and `sample` sections."""
    section, train = params["refine"], params["train"]
    seeds = np.random.SeedSequence(section["seed"]).generate_state(2)
    poses = held_out(geometry, params["sample"], section["poses"], int(seeds[0]))
    box = st.regions(geometry, params["sample"])[1]
    per_axis = section["cells"]
    first = errors(network, reference, poses, box, per_axis)
    scale = platform_scale(geometry)
    n, m = len(samples["train_lengths"]), geometry.num_cables
    outputs = 3 * reference.count
    record = {"held_out_poses": section["poses"], "cells_per_axis": per_axis, "scale_m": scale,
              "target_m": section["target"] * scale, "first": first, "refined": None, "kept": "first"}
    if not section["enabled"]:
        return None, {**record, "choice": "none", "reason": "no second pass: refine.enabled is false"}
    chosen = plan(first, history, n, m, outputs, train, section, params["sizing"], scale)
    record.update(choice=chosen.choice, reason=chosen.reason, estimated_s=chosen.estimated_s)
    if chosen.choice == "none":
        return None, record
    data = samples
    if chosen.extra:
        more = extra_samples(geometry, params["sample"], chosen.cells, chosen.extra, per_axis, int(seeds[1]))
        data = dict(samples, train_lengths=np.vstack([samples["train_lengths"], more["lengths"]]),
                    train_positions=np.vstack([samples["train_positions"], more["positions"]]),
                    train_angles=np.vstack([samples["train_angles"], more["angles"]]))
        record["extra_samples"] = chosen.extra
    result = st.train(data, reference, chosen.train, progress=progress, threads=threads)
    refined = errors(result.network(), reference, poses, box, per_axis)
    record["refined"] = refined
    record["train"] = chosen.train
    if refined["max"] < first["max"]:
        record["kept"] = "refined"
        record["reason"] += f"; held-out maximum {first['max'] * 1e3:.3g} -> {refined['max'] * 1e3:.3g} mm, kept"
        return result, record
    record["reason"] += (f"; held-out maximum {first['max'] * 1e3:.3g} -> {refined['max'] * 1e3:.3g} mm, "
                         "no better: the first fit is kept")
    return None, record
