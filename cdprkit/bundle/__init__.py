"""Solver bundles: everything the forward-kinematics solver needs for one robot, in one folder.

Layout (format 2)::

    manifest.json              format version, versions, geometry sha256, pipeline params, stage keys,
                               calibrated bounds, test-set error statistics, sha256 of every other file
    geometry.yaml              copy of the robot description the bundle was trained for
    core.json                  the same robot as the numbers the C++ library reads (it parses no YAML):
                               the geometry's canonical numbers, the workspace angles in radians and
                               the certified method's defaults (docs/user-guide.md, C++ controller)
    reference_points.json      reference points b_k, conversion matrix C, distances delta, handedness
    network.safetensors        network weights and normalisation (arrays only: loading runs no code)
    lm/{residual,jacobian,lm_step,lm_solve}.casadi   Levenberg-Marquardt functions, casadi serialisation
    lm/cdprkit_lm.c, lm/cdprkit_lm.h                 the same functions as C source (when generated)
    report/report.png, report/report.json           loss curve + test-error histogram, and the numbers

`load_bundle` refuses (BundleError, naming the file) a bundle with a missing, extra, truncated or
changed file, a malformed or edited manifest, or another format version. The checksums detect
corruption and accidental edits; they are not a signature against deliberate forgery.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import BundleError, CdprkitError
from ..fk.cell_bound import CellBound
from ..fk.certified import WIDENING_FACTOR, solve_many
from ..fk.interval import WORKSPACE_SPLIT, fitted_poses
from ..fk.results import DEFAULT_ACCURACY
from ..model.geometry import Geometry
from ..fk.network import NumpyNetwork, load_network
from ..fk.pose_solver import PoseSolver, Tracker
from ..model.reference_points import ReferencePoints
from ..model.rotations import angles_xyz
from ..util.rounding import round_to_nearest
from ..util.hashing import key_of, sha256_file, tree_checksums
from ..util.version import __version__

FORMAT_VERSION = 2  # 2: core.json added
MANIFEST = "manifest.json"
CORE = "core.json"
SELF_HASH = "manifest_sha256"
_BATCH_ONLY = frozenset({"threads", "start_points", "prove_none"})  # options only solve_many has
REQUIRED_FILES = ("geometry.yaml", CORE, "reference_points.json", "network.safetensors", "lm/lm_solve.casadi")
MANIFEST_KEYS = ("format_version", "cdprkit_version", "geometry", "pipeline", "stages", "bounds", "errors", "files", SELF_HASH)


def manifest_self_hash(manifest: dict) -> str:
    return key_of({k: v for k, v in manifest.items() if k != SELF_HASH})


def core_numbers(geometry: Geometry) -> dict:
    """core.json: what the C++ library (cdprkit/cpp/src/bundle.cpp) reads instead of geometry.yaml.

    "geometry" is exactly what `Geometry.sha256` hashes, so the C++ reader checks it against the
    manifest as `load_bundle` checks geometry.yaml; the angles are repeated in radians as the
    solver reads them (degrees and back would not give the same bits)."""
    w = geometry.workspace
    return {
        "format_version": FORMAT_VERSION,
        "geometry": geometry.canonical_numbers(),
        "workspace_radians": {"rotation_min": w.rotation_min.tolist(), "rotation_max": w.rotation_max.tolist()},
        "certified": {"accuracy": DEFAULT_ACCURACY, "fast_proof": True, "widening": WIDENING_FACTOR,
                      "workspace_split": WORKSPACE_SPLIT},
    }


def write_core(folder: Path, geometry: Geometry) -> None:
    (Path(folder) / CORE).write_text(json.dumps(core_numbers(geometry), indent=1) + "\n")


@round_to_nearest
def write_manifest(folder: Path, manifest: dict) -> None:
    manifest = dict(manifest)
    manifest["files"] = tree_checksums(folder, exclude=(MANIFEST,))
    manifest.pop(SELF_HASH, None)
    manifest = json.loads(json.dumps(manifest))  # hash exactly what a reader will get back
    manifest[SELF_HASH] = manifest_self_hash(manifest)
    (Path(folder) / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")


class Prediction(NamedTuple):
    points: np.ndarray       # (N, f, 3) reference-point guess, metres
    position: np.ndarray     # (N, 3) platform position of the least-squares rigid fit
    angles: np.ndarray       # (N, 3) its XYZ angles, radians
    lower: np.ndarray        # (N, f, 3) points - bound: the interval solver's starting box
    upper: np.ndarray        # (N, f, 3) points + bound


@dataclass(frozen=True)
class Bundle:
    path: Path
    manifest: dict
    geometry: Geometry
    reference: ReferencePoints
    network: NumpyNetwork
    bound: np.ndarray                      # (f, 3) half-width of the box around a guess, metres
    cells: CellBound | None = None         # per-cell half-widths (bundles calibrated without cells: None)
    _lm: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.geometry.name

    def predict_points(self, lengths, threads: int = 1) -> np.ndarray:
        """Reference-point positions (N, f, 3), or (f, 3) for one set of lengths (m,).

        Runs the compiled forward pass (the numpy reference is `bundle.network(lengths)`)."""
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape[-1:] != (self.geometry.num_cables,) or lengths.ndim not in (1, 2):
            raise ValueError(f"expected lengths (N, {self.geometry.num_cables}) or ({self.geometry.num_cables},), got {lengths.shape}")
        if lengths.ndim == 1:
            return self.network.predict(lengths[None])[0]
        return self.network.predict(lengths, threads=threads)

    def bound_for(self, points) -> np.ndarray:
        """Half-width (N, f, 3) of the starting box around each guess (N, f, 3): its workspace cell's
        calibrated bound, or the uniform bound (fk/cell_bound.py says what either guarantees)."""
        points = np.asarray(points, dtype=float)
        if self.cells is None:
            return np.broadcast_to(self.bound, points.shape)
        return self.cells.half_widths(points, self.bound)

    def predict(self, lengths) -> Prediction:
        """Network guess: reference points, the pose they imply, and the certified starting box."""
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape[-1] != self.geometry.num_cables:
            raise ValueError(f"expected {self.geometry.num_cables} cable lengths per row, got shape {lengths.shape}")
        points = self.predict_points(lengths)
        position, rotation = fitted_poses(self.reference, points)  # compiled Horn fit, as the solvers'
        position = position.reshape(points.shape[:-2] + (3,))
        rotation = rotation.reshape(points.shape[:-2] + (3, 3))
        half = self.bound_for(points.reshape(-1, *points.shape[-2:])).reshape(points.shape)
        return Prediction(points, position, angles_xyz(rotation), points - half, points + half)

    def lm_function(self, name: str = "lm_solve"):
        """A casadi Function from the bundle: lm_solve(l, x0) -> (x, residual_norm, mu), lm_step, residual, jacobian."""
        if name not in self._lm:
            import casadi as ca

            path = self.path / "lm" / f"{name}.casadi"
            if not path.is_file():
                raise BundleError(f"{path}: no such LM function in the bundle")
            self._lm[name] = ca.Function.load(str(path))
        return self._lm[name]

    def summary(self) -> str:
        return describe_manifest(self.manifest)

    def solve_many(self, lengths, method: str = "certified", **options):
        """Solve lengths (N, m) with one method: `Results` in input order (cdprkit.fk.certified)."""
        return solve_many(self, lengths, method=method, **options)

    @functools.cached_property
    def _pose_solver(self) -> PoseSolver:  # the bundle is immutable: built once, on first use
        return PoseSolver(self.geometry, self.reference, self.network, self.bound, self.cells)

    def tracker(self, max_speed: float, max_angular_speed: float, **options) -> Tracker:
        """A streaming solver: `tracker.solve(lengths, t)` per sample (cdprkit.fk.pose_solver.Tracker).

        max_speed in m/s, max_angular_speed in rad/s; predict=False keeps the box centred on the last
        pose (for comparison); options as for `solve` (tolerance, ...)."""
        return self._pose_solver.tracker(max_speed, max_angular_speed, **options)

    def solve(self, lengths, method: str = "certified", **options):
        """Solve one set of lengths (m,): a `Result` with status, pose, time and certificate figures.

        The certified method runs in one compiled call (cdprkit.fk.pose_solver), for exact lengths
        and with a tolerance (the enclose path); the same result as `solve_many` on one row, which
        runs the other methods, tolerance="auto" and the batch-only options."""
        if not options and method == "certified":  # the controller's call: no option to look at
            return self._pose_solver.solve(lengths)
        if method == "certified" and not isinstance(options.get("tolerance"), str) and \
                not _BATCH_ONLY.intersection(options):
            return self._pose_solver.solve(lengths, **options)
        lengths = np.asarray(lengths, dtype=float)
        if lengths.shape != (self.geometry.num_cables,):
            raise ValueError(f"expected {self.geometry.num_cables} cable lengths, got shape {lengths.shape}")
        return self.solve_many(lengths[None], method=method, threads=1, **options)[0]


def _fail(path: Path, message: str) -> BundleError:
    return BundleError(f"{path}: {message}")


@round_to_nearest
def read_manifest(path) -> dict:
    """The manifest of a bundle folder, checked for format and self-consistency (not the files)."""
    folder = Path(path)
    if not folder.is_dir():
        raise BundleError(f"{folder}: not a bundle folder (no such directory)")
    file = folder / MANIFEST
    if not file.is_file():
        raise _fail(file, "missing: this folder is not a cdprkit bundle, or the manifest was deleted")
    try:
        manifest = json.loads(file.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise _fail(file, f"malformed manifest (truncated or corrupted?): {exc}") from None
    if not isinstance(manifest, dict):
        raise _fail(file, "malformed manifest: expected a JSON object")
    version = manifest.get("format_version")
    if version != FORMAT_VERSION:
        raise _fail(
            file,
            f"bundle format {version!r}, but this cdprkit ({__version__}) reads format {FORMAT_VERSION}; "
            "rebuild the bundle with `cdprkit train` or `cdprkit retrain`",
        )
    missing = [k for k in MANIFEST_KEYS if k not in manifest]
    if missing:
        raise _fail(file, f"malformed manifest: missing {', '.join(missing)}")
    if manifest[SELF_HASH] != manifest_self_hash(manifest):
        raise _fail(file, "manifest checksum mismatch: the manifest was edited or corrupted")
    if not isinstance(manifest["files"], dict):
        raise _fail(file, "malformed manifest: 'files' must map file names to sha256")
    return manifest


def verify_files(folder: Path, manifest: dict) -> None:
    listed = manifest["files"]
    present = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()} - {MANIFEST}
    for name in sorted(listed):
        if name not in present:
            raise _fail(folder / name, "missing: listed in the manifest but not in the bundle")
    for name in sorted(present - set(listed)):
        raise _fail(folder / name, "unexpected file: not listed in the manifest")
    for name in REQUIRED_FILES:
        if name not in listed:
            raise _fail(folder / name, "required bundle file not listed in the manifest")
    for name in sorted(listed):
        if sha256_file(folder / name) != listed[name]:
            raise _fail(folder / name, "checksum mismatch: the file was changed, truncated or corrupted")


@round_to_nearest
def load_bundle(path) -> Bundle:
    """Load a solver bundle after verifying its format version and every file's checksum."""
    folder = Path(path)
    manifest = read_manifest(folder)
    verify_files(folder, manifest)
    try:
        geometry = Geometry.from_yaml(folder / "geometry.yaml")
    except CdprkitError as exc:
        raise _fail(folder / "geometry.yaml", f"invalid geometry: {exc}") from None
    if geometry.sha256 != manifest["geometry"].get("sha256"):
        raise _fail(folder / "geometry.yaml", "its canonical numbers do not match the manifest's geometry sha256")
    try:
        core = json.loads((folder / CORE).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise _fail(folder / CORE, f"malformed (truncated or corrupted?): {exc}") from None
    # The C++ reader's check, with its message: core.json's robot is the manifest's.
    if not isinstance(core, dict) or key_of(core.get("geometry")) != manifest["geometry"].get("sha256"):
        raise _fail(folder / CORE, "its canonical numbers do not match the manifest's geometry sha256")
    if core != json.loads(json.dumps(core_numbers(geometry))):  # what C++ reads = what Python solves with
        raise _fail(folder / CORE, "does not match geometry.yaml; rebuild the bundle with `cdprkit train` or `cdprkit retrain`")
    try:
        reference = ReferencePoints.from_dict(json.loads((folder / "reference_points.json").read_text()))
        network = load_network(folder / "network.safetensors")
    except Exception as exc:  # checksums matched, so this is a writer bug or a hand-made manifest
        raise _fail(folder, f"cannot read the bundle's arrays: {exc}") from None
    bound = np.array(manifest["bounds"]["per_coordinate"], dtype=float)
    if bound.shape != (reference.count, 3) or network.spec.points != reference.count:
        raise _fail(folder / MANIFEST, f"bounds {bound.shape} / network do not match {reference.count} reference points")
    if network.spec.inputs != geometry.num_cables:
        raise _fail(folder / "network.safetensors", f"network takes {network.spec.inputs} lengths, the robot has {geometry.num_cables} cables")
    bound.flags.writeable = False
    cells = None
    if manifest["bounds"].get("cells"):
        try:
            cells = CellBound.from_dict(manifest["bounds"]["cells"])
        except (KeyError, TypeError, ValueError) as exc:
            raise _fail(folder / MANIFEST, f"malformed per-cell bound: {exc}") from None
    return Bundle(folder, manifest, geometry, reference, network, bound, cells)


def _mm(value: float) -> str:
    return f"{value * 1e3:.3f} mm"


def describe_manifest(manifest: dict) -> str:
    """The manifest as a person reads it."""
    g, p, b, e = manifest["geometry"], manifest["pipeline"], manifest["bounds"], manifest["errors"]
    lines = [
        f"bundle      {g['name']} (format {manifest['format_version']}, cdprkit {manifest['cdprkit_version']}, created {manifest.get('created', '?')})",
        f"geometry    {g['num_cables']} cables, {g.get('reference_points', '?')} reference points, sha256 {g['sha256'][:16]}...",
        f"pipeline    {p['name']}" + (f" ({p['description']})" if p.get("description") else ""),
        f"network     {manifest.get('network', {}).get('description', '?')}, {manifest.get('network', {}).get('parameters', '?')} parameters",
        f"training    {manifest.get('training', {}).get('seconds', float('nan')):.1f} s, kept epoch {manifest.get('training', {}).get('best_epoch', '?')}"
        f" of {manifest.get('training', {}).get('epochs_run', '?')}, {p['params']['sample']['train']} training poses",
        f"test set    {e['test_poses']} poses: max {_mm(e['max'])}, mean {_mm(e['mean'])}, 99th percentile {_mm(e['p99'])}",
        f"pose guess  position max {_mm(e['position_max'])}, orientation max {e['orientation_max_deg']:.4f} deg",
        f"bound       ±{_mm(b['max'])} (largest coordinate; max error "
        + (f"x {1 + b['margin']:g}" if b["margin_mode"] == "relative" else f"+ {b['margin']:g} m")
        + f", {b.get('shape', 'per_coordinate').replace('_', ' ')})",
    ]
    if b.get("cells"):
        c = b["cells"]
        lines.append(f"              per cell: {'x'.join(map(str, c['shape']))} cells over the guesses' positions, "
                     f"{c['cells_with_own_bound']} with their own bound (>= {c['min_poses']} test poses); "
                     f"median ±{_mm(c['applied_median'])}, max ±{_mm(c['applied_max'])} over the test poses")
    per = np.array(b["per_coordinate"]) * 1e3
    for k, row in enumerate(per):
        lines.append(f"              point {k + 1}: x ±{row[0]:.3f}  y ±{row[1]:.3f}  z ±{row[2]:.3f} mm")
    lines.append("stages      " + ", ".join(f"{name} {info['key'][:12]}" for name, info in manifest["stages"].items()))
    lines.append(f"files       {len(manifest['files'])} + manifest, all checksummed (sha256)")
    for name in sorted(manifest["files"]):
        lines.append(f"              {name}")
    return "\n".join(lines)
