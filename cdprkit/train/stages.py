"""The six stages of `cdprkit train` (paper, section 3.1) as plain functions, and what each reads.

Each stage is {inputs, params, outputs}: it reads some of the geometry's numbers, its own section
of the pipeline and the outputs of upstream stages, and writes files into a folder. Its key is the
sha256 of exactly those inputs (plus the cdprkit version and the stage's own format number), so a
change reaches only the stages that read it:

============  ===============================================  ==============================
stage         reads                                            writes
============  ===============================================  ==============================
sample        anchors, platform points, workspace; `sample`    samples.npz
conversion    platform points                                  reference_points.json
train         sample, conversion; `train`                      network.safetensors, history.json
refine        workspace, sample, conversion, train; `refine`,  network.safetensors, history.json,
              `sizing`, `train`, `sample`                      refine.json (the second pass)
calibrate     sample, conversion, refine; `calibrate`          report.json, report.png
bundle        whole geometry file, all of the above; `bundle`  the solver bundle folder
============  ===============================================  ==============================
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PipelineError
from ..model.geometry import Geometry, Workspace
from ..fk.cell_bound import calibrate_cells
from ..fk.network import NetworkSpec, load_network, save_network
from ..model.reference_points import ReferencePoints, choose_reference_points, points_to_pose, pose_to_points
from ..model.rotations import rotation_xyz
from ..model.sampling import sample_poses

SAMPLES_FILE = "samples.npz"
REFERENCE_FILE = "reference_points.json"
NETWORK_FILE = "network.safetensors"
HISTORY_FILE = "history.json"
REPORT_JSON = "report.json"
REPORT_PNG = "report.png"
REFINE_FILE = "refine.json"
MAX_MONOMIALS = 6000  # polynomial skip terms beyond this cost more memory and time than they buy


@dataclass(frozen=True)
class Stage:
    name: str
    format: int                       # bump when the stage's code changes what it writes
    upstream: tuple[str, ...]
    geometry_reads: object            # Geometry -> the plain data the stage reads from it
    sections: tuple[str, ...] = ()    # pipeline sections it reads besides its own (its key hashes them)


def _ik_numbers(g: Geometry) -> dict:
    return {"anchors": g.anchors.tolist(), "platform": g.platform_points.tolist(), "workspace": g.workspace.to_dict()}


STAGES = (
    Stage("sample", 1, (), _ik_numbers),
    Stage("conversion", 1, (), lambda g: {"platform": g.platform_points.tolist()}),
    # train 4: the fit's design matrices built in reused buffers (less memory); BLAS results can depend on
    # an array's address, so the coefficients may differ from format 3's in the last bits
    Stage("train", 4, ("sample", "conversion"), lambda g: None),
    # The second pass reads the budget, and retrains with the train section on (more) samples.
    Stage("refine", 2, ("sample", "conversion", "train"), _ik_numbers, ("sizing", "train", "sample")),
    Stage("calibrate", 4, ("sample", "conversion", "refine"), lambda g: None),
    Stage("bundle", 3, ("conversion", "refine", "calibrate"), None),  # reads the geometry file itself
)
STAGE_BY_NAME = {s.name: s for s in STAGES}


# --- sample -----------------------------------------------------------------------------------

def regions(geometry: Geometry, params: dict) -> tuple[Workspace, Workspace]:
    """(training box, test box): the test box is the workspace (or `region`), the training box it grown."""
    test = geometry.workspace
    if params["region"] is not None:
        test = test.centred_box(params["region"]["size"], params["region"]["max_angle_deg"])
    grow = params["train_expand"]
    half = 0.5 * (test.position_max - test.position_min) * (1 + grow)
    mid_angle = 0.5 * (test.rotation_max + test.rotation_min)
    half_angle = 0.5 * (test.rotation_max - test.rotation_min) * (1 + grow)
    limit = np.radians(89.0)  # keep the middle XYZ angle away from gimbal lock
    lo_angle, hi_angle = mid_angle - half_angle, mid_angle + half_angle
    lo_angle[1], hi_angle[1] = max(lo_angle[1], -limit), min(hi_angle[1], limit)
    centre = 0.5 * (test.position_max + test.position_min)
    return Workspace(centre - half, centre + half, lo_angle, hi_angle), test


def sample(geometry: Geometry, params: dict) -> dict[str, np.ndarray]:
    """Random poses (positions, XYZ angles) and their cable lengths, for training and test."""
    train_box, test_box = regions(geometry, params)
    seeds = np.random.SeedSequence(params["seed"]).generate_state(2)
    out = {}
    for split, box, n, seed in (("train", train_box, params["train"], seeds[0]), ("test", test_box, params["test"], seeds[1])):
        positions, angles = sample_poses(box, n, int(seed))
        out[f"{split}_positions"] = positions
        out[f"{split}_angles"] = angles
        out[f"{split}_lengths"] = geometry.inverse_kinematics_xyz(positions, angles)
    return out


def write_samples(folder: Path, samples: dict) -> None:
    np.savez(Path(folder) / SAMPLES_FILE, **samples)


def read_samples(folder: Path) -> dict[str, np.ndarray]:
    with np.load(Path(folder) / SAMPLES_FILE, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def targets(reference: ReferencePoints, samples: dict, split: str) -> np.ndarray:
    """World positions (N, f, 3) of the reference points for a split's poses."""
    return pose_to_points(reference, samples[f"{split}_positions"], rotation_xyz(samples[f"{split}_angles"]))


# --- conversion -------------------------------------------------------------------------------

def conversion(geometry: Geometry) -> ReferencePoints:
    return choose_reference_points(geometry)


def reference_to_json(reference: ReferencePoints) -> str:
    return json.dumps(reference.to_dict(), indent=1)  # JSON floats round-trip exactly


def write_reference(folder: Path, reference: ReferencePoints) -> None:
    (Path(folder) / REFERENCE_FILE).write_text(reference_to_json(reference))


def read_reference(folder: Path) -> ReferencePoints:
    return ReferencePoints.from_dict(json.loads((Path(folder) / REFERENCE_FILE).read_text()))


# --- train ------------------------------------------------------------------------------------

def network_spec(num_cables: int, reference: ReferencePoints, params: dict) -> NetworkSpec:
    return NetworkSpec(
        inputs=num_cables,
        points=reference.count,
        groups=reference.count if params["networks"] == "per_point" else 1,
        hidden=tuple(params["hidden"]),
        activation=params["activation"],
        features=params["features"],
        skip_degree=params["skip_degree"],
    )


def train(samples: dict, reference: ReferencePoints, params: dict, progress: bool = True, threads: int | None = None):
    """Train the networks on the training split; returns a `TrainingResult`."""
    # torch comes with the train extra: imported when a stage trains, so that the pipeline's
    # other stages, `cdprkit retrain`'s checks and the cache work without it (not a cycle).
    import torch

    from .training import train_network

    if threads:
        torch.set_num_threads(threads)
    lengths = samples["train_lengths"]
    spec = network_spec(lengths.shape[1], reference, params)
    if spec.skip_degree:
        from math import comb

        count = comb(spec.inputs + spec.skip_degree, spec.skip_degree)
        if count > MAX_MONOMIALS:
            raise PipelineError(
                f"train.skip_degree: degree {spec.skip_degree} in {spec.inputs} cable lengths has {count} monomials "
                f"(at most {MAX_MONOMIALS}); lower skip_degree, or set it to auto to have it chosen for the design"
            )
    return train_network(spec, lengths, targets(reference, samples, "train"), params, progress=progress)


def write_training(folder: Path, result) -> None:
    save_network(Path(folder) / NETWORK_FILE, result.spec, result.arrays)
    history = {
        "network": result.spec.describe(),
        "parameters": result.spec.parameter_count(),
        "training_seconds": result.seconds,
        "best_epoch": result.best_epoch,
        "epochs_run": max(len(result.history.get("epoch", [])) - 1, 0),  # epoch 0 is the initial state
        "stopped_early": result.stopped_early,
        "threads": _threads(),
        **result.history,
    }
    (Path(folder) / HISTORY_FILE).write_text(json.dumps(history, indent=1))


def _threads() -> int:
    import torch

    return torch.get_num_threads()


def write_refined(folder: Path, train_folder: Path, result, record: dict) -> None:
    """The refine stage's output: the retrained network (its history counting both passes' time), or
    the first one as it was; and the record of the decision."""
    import shutil

    first = read_history(train_folder)
    if result is None:
        for name in (NETWORK_FILE, HISTORY_FILE):
            shutil.copy2(Path(train_folder) / name, Path(folder) / name)
    else:
        write_training(folder, result)
        history = read_history(folder)
        history["first_pass_seconds"] = first["training_seconds"]
        history["training_seconds"] += first["training_seconds"]
        (Path(folder) / HISTORY_FILE).write_text(json.dumps(history, indent=1))
    (Path(folder) / REFINE_FILE).write_text(json.dumps(record, indent=1))


def read_refine(folder: Path) -> dict:
    return json.loads((Path(folder) / REFINE_FILE).read_text())


def read_history(folder: Path) -> dict:
    return json.loads((Path(folder) / HISTORY_FILE).read_text())


# --- calibrate --------------------------------------------------------------------------------

def calibrate(samples: dict, reference: ReferencePoints, network, history: dict, params: dict) -> dict:
    """Test-set errors of the shipped (numpy) network and the interval bound derived from them."""
    truth = targets(reference, samples, "test")
    predicted = network(samples["test_lengths"])
    error = np.abs(predicted - truth)                     # (N, f, 3), metres
    per_max = error.max(axis=0)
    if params["bound"] == "uniform":        # one half-width for every coordinate (as the paper's ±0.02 m)
        base = np.full_like(per_max, per_max.max())
    elif params["bound"] == "per_point":    # one half-width per reference point
        base = np.repeat(per_max.max(axis=1, keepdims=True), 3, axis=1)
    else:                                    # per coordinate: tightest, least robust
        base = per_max
    if params["margin_mode"] == "relative":
        widen = lambda value: value * (1.0 + params["margin"])  # noqa: E731
    else:
        widen = lambda value: value + params["margin"]  # noqa: E731
    bound = widen(base)
    per_axis = params["cells"]
    if per_axis == "auto":  # about 4 x cell_min_poses test poses a cell, at most 8 x 8 x 8 cells
        per_axis = int(min(8, np.floor((len(error) / (4 * params["cell_min_poses"])) ** (1 / 3) + 1e-9)))
        per_axis = per_axis if per_axis >= 2 else 0  # one cell would be the uniform bound again
    cells = None
    if per_axis:
        cell_bound, counts = calibrate_cells(predicted, error, per_axis, params["cell_min_poses"], widen)
        half = cell_bound.half_widths(predicted, bound)
        applied = half.reshape(len(error), -1).max(axis=1)
        cells = {**cell_bound.to_dict(), "poses": counts.tolist(), "min_poses": params["cell_min_poses"],
                 "cells_with_own_bound": int(np.isfinite(cell_bound.bound).sum()),
                 "applied_median": float(np.median(applied)), "applied_max": float(applied.max()),
                 "exceeded": int(np.sum(np.any(error > half, axis=(1, 2))))}
    position, rotation = points_to_pose(reference, predicted)
    position_error = np.linalg.norm(position - samples["test_positions"], axis=-1)
    true_rotation = rotation_xyz(samples["test_angles"])
    cos = (np.einsum("nij,nij->n", rotation, true_rotation) - 1.0) / 2.0
    angle_error = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    flat = error.ravel()
    counts, edges = np.histogram(flat, bins=params["histogram_bins"], range=(0.0, float(flat.max()) or 1.0))
    return {
        "test_poses": int(len(error)),
        "unit": "m",
        "bound": bound.tolist(),
        "bound_max": float(bound.max()),
        "margin": params["margin"],
        "margin_mode": params["margin_mode"],
        "bound_shape": params["bound"],
        "cells": cells,
        "error": {
            "max": float(flat.max()),
            "mean": float(flat.mean()),
            "rms": float(np.sqrt(np.mean(flat**2))),
            "p99": float(np.percentile(flat, 99)),
            "per_coordinate_max": per_max.tolist(),
            "per_coordinate_mean": error.mean(axis=0).tolist(),
            "per_coordinate_p99": np.percentile(error, 99, axis=0).tolist(),
        },
        "pose_error": {
            "position_max": float(position_error.max()),
            "position_mean": float(position_error.mean()),
            "orientation_max_deg": float(angle_error.max()),
            "orientation_mean_deg": float(angle_error.mean()),
        },
        "histogram": {"counts": counts.tolist(), "edges": edges.tolist()},
        "training": {
            "seconds": history["training_seconds"],
            **{k: history[k] for k in ("network", "parameters", "best_epoch", "epochs_run", "stopped_early", "threads")},
        },
        "history": {k: history[k] for k in ("epoch", "train_loss", "val_rms", "val_max", "learning_rate", "seconds")},
    }


def write_report(folder: Path, report: dict, title: str) -> None:
    (Path(folder) / REPORT_JSON).write_text(json.dumps(report, indent=1))
    plot_report(report, Path(folder) / REPORT_PNG, title)


def plot_report(report: dict, path: Path, title: str) -> None:
    """Loss curve and test-error histogram side by side, like the paper's Figure 2."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), dpi=100)
    left, right = fig.subplots(1, 2)
    hist = report["history"]
    left.semilogy(hist["epoch"], hist["train_loss"], label="training loss (normalised)")
    val = np.array(hist["val_rms"], dtype=float)
    if np.isfinite(val).any():
        left.semilogy(hist["epoch"], val * 1e3, label="validation RMS error [mm]")
        left.semilogy(hist["epoch"], np.array(hist["val_max"]) * 1e3, label="validation max error [mm]", alpha=0.7)
    best = report["training"]["best_epoch"]
    if best:
        left.axvline(best, color="grey", linestyle=":", label=f"kept epoch {best}")
    left.set_xlabel("epoch")
    left.set_title("training")
    left.legend(fontsize=8)
    left.grid(True, which="both", alpha=0.3)
    counts, edges = np.array(report["histogram"]["counts"]), np.array(report["histogram"]["edges"]) * 1e3
    right.bar(edges[:-1], counts, width=np.diff(edges), align="edge", color="tab:blue", edgecolor="white", linewidth=0.3)
    right.set_yscale("log")
    err = report["error"]
    right.axvline(err["max"] * 1e3, color="tab:red", label=f"max {err['max'] * 1e3:.2f} mm")
    right.axvline(err["p99"] * 1e3, color="tab:orange", linestyle="--", label=f"99th percentile {err['p99'] * 1e3:.2f} mm")
    right.axvline(report["bound_max"] * 1e3, color="black", linestyle=":", label=f"bound ±{report['bound_max'] * 1e3:.2f} mm")
    right.set_xlabel("absolute error per coordinate [mm]")
    right.set_ylabel("count")
    right.set_title(f"test set, {report['test_poses']} poses")
    right.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)


def read_report(folder: Path) -> dict:
    return json.loads((Path(folder) / REPORT_JSON).read_text())


def read_network(folder: Path):
    return load_network(Path(folder) / NETWORK_FILE)


def cpu_count() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
