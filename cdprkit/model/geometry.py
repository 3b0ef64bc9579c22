"""The robot model: anchors, platform points and workspace, read from a YAML description.

`Geometry` is immutable (its arrays are read-only); algorithms take it as their first argument and
keep any per-solve scratch data to themselves.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import cdprkit._core as _core
from ..errors import GeometryError
from ..util.rounding import nearest_rounding, round_to_nearest
from .yamlfile import Reporter, YamlFileError, parse_with_lines, read_text
from .rotations import rotation_xyz

NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9_-]*$")
MIN_CABLES = 6
TOP_KEYS = {"name", "description", "source", "frame", "cables", "workspace", "cable_length_tolerance"}
CABLE_KEYS = {"name", "anchor", "platform"}
WORKSPACE_KEYS = {"position_min", "position_max", "rotation_min_deg", "rotation_max_deg"}
# Relative size (to the platform's extent) under which points count as coincident / collinear.
DEGENERACY_TOL = 1e-9


def _readonly(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class Workspace:
    """Box of platform positions (metres) and XYZ angles (stored in radians)."""

    position_min: np.ndarray
    position_max: np.ndarray
    rotation_min: np.ndarray
    rotation_max: np.ndarray

    def __post_init__(self):
        for name in ("position_min", "position_max", "rotation_min", "rotation_max"):
            object.__setattr__(self, name, _readonly(getattr(self, name)))

    @classmethod
    def from_degrees(cls, position_min, position_max, rotation_min_deg, rotation_max_deg) -> "Workspace":
        return cls(position_min, position_max, np.radians(rotation_min_deg), np.radians(rotation_max_deg))

    @property
    def rotation_min_deg(self) -> np.ndarray:
        return np.degrees(self.rotation_min)

    @property
    def rotation_max_deg(self) -> np.ndarray:
        return np.degrees(self.rotation_max)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.position_min + self.position_max)

    def centred_box(self, size, max_angle_deg) -> "Workspace":
        """A sub-region of the given position size (metres) and ±max_angle_deg, at the centre."""
        half = 0.5 * np.asarray(size, dtype=float)
        angle = np.radians(np.broadcast_to(np.asarray(max_angle_deg, dtype=float), (3,)))
        return Workspace(self.centre - half, self.centre + half, -angle, angle)

    def scaled(self, position_fractions, angle_fraction) -> "Workspace":
        """The box at the same centre with each position span and each angle range times its fraction."""
        fractions = np.broadcast_to(np.asarray(position_fractions, dtype=float), (3,))
        half = 0.5 * (self.position_max - self.position_min) * fractions
        mid_angle = 0.5 * (self.rotation_max + self.rotation_min)
        half_angle = 0.5 * (self.rotation_max - self.rotation_min) * float(angle_fraction)
        return Workspace(self.centre - half, self.centre + half, mid_angle - half_angle, mid_angle + half_angle)

    def contains(self, position, angles, tol: float = 0.0) -> np.ndarray:
        """Whether poses (..., 3), (..., 3) lie in the box (angles in radians)."""
        position, angles = np.asarray(position), np.asarray(angles)
        inside = np.all((position >= self.position_min - tol) & (position <= self.position_max + tol), axis=-1)
        return inside & np.all((angles >= self.rotation_min - tol) & (angles <= self.rotation_max + tol), axis=-1)

    def to_dict(self) -> dict:
        return {
            "position_min": self.position_min.tolist(),
            "position_max": self.position_max.tolist(),
            "rotation_min_deg": self.rotation_min_deg.tolist(),
            "rotation_max_deg": self.rotation_max_deg.tolist(),
        }


@dataclass(frozen=True)
class Geometry:
    """A cable robot with point anchors: cable i runs from anchor a_i to r + R b_i."""

    name: str
    anchors: np.ndarray
    platform_points: np.ndarray
    workspace: Workspace
    cable_names: tuple[str, ...] = ()
    frame: str = "world"
    cable_length_tolerance: float = 0.0
    description: str = ""
    source: str = ""
    path: Path | None = field(default=None, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "anchors", _readonly(self.anchors))
        object.__setattr__(self, "platform_points", _readonly(self.platform_points))
        if not self.cable_names:
            object.__setattr__(self, "cable_names", tuple(f"cable_{i + 1}" for i in range(len(self.anchors))))
        object.__setattr__(self, "cable_names", tuple(self.cable_names))
        problems = _physical_problems(self)
        if problems:
            where = str(self.path) if self.path else f"geometry {self.name!r}"
            raise _PhysicalProblems([f"{where}: {f}: {m}" for f, m in problems], problems)

    # --- construction -------------------------------------------------------------------------
    @classmethod
    def from_yaml(cls, path) -> "Geometry":
        """Read and validate a robot description; raises GeometryError naming each problem."""
        path = Path(path)
        try:
            text = read_text(path)
        except YamlFileError as exc:
            raise GeometryError([str(exc)]) from None
        return cls.from_yaml_text(text, path)

    @classmethod
    @round_to_nearest
    def from_yaml_text(cls, text: str, path="<string>") -> "Geometry":
        path = Path(path)
        try:
            data, lines = parse_with_lines(text, path)
        except YamlFileError as exc:
            raise GeometryError([str(exc)]) from None
        report = Reporter(path, lines)
        fields = _parse(data, report)
        try:
            return cls(**fields, path=path)
        except _PhysicalProblems as exc:  # same problems, now with their YAML lines
            for field_path, message in exc.located:
                report(field_path, message)
            raise GeometryError(report.problems) from None

    # --- properties ---------------------------------------------------------------------------
    @property
    def num_cables(self) -> int:
        return len(self.anchors)

    def to_dict(self) -> dict:
        """The description as plain data (what `from_yaml` reads)."""
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "frame": self.frame,
            "cables": [
                {"name": n, "anchor": a.tolist(), "platform": b.tolist()}
                for n, a, b in zip(self.cable_names, self.anchors, self.platform_points)
            ],
            "workspace": self.workspace.to_dict(),
            "cable_length_tolerance": self.cable_length_tolerance,
        }

    def canonical_numbers(self) -> dict:
        """Exactly the numbers (and names) the algorithms read; comments and citations excluded."""
        data = self.to_dict()
        del data["description"], data["source"]
        return data

    @functools.cached_property  # the geometry is frozen; solvers look their caches up by it per call
    def sha256(self) -> str:
        """Content hash of the canonical numbers: the key of everything computed from this robot."""
        with nearest_rounding():
            text = json.dumps(self.canonical_numbers(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    # --- kinematics ---------------------------------------------------------------------------
    def inverse_kinematics(self, position, rotation) -> np.ndarray:
        """Cable lengths l_i = ||a_i - r - R b_i||: (3,), (3,3) -> (m,); (N,3), (N,3,3) -> (N,m)."""
        position = np.asarray(position, dtype=float)
        rotation = np.asarray(rotation, dtype=float)
        single = position.ndim == 1
        positions = np.ascontiguousarray(position.reshape(-1, 3) if position.shape[-1:] == (3,) else position)
        rotations = np.ascontiguousarray(rotation.reshape(-1, 3, 3) if rotation.shape[-2:] == (3, 3) else rotation)
        if (single and (position.shape != (3,) or rotation.shape != (3, 3))) or (
            not single and (position.ndim != 2 or rotation.shape != (len(position), 3, 3))
        ):
            raise ValueError(
                f"expected position (3,) with rotation (3, 3), or (N, 3) with (N, 3, 3); "
                f"got {position.shape} and {rotation.shape}"
            )
        lengths = _core.inverse_kinematics(self.anchors, self.platform_points, positions, rotations)
        return lengths[0] if single else lengths

    def inverse_kinematics_xyz(self, position, angles) -> np.ndarray:
        """As `inverse_kinematics`, with XYZ angles in radians instead of a rotation matrix."""
        return self.inverse_kinematics(position, rotation_xyz(angles))

    def summary(self) -> str:
        ws = self.workspace
        fmt = lambda v: "[" + ", ".join(f"{x:.4g}" for x in v) + "]"  # noqa: E731
        lines = [
            f"{self.name}: {self.num_cables} cables, frame '{self.frame}'",
            f"  position  {fmt(ws.position_min)} .. {fmt(ws.position_max)} m",
            f"  rotation  {fmt(ws.rotation_min_deg)} .. {fmt(ws.rotation_max_deg)} deg (XYZ)",
            f"  platform  {len(np.unique(self.platform_points, axis=0))} distinct points, "
            f"{'planar' if is_planar(self.platform_points) else 'spatial'}",
            f"  length tolerance {self.cable_length_tolerance:g} m",
        ]
        if self.source:
            lines.append(f"  source    {self.source}")
        return "\n".join(lines)


def is_planar(points) -> bool:
    """True when all points lie in one plane (to DEGENERACY_TOL relative to their extent)."""
    return _rank(points) < 3


def _rank(points) -> int:
    points = np.asarray(points, dtype=float)
    centred = points - points.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    scale = max(singular[0], np.max(np.abs(points)), 1e-300)
    return int(np.sum(singular > DEGENERACY_TOL * scale))


class _PhysicalProblems(GeometryError):
    def __init__(self, problems: list[str], located: list[tuple[str, str]]):
        super().__init__(problems)
        self.located = located


def _physical_problems(geometry: Geometry) -> list[tuple[str, str]]:
    """(field path, message) for each physical impossibility; holds however the Geometry was built."""
    a, b = geometry.anchors, geometry.platform_points
    if a.ndim != 2 or a.shape[1:] != (3,) or b.shape != a.shape:
        return [("cables", f"anchors and platform points must both be (m, 3), got {a.shape} and {b.shape}")]
    problems = []
    if len(a) < MIN_CABLES:
        problems.append(("cables", f"{len(a)} cables given, at least {MIN_CABLES} are needed for a 6-DOF platform"))
    if len(geometry.cable_names) != len(a):
        problems.append(("cables", f"{len(geometry.cable_names)} names for {len(a)} cables"))
    elif len(set(geometry.cable_names)) != len(a):
        problems.append(("cables", "cable names must be unique"))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return problems + [("cables", "anchors and platform points must be finite")]
    # Cables may share an anchor (NIST RoboCrane: two cables leave each winch point) or a platform
    # point (IPAnema 1), not both: two such cables are one cable counted twice.
    anchor_scale = max(float(np.max(np.abs(a))), 1e-300)
    platform_scale = max(float(np.max(np.abs(b))), 1e-300)
    names = geometry.cable_names if len(geometry.cable_names) == len(a) else tuple(f"cable_{i + 1}" for i in range(len(a)))
    same_anchor = np.linalg.norm(a[:, None] - a[None], axis=-1) <= DEGENERACY_TOL * anchor_scale
    same_platform = np.linalg.norm(b[:, None] - b[None], axis=-1) <= DEGENERACY_TOL * platform_scale
    for i, j in zip(*np.nonzero(np.tril(same_anchor & same_platform, -1))):
        problems.append((f"cables[{i}]", f"cable {names[i]!r} repeats cable {names[j]!r} (cables[{j}]): "
                                         f"same anchor {a[j].tolist()} and same platform point {b[j].tolist()}"))
    if len(a) >= 2 and _rank(a) < 2:
        problems.append(("cables", "all anchors are collinear: the rotation about their common line is undetermined"))
    if len(b) >= 2 and _rank(b) < 2:
        problems.append(("cables", "all platform points are collinear: the rotation about their common line is undetermined"))
    ws = geometry.workspace
    for key, lo, hi in (("position", ws.position_min, ws.position_max), ("rotation", ws.rotation_min, ws.rotation_max)):
        for axis in range(3):
            if not lo[axis] <= hi[axis]:
                problems.append((f"workspace.{key}_min[{axis}]", f"greater than {key}_max[{axis}]"))
    if not (math.isfinite(geometry.cable_length_tolerance) and geometry.cable_length_tolerance >= 0):
        problems.append(("cable_length_tolerance", "must be a finite number >= 0"))
    return problems


# --- YAML parsing -----------------------------------------------------------------------------

def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _vector(data, key: str, path: str, report) -> list[float] | None:
    if key not in data:
        report(path, f"missing required key '{key.split('.')[-1]}'")
        return None
    value = data[key]
    where = f"{path}.{key}" if path else key
    if not isinstance(value, list) or len(value) != 3:
        got = f"{len(value)} values" if isinstance(value, list) else type(value).__name__
        report(where, f"expected a list of 3 numbers [x, y, z], got {got}")
        return None
    if not all(_is_number(v) for v in value):
        report(where, f"expected numbers, got {value!r}")
        return None
    if not all(math.isfinite(v) for v in value):
        report(where, f"NaN or infinite value in {value!r}")
        return None
    return [float(v) for v in value]


def _check_keys(data: dict, allowed: set, path: str, report) -> None:
    for key in data:
        if key not in allowed:
            report(f"{path}.{key}" if path else str(key), f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _parse(data, report: Reporter) -> dict:
    """Turn loaded YAML into Geometry fields, or raise GeometryError listing every problem."""
    if not isinstance(data, dict):
        report("", "expected a mapping with keys name, cables, workspace")
        raise GeometryError(report.problems)
    _check_keys(data, TOP_KEYS, "", report)
    fields: dict = {}

    name = data.get("name")
    if name is None:
        report("", "missing required key 'name'")
    elif not isinstance(name, str) or not NAME_PATTERN.match(name):
        report("name", f"{name!r} must be lowercase letters, digits, '-' and '_' (starting with a letter or digit)")
    fields["name"] = name
    for key in ("description", "source", "frame"):
        if key in data:
            if not isinstance(data[key], str) or (key == "frame" and not data[key].strip()):
                report(key, "expected a non-empty string" if key == "frame" else "expected a string")
            else:
                fields[key] = data[key].strip()

    tolerance = data.get("cable_length_tolerance", 0.0)
    if not _is_number(tolerance) or not math.isfinite(tolerance) or tolerance < 0:
        report("cable_length_tolerance", f"expected a finite number >= 0 (metres), got {tolerance!r}")
    else:
        fields["cable_length_tolerance"] = float(tolerance)

    cables = data.get("cables")
    anchors, platform, names = [], [], []
    if cables is None:
        report("", "missing required key 'cables'")
    elif not isinstance(cables, list):
        report("cables", "expected a list of cables")
    else:
        if len(cables) < MIN_CABLES:
            report("cables", f"{len(cables)} cables given, at least {MIN_CABLES} are needed for a 6-DOF platform")
        for i, cable in enumerate(cables):
            where = f"cables[{i}]"
            if not isinstance(cable, dict):
                report(where, "expected a mapping with keys anchor, platform (and optional name)")
                continue
            _check_keys(cable, CABLE_KEYS, where, report)
            cable_name = cable.get("name", f"cable_{i + 1}")
            if not isinstance(cable_name, str) or not cable_name.strip():
                report(f"{where}.name", f"expected a non-empty string, got {cable_name!r}")
            elif cable_name in names:
                report(f"{where}.name", f"duplicate cable name {cable_name!r} (also cables[{names.index(cable_name)}])")
            names.append(cable_name)
            anchors.append(_vector(cable, "anchor", where, report))
            platform.append(_vector(cable, "platform", where, report))

    workspace = data.get("workspace")
    bounds = {}
    if workspace is None:
        report("", "missing required key 'workspace'")
    elif not isinstance(workspace, dict):
        report("workspace", "expected a mapping with position_min, position_max, rotation_min_deg, rotation_max_deg")
    else:
        _check_keys(workspace, WORKSPACE_KEYS, "workspace", report)
        for key in sorted(WORKSPACE_KEYS):
            bounds[key] = _vector(workspace, key, "workspace", report)
        for kind in ("position", "rotation"):
            lo_key, hi_key = (f"{kind}_min", f"{kind}_max") if kind == "position" else ("rotation_min_deg", "rotation_max_deg")
            lo, hi = bounds.get(lo_key), bounds.get(hi_key)
            if lo and hi:
                for axis in range(3):
                    if lo[axis] > hi[axis]:
                        report(f"workspace.{lo_key}[{axis}]", f"{lo[axis]:g} is greater than {hi_key}[{axis}] = {hi[axis]:g}")
        for key in ("rotation_min_deg", "rotation_max_deg"):
            angles = bounds.get(key)
            if angles and not all(-180 <= v <= 180 for v in angles):
                report(f"workspace.{key}", f"angles must lie in [-180, 180] degrees, got {angles}")
            # XYZ angles are singular where the middle angle reaches +-90 degrees (gimbal lock).
            if angles and not -90 < angles[1] < 90:
                report(f"workspace.{key}[1]", f"the middle XYZ angle must lie strictly inside (-90, 90) degrees, got {angles[1]:g}")

    if report.problems:
        raise GeometryError(report.problems)
    fields.update(
        anchors=anchors,
        platform_points=platform,
        cable_names=tuple(names),
        workspace=Workspace.from_degrees(
            bounds["position_min"], bounds["position_max"], bounds["rotation_min_deg"], bounds["rotation_max_deg"]
        ),
    )
    return fields
