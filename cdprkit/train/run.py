"""Run the pipeline: keys first, then only the stages whose key has no cache entry.

`train_bundle(geometry, pipeline, output)` computes every stage's key from what it reads (no stage
runs for that), compares the bundle key with the manifest of a bundle already at `output`
(nothing to do when equal and the bundle verifies), and otherwise takes each stage from the cache
or runs it. Stage outputs live in a content-addressed cache (default ``<output>/../.cache``), and
the bundle is assembled in a temporary folder next to `output` and renamed into place.

`retrain(folder)` does this for every bundle under a folder (with the geometry and pipeline files
recorded in each manifest) and for every geometry in a geometries folder that has no bundle yet.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..bundle import FORMAT_VERSION, MANIFEST, load_bundle, read_manifest, write_core, write_manifest
from ..errors import BundleError, CdprkitError, GeometryError, PipelineError
from ..fk.lm_casadi import build_lm_functions, generate_c, save_lm_functions
from ..model.conditioning import Conditioning, workspace_conditioning
from ..model.geometry import Geometry
from . import stages as st
from ..util.atomic import atomic_dir
from ..util.hashing import key_of
from ..util.version import __version__
from .cache import Cache, find_bundles
from .params import Pipeline, default_pipeline, load_pipeline
from .sizing import size_pipeline

DEFAULT_PIPELINE = Path("pipelines") / "default.yaml"


def require_training_extra() -> None:
    """Training needs torch and matplotlib, which `pip install .` leaves out (solving does not
    need them): say how to get them instead of failing inside a stage."""
    missing = [name for name in ("torch", "matplotlib") if importlib.util.find_spec(name) is None]
    if missing:
        raise PipelineError(f"training needs {' and '.join(missing)}, which come with the train extra: "
                            "pip install 'cdprkit[train]'")


@dataclass
class StageReport:
    name: str
    key: str
    status: str            # "ran", "cached" (taken from the cache) or "up to date" (bundle already current)
    seconds: float = 0.0


@dataclass
class RunResult:
    output: Path
    geometry: str
    pipeline: str
    stages: list[StageReport] = field(default_factory=list)
    manifest: dict = field(default_factory=dict)
    note: str = ""
    conditioning: Conditioning | None = None
    sizing: list[str] = field(default_factory=list)   # why each `auto` field got its value
    refine: str = ""                                  # what the second pass did and why

    @property
    def did_work(self) -> bool:
        return any(s.status == "ran" for s in self.stages)

    @property
    def ran(self) -> list[str]:
        return [s.name for s in self.stages if s.status == "ran"]

    def summary(self) -> str:
        lines = [f"{self.geometry} with pipeline '{self.pipeline}' -> {self.output}"]
        if self.sizing:
            lines.append("  sized to the design:")
            lines.extend(f"    {line}" for line in self.sizing)
        if self.refine:
            lines.append(f"  refine: {self.refine}")
        for s in self.stages:
            took = f"{s.seconds:7.1f} s" if s.status == "ran" else " " * 9
            lines.append(f"  {s.name:<11} {s.status:<11} {took}  key {s.key[:12]}")
        if self.note:
            lines.append(f"  {self.note}")
        if self.conditioning is not None:
            lines.append(f"  {self.conditioning.describe()}")
            if self.conditioning.warning():
                lines.append(f"  warning: {self.conditioning.warning()}")
        bounds, errors = self.manifest.get("bounds"), self.manifest.get("errors")
        if bounds and errors:
            lines.append(
                f"  calibrated bound ±{bounds['max'] * 1e3:.3f} mm (test-set max error {errors['max'] * 1e3:.3f} mm, "
                f"mean {errors['mean'] * 1e3:.3f} mm, 99th percentile {errors['p99'] * 1e3:.3f} mm over {errors['test_poses']} poses)"
            )
        return "\n".join(lines)


def resolve_pipeline(pipeline) -> Pipeline:
    """A Pipeline from a path, a Pipeline, or None (pipelines/default.yaml if present, else built-in)."""
    if isinstance(pipeline, Pipeline):
        return pipeline
    if pipeline is None:
        return load_pipeline(DEFAULT_PIPELINE) if DEFAULT_PIPELINE.is_file() else default_pipeline()
    return load_pipeline(pipeline)


def stage_keys(geometry: Geometry, pipeline: Pipeline, geometry_text: str) -> tuple[dict[str, str], dict[str, dict]]:
    """The key of every stage and the payload it hashes (what the stage reads)."""
    keys, payloads = {}, {}
    for stage in st.STAGES:
        if stage.name == "bundle":
            reads = {"geometry_file_sha256": key_of({"text": geometry_text}), "geometry_sha256": geometry.sha256, "pipeline_name": pipeline.name}
        else:
            reads = stage.geometry_reads(geometry)
        payload = {
            "stage": stage.name,
            "stage_format": stage.format,
            "cdprkit_version": __version__,
            "geometry": reads,
            "params": pipeline.params.get(stage.name, {}) if not stage.sections else
                      {name: pipeline.params.get(name, {}) for name in (stage.name, *stage.sections)},
            "upstream": {name: keys[name] for name in stage.upstream},
        }
        if stage.name == "bundle":
            payload["bundle_format"] = FORMAT_VERSION
        keys[stage.name], payloads[stage.name] = key_of(payload), payload
    return keys, payloads


def _geometry_text(geometry: Geometry) -> str:
    import yaml

    if geometry.path is not None and Path(geometry.path).is_file():
        return Path(geometry.path).read_text(encoding="utf-8")
    return yaml.safe_dump(geometry.to_dict(), sort_keys=False)


def _existing_bundle_key(output: Path) -> tuple[str | None, str]:
    """(bundle key of a valid bundle at output, or None; why not)."""
    if not output.exists():
        return None, "no bundle yet"
    if not output.is_dir():
        raise PipelineError(f"{output}: exists and is not a folder; refusing to replace it (choose another -o)")
    try:
        bundle = load_bundle(output)
    except BundleError as exc:
        if not (output / MANIFEST).exists() and any(output.iterdir()):
            raise PipelineError(f"{output}: exists and is not a cdprkit bundle; refusing to replace it (choose another -o)") from None
        return None, f"existing bundle is invalid and will be replaced ({str(exc).splitlines()[0]})"
    return bundle.manifest["stages"]["bundle"]["key"], "existing bundle is out of date"


def train_bundle(
    geometry,
    pipeline=None,
    output=None,
    cache=None,
    progress: bool = True,
    threads: int | None = None,
    echo=None,
) -> RunResult:
    """Build (or confirm up to date) the solver bundle of one geometry. See the module docstring."""
    require_training_extra()
    geometry = geometry if isinstance(geometry, Geometry) else Geometry.from_yaml(geometry)
    echo = echo or (lambda message: None)
    pipeline = resolve_pipeline(pipeline)
    pipeline, sizing = size_pipeline(geometry, pipeline, outputs=3 * st.conversion(geometry).count)
    for line in sizing:
        echo(f"sizing: {line}")
    output = Path(output) if output is not None else Path("bundles") / geometry.name
    cache = Cache(cache if cache is not None else output.parent / ".cache")
    text = _geometry_text(geometry)
    keys, payloads = stage_keys(geometry, pipeline, text)
    result = RunResult(output, geometry.name, pipeline.name, conditioning=workspace_conditioning(geometry), sizing=sizing)
    if result.conditioning.warning():  # said before a long run, not only after it
        echo(f"warning: {geometry.name}: {result.conditioning.warning()}")

    existing, why = _existing_bundle_key(output)
    if existing == keys["bundle"]:
        result.stages = [StageReport(s.name, keys[s.name], "up to date") for s in st.STAGES]
        result.manifest = read_manifest(output)
        result.note = "nothing changed: the bundle is up to date, no work done"
        result.refine = (result.manifest.get("refine") or {}).get("reason", "")
        return result
    result.note = why

    # the shared lock: `cdprkit cache prune` removes nothing while this run reads and writes entries
    with cache.in_use():
        folders: dict[str, Path] = {}

        def stage(name: str, produce) -> None:
            key = keys[name]
            found = cache.lookup(name, key)
            if found is not None:
                folders[name] = found
                result.stages.append(StageReport(name, key, "cached"))
                return
            echo(f"{name}: running (key {key[:12]})")
            start = time.perf_counter()
            folders[name] = cache.write(name, key, produce, payloads[name])
            result.stages.append(StageReport(name, key, "ran", time.perf_counter() - start))

        def produce_sample(tmp: Path):
            st.write_samples(tmp, st.sample(geometry, pipeline.section("sample")))

        def produce_conversion(tmp: Path):
            st.write_reference(tmp, st.conversion(geometry))

        def produce_train(tmp: Path):
            samples = st.read_samples(folders["sample"])
            reference = st.read_reference(folders["conversion"])
            st.write_training(tmp, st.train(samples, reference, pipeline.section("train"), progress=progress, threads=threads))

        def produce_refine(tmp: Path):
            from .refine import refine  # trains again: torch, like the train stage

            samples = st.read_samples(folders["sample"])
            reference = st.read_reference(folders["conversion"])
            sections = {name: pipeline.section(name) for name in ("refine", "sizing", "train", "sample")}
            retrained, record = refine(geometry, samples, reference, st.read_network(folders["train"]),
                                       st.read_history(folders["train"]), sections, progress=progress, threads=threads)
            st.write_refined(tmp, folders["train"], retrained, record)

        def produce_calibrate(tmp: Path):
            samples = st.read_samples(folders["sample"])
            reference = st.read_reference(folders["conversion"])
            network = st.read_network(folders["refine"])
            report = st.calibrate(samples, reference, network, st.read_history(folders["refine"]), pipeline.section("calibrate"))
            st.write_report(tmp, report, f"{geometry.name}, pipeline '{pipeline.name}': {network.spec.describe()}")

        stage("sample", produce_sample)
        stage("conversion", produce_conversion)
        stage("train", produce_train)
        stage("refine", produce_refine)
        result.refine = st.read_refine(folders["refine"])["reason"]
        echo(f"refine: {result.refine}")
        stage("calibrate", produce_calibrate)

        echo("bundle: writing")
        start = time.perf_counter()
        result.manifest = write_bundle(output, geometry, text, pipeline, keys, folders, cache)
        result.stages.append(StageReport("bundle", keys["bundle"], "ran", time.perf_counter() - start))
    return result


def write_bundle(output: Path, geometry: Geometry, geometry_text: str, pipeline: Pipeline, keys: dict, folders: dict, cache: Cache) -> dict:
    """Assemble the bundle in a temporary folder beside `output`, then rename it into place."""
    with atomic_dir(output) as tmp:
        (tmp / "geometry.yaml").write_text(geometry_text, encoding="utf-8")
        write_core(tmp, geometry)
        shutil.copy2(folders["conversion"] / st.REFERENCE_FILE, tmp / st.REFERENCE_FILE)
        shutil.copy2(folders["refine"] / st.NETWORK_FILE, tmp / st.NETWORK_FILE)
        (tmp / "report").mkdir()
        for name in (st.REPORT_JSON, st.REPORT_PNG):
            shutil.copy2(folders["calibrate"] / name, tmp / "report" / name)
        params = pipeline.section("bundle")
        functions = build_lm_functions(geometry, params["lm_iterations"], params["lm_damping"])
        save_lm_functions(functions, tmp / "lm")
        if params["generate_c"]:
            generate_c(functions, tmp / "lm")
        report = st.read_report(folders["calibrate"])
        reference = st.read_reference(folders["conversion"])
        network = st.read_network(folders["refine"])
        refined = st.read_refine(folders["refine"])
        stage_info = {}
        for name in keys:
            info = {"key": keys[name]}
            if name in folders:
                info["seconds"] = round(cache.meta(name, keys[name]).get("seconds", 0.0), 3)
            stage_info[name] = info
        errors = report["error"]
        manifest = {
            "format_version": FORMAT_VERSION,
            "cdprkit_version": __version__,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "geometry": {
                "name": geometry.name,
                "sha256": geometry.sha256,
                "num_cables": geometry.num_cables,
                "reference_points": reference.count,
                "reference_cables": [geometry.cable_names[i] for i in reference.indices],
                "file": "geometry.yaml",
            },
            "pipeline": {"name": pipeline.name, "description": pipeline.description, "sha256": pipeline.sha256, "params": pipeline.params},
            "source": {
                "geometry": _relative(geometry.path, output),
                "pipeline": _relative(pipeline.path, output),
            },
            "stages": stage_info,
            "network": {"description": network.spec.describe(), "parameters": network.spec.parameter_count(), "spec": network.spec.to_dict()},
            "training": report["training"],
            "refine": {k: refined.get(k) for k in ("choice", "reason", "kept", "target_m", "held_out_poses", "extra_samples")}
                      | {"first_max": refined["first"]["max"],
                         "refined_max": refined["refined"]["max"] if refined["refined"] else None},
            "bounds": {
                "unit": "m",
                "per_coordinate": report["bound"],
                "max": report["bound_max"],
                "margin": report["margin"],
                "margin_mode": report["margin_mode"],
                "shape": report["bound_shape"],
                "cells": report.get("cells"),
                "meaning": "interval solver starting box: network guess ± bound, per reference point and coordinate",
            },
            "errors": {
                "test_poses": report["test_poses"],
                "unit": "m",
                "max": errors["max"],
                "mean": errors["mean"],
                "rms": errors["rms"],
                "p99": errors["p99"],
                "per_coordinate_max": errors["per_coordinate_max"],
                "position_max": report["pose_error"]["position_max"],
                "position_mean": report["pose_error"]["position_mean"],
                "orientation_max_deg": report["pose_error"]["orientation_max_deg"],
                "orientation_mean_deg": report["pose_error"]["orientation_mean_deg"],
            },
            "files": {},
        }
        write_manifest(tmp, manifest)
    return read_manifest(output)


def _relative(path, output: Path) -> str | None:
    """A source file's path relative to the bundle folder (so a moved checkout still resolves)."""
    if path is None or not Path(path).is_file():  # built in code, not read from a file
        return None
    return os.path.relpath(Path(path).resolve(), output.resolve())


# --- retrain ----------------------------------------------------------------------------------

@dataclass
class RetrainResult:
    results: list[RunResult] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def retrain(
    folder="bundles",
    geometries="geometries",
    pipeline=None,
    cache=None,
    progress: bool = True,
    threads: int | None = None,
    echo=None,
) -> RetrainResult:
    """Bring every bundle under `folder` up to date, and build one for each new geometry file."""
    require_training_extra()
    folder = Path(folder)
    echo = echo or (lambda message: None)
    cache = cache if cache is not None else folder / ".cache"
    out = RetrainResult()
    claimed: set[Path] = set()
    jobs: list[tuple[Path, object, Path]] = []  # (geometry file, pipeline, bundle folder)
    for bundle in find_bundles(folder) if folder.is_dir() else []:
        try:
            manifest = json.loads((bundle / MANIFEST).read_text())
            source = manifest["source"]
        except (OSError, ValueError, KeyError, TypeError):
            out.problems.append(f"{bundle}: unreadable manifest (no recorded geometry); rebuild it with `cdprkit train GEOMETRY -o {bundle}`")
            continue
        geometry_file = (bundle / source["geometry"]).resolve() if source.get("geometry") else None
        if geometry_file is None or not geometry_file.is_file():
            out.problems.append(f"{bundle}: its geometry file {source.get('geometry')!r} no longer exists; skipped")
            continue
        pipeline_file = (bundle / source["pipeline"]).resolve() if source.get("pipeline") else None
        if pipeline_file is not None and not pipeline_file.is_file():
            out.problems.append(f"{bundle}: its pipeline file {source['pipeline']!r} no longer exists; skipped")
            continue
        claimed.add(geometry_file)
        jobs.append((geometry_file, pipeline_file if pipeline_file else default_pipeline(), bundle))
    if geometries is not None and Path(geometries).is_dir():
        targets = {job[2].resolve() for job in jobs}
        for path in sorted(Path(geometries).glob("*.yaml")) + sorted(Path(geometries).glob("*.yml")):
            if path.resolve() in claimed:
                continue
            try:
                name = Geometry.from_yaml(path).name
            except GeometryError as exc:
                out.problems.extend(exc.problems)
                continue
            target = folder / name
            if target.resolve() in targets:
                out.problems.append(f"{path}: bundle folder {target} already belongs to another geometry file; skipped")
                continue
            targets.add(target.resolve())
            jobs.append((path, pipeline, target))
    for geometry_file, job_pipeline, target in jobs:
        try:
            result = train_bundle(geometry_file, job_pipeline, target, cache, progress, threads, echo)
        except CdprkitError as exc:
            out.problems.append(f"{geometry_file}: {exc}")
            continue
        out.results.append(result)
        echo(result.summary())
    return out
