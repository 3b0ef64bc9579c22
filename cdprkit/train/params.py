"""Pipeline files: which samples, networks, calibration and bundle a `cdprkit train` run makes.

A pipeline YAML has a `name`, an optional `description`, and one section per stage (`sample`,
`train`, `calibrate`, `bundle`). Every field has a default (the values of
``pipelines/default.yaml``), so a file lists only what it changes. Each stage reads only its own
section, which is what lets a change to, say, `bundle.lm_iterations` rerun the bundle stage alone.

Errors name the file, the line and the field, like the geometry loader's.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path


from ..errors import PipelineError
from ..model.yamlfile import Reporter, YamlFileError, parse_with_lines, read_text

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
STAGES = ("sample", "train", "refine", "calibrate", "bundle")
SECTIONS = (*STAGES, "sizing")  # sizing: read before the stages run (cdprkit/train/sizing.py), and by refine (the budget left)
AUTO = "auto"                   # a field chosen from the design and the sizing budget


@dataclass(frozen=True)
class Field:
    kind: str                   # int, float, bool, choice, ints, region
    default: object
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple = ()
    optional: bool = False      # None allowed
    auto: bool = False          # "auto" allowed: chosen by cdprkit/train/sizing.py
    help: str = ""


# The defaults are pipelines/default.yaml (a test keeps the two equal).
SCHEMA: dict[str, dict[str, Field]] = {
    "sample": {
        "seed": Field("int", 0, 0, help="seed of the pose sampler"),
        "train": Field("int", AUTO, 1, auto=True, help="training poses (part is held out for validation)"),
        "test": Field("int", AUTO, 1, auto=True, help="test poses: they set the calibrated bound"),
        "region": Field("region", None, optional=True,
                        help="{size: [x, y, z] m, max_angle_deg: a}: a centred sub-box; default the geometry's workspace"),
        "train_expand": Field("float", 0.05, 0.0, 1.0,
                              help="grow the training box (position span and angles) by this fraction; the test box is not grown"),
    },
    "train": {
        "seed": Field("int", 0, 0),
        "networks": Field("choice", "joint", choices=("joint", "per_point"),
                          help="joint: one network for all reference points; per_point: one per point (paper)"),
        "hidden": Field("ints", AUTO, 1, auto=True, help="hidden layer widths"),
        "activation": Field("choice", "tanh", choices=("tanh", "relu", "silu", "gelu", "logistic")),
        "features": Field("choice", AUTO, choices=("lengths", "squared"), auto=True,
                          help="network inputs: cable lengths, or their squares (nearly linear in the positions); "
                               "auto: whichever a pilot degree-2 fit does better with"),
        "skip_degree": Field("int", AUTO, 0, 6, auto=True, help="add a polynomial of the inputs up to this degree, fitted by least squares and frozen (0: none)"),
        "skip_reweightings": Field("int", 2, 0, 20,
                                   help="Lawson reweighting steps of the polynomial fit towards a smaller maximum error (0: plain least squares)"),
        "residual_init_scale": Field("float", 0.0, 0.0, 1.0, help="with skip_degree > 0: scale of the MLP's initial output layer (0: start at the polynomial)"),
        "optimizer": Field("choice", "adam", choices=("adam", "adamw", "sgd")),
        "learning_rate": Field("float", 1e-3, 0.0),
        "momentum": Field("float", 0.0, 0.0, 1.0, help="sgd only"),
        "weight_decay": Field("float", 0.0, 0.0),
        "batch_size": Field("int", 512, 1),
        "epochs": Field("int", AUTO, 1, auto=True),
        "schedule": Field("choice", "cosine", choices=("constant", "cosine", "exponential")),
        "warmup_epochs": Field("float", 1.0, 0.0),
        "final_lr_fraction": Field("float", 0.003, 0.0, 1.0, help="cosine/exponential: final learning rate / initial"),
        "loss_power": Field("float", 2.0, 1.0, 16.0, help="2: mean squared error; higher powers weigh the worst samples more"),
        "validation_fraction": Field("float", 0.05, 0.0, 0.9, help="held out of the training poses to pick the best epoch"),
        "monitor": Field("choice", "val_max", choices=("val_max", "val_rms"), help="validation score that picks the best epoch"),
        "early_stopping_patience": Field("int", 3, 1, optional=True, help="stop after this many epochs without a better score"),
    },
    "refine": {
        "enabled": Field("bool", True, help="a second training pass where the first fit is poor and budget is left "
                                              "(cdprkit/train/refine.py)"),
        "target": Field("float", 0.01, 0.0,
                        help="the first fit is poor when its held-out maximum error exceeds this times the platform radius "
                             "(beyond about 1-3 % the certified path falls back to branch and bound)"),
        "poses": Field("int", 10_000, 100, help="fresh held-out poses in the test box that judge the first fit"),
        "cells": Field("int", 3, 1, 8, help="cells per axis of the grid over the positions where the error is looked for"),
        "concentration": Field("float", 2.0, 1.0,
                               help="worst cell's maximum / median cell's maximum from which the pass adds samples in the "
                                    "worst cells (else it raises the degree first)"),
        "seed": Field("int", 1, 0, help="seed of the held-out poses and of the extra samples"),
    },
    "calibrate": {
        "margin": Field("float", 0.25, 0.0, help="safety margin on the test-set maximum error"),
        "margin_mode": Field("choice", "relative", choices=("relative", "absolute"),
                             help="relative: bound = max * (1 + margin); absolute: bound = max + margin (metres)"),
        "bound": Field("choice", "uniform", choices=("uniform", "per_point", "per_coordinate"),
                       help="uniform: one half-width from the overall maximum (robust, as the paper); "
                            "per_point / per_coordinate: from each point's / coordinate's maximum (tighter, "
                            "exceeded more often by poses outside the test set)"),
        "histogram_bins": Field("int", 60, 2),
        "cells": Field("int", AUTO, 0, 16, auto=True,
                       help="cells per axis of the per-cell bound over the guesses' positions (0: uniform bound only); "
                            "auto: as many as give each cell 4 x cell_min_poses test poses on average, at most 8"),
        "cell_min_poses": Field("int", 200, 1, help="cells with fewer test poses use the uniform bound"),
    },
    "bundle": {
        "lm_iterations": Field("int", 20, 1, 1000, help="Levenberg-Marquardt iterations unrolled in the casadi function"),
        "lm_damping": Field("float", 1e-3, 0.0, help="initial LM damping"),
        "generate_c": Field("bool", True, help="write C source of the LM functions for controllers"),
    },
    "sizing": {
        "training_seconds": Field("float", 450.0, 0.1,
                                  help="time budget for the polynomial fit and the MLP, by which `auto` fields are chosen"),
        "memory_gb": Field("float", 3.0, 0.1, help="memory budget of the polynomial fit for `auto` fields"),
    },
}


@dataclass(frozen=True)
class Pipeline:
    name: str
    description: str
    params: dict                      # {stage: {field: value}}, complete (defaults filled in)
    path: Path | None = None

    def section(self, stage: str) -> dict:
        return copy.deepcopy(self.params[stage])

    def to_dict(self) -> dict:
        return {"name": self.name, "description": self.description, **copy.deepcopy(self.params)}

    @property
    def sha256(self) -> str:
        text = json.dumps(self.params, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


def defaults() -> dict:
    return {stage: {k: copy.deepcopy(f.default) for k, f in fields.items()} for stage, fields in SCHEMA.items()}


def default_pipeline() -> Pipeline:
    return Pipeline("default", "built-in defaults (pipelines/default.yaml)", defaults())


def load_pipeline(path) -> Pipeline:
    path = Path(path)
    try:
        text = read_text(path, "pipeline file")
    except YamlFileError as exc:
        raise PipelineError(str(exc)) from None
    return parse_pipeline(text, path)


def parse_pipeline(text: str, path="<string>") -> Pipeline:
    path = Path(path)
    try:
        data, lines = parse_with_lines(text, path)
    except YamlFileError as exc:
        raise PipelineError(str(exc)) from None
    report = Reporter(path, lines)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise PipelineError(f"{path}: expected a mapping with keys name, {', '.join(SECTIONS)}")
    allowed = {"name", "description", *SECTIONS}
    for key in data:
        if key not in allowed:
            report(str(key), f"unknown key (allowed: {', '.join(sorted(allowed))})")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        report("name", f"{name!r} must be letters, digits, '.', '-' and '_'")
    description = data.get("description", "")
    if not isinstance(description, str):
        report("description", "expected a string")
    params = defaults()
    for stage, fields in SCHEMA.items():
        section = data.get(stage)
        if section is None:
            continue
        if not isinstance(section, dict):
            report(stage, f"expected a mapping of {stage} parameters")
            continue
        for key, value in section.items():
            where = f"{stage}.{key}"
            if key not in fields:
                report(where, f"unknown parameter (allowed: {', '.join(fields)})")
                continue
            ok, converted, message = _check(fields[key], value)
            if not ok and fields[key].auto:
                message += ", or auto"
            if ok:
                params[stage][key] = converted
            else:
                report(where, message)
    if report.problems:
        raise PipelineError(report.problems)
    return Pipeline(name, description, params, path)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check(spec: Field, value) -> tuple[bool, object, str]:
    if spec.auto and value == AUTO:
        return True, AUTO, ""
    if value is None:
        return (True, None, "") if spec.optional else (False, None, "a value is required here")
    if spec.kind == "bool":
        return (True, value, "") if isinstance(value, bool) else (False, None, f"expected true or false, got {value!r}")
    if spec.kind == "choice":
        if value in spec.choices:
            return True, value, ""
        return False, None, f"expected one of {', '.join(map(str, spec.choices))}, got {value!r}"
    if spec.kind in ("int", "float"):
        if spec.kind == "int" and not (isinstance(value, int) and not isinstance(value, bool)):
            return False, None, f"expected an integer, got {value!r}"
        if not _is_number(value) or not math.isfinite(value):
            return False, None, f"expected a finite number, got {value!r}"
        if spec.minimum is not None and value < spec.minimum:
            return False, None, f"must be >= {spec.minimum:g}, got {value!r}"
        if spec.maximum is not None and value > spec.maximum:
            return False, None, f"must be <= {spec.maximum:g}, got {value!r}"
        return True, (int(value) if spec.kind == "int" else float(value)), ""
    if spec.kind == "ints":
        if not isinstance(value, list) or not value or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return False, None, f"expected a non-empty list of integers, got {value!r}"
        if any(v < spec.minimum for v in value):
            return False, None, f"widths must be >= {spec.minimum:g}, got {value!r}"
        return True, [int(v) for v in value], ""
    if spec.kind == "region":
        if not isinstance(value, dict) or set(value) != {"size", "max_angle_deg"}:
            return False, None, "expected a mapping with exactly the keys size ([x, y, z] metres) and max_angle_deg"
        size, angle = value["size"], value["max_angle_deg"]
        if not isinstance(size, list) or len(size) != 3 or not all(_is_number(v) and v > 0 and math.isfinite(v) for v in size):
            return False, None, f"size: expected 3 positive numbers, got {size!r}"
        if not _is_number(angle) or not 0 <= angle < 90:
            return False, None, f"max_angle_deg: expected a number in [0, 90), got {angle!r}"
        return True, {"size": [float(v) for v in size], "max_angle_deg": float(angle)}, ""
    raise AssertionError(spec.kind)
