"""The one result type of every solver: `Results` (array-backed, one row per sample) and its scalar
view `Result` (one pose).

Every method (interval, certified, nn-interval, lm, nn) returns these, so a per-sample field is
added here once. Statuses of the interval methods, and which of them certify, are defined in the
compiled core (`cdprkit._core`) and docs/interval.md says what each proves; `lm` adds its own
(`converged`, `not_converged`, see `cdprkit.fk.lm`) and `nn` answers `uncertified`.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields

import numpy as np

import cdprkit._core as _core

# Defined once, in the compiled core (cpp/include/cdprkit/status.hpp).
STATUSES: tuple[str, ...] = _core.STATUS_NAMES
CERTIFYING_STATUSES: tuple[str, ...] = _core.CERTIFYING_STATUSES
DEFAULT_ACCURACY = 1e-5  # metres, as in the paper


@dataclass(frozen=True)
class Solution:
    """One solution box: an enclosure in reference-point coordinates and the pose it stands for."""

    status: str                # "proven" (exists and is unique in `domain`) or "undecided"
    position: np.ndarray       # (3,) platform position at the middle of the box
    rotation: np.ndarray       # (3, 3) platform rotation at the middle of the box
    box: np.ndarray            # (3f, 2) enclosure of the reference points P_1..P_f (rows x, y, z of each)
    position_box: np.ndarray   # (3, 2) enclosure of the platform position
    domain: np.ndarray         # (3f, 2) box in which this is the only solution (proven) / = box (undecided)

    @property
    def proven(self) -> bool:
        return self.status == "proven"

    @property
    def points(self) -> np.ndarray:
        """(f, 3) reference points at the middle of the box."""
        return self.box.mean(axis=1).reshape(-1, 3)

    @property
    def width(self) -> float:
        """Largest width of the box (metres)."""
        return float(np.max(self.box[:, 1] - self.box[:, 0]))


# The methods whose statuses are interval certificates (cdprkit.fk.certified lists every method).
CERTIFYING_METHODS = ("certified", "nn-interval", "interval")


@dataclass(frozen=True)
class Result:
    """One solved sample. `position`/`rotation` are None when there is no pose to report.

    Interval methods fill `boxes`, `position_box` (the certified enclosure of the position) and,
    from `cdprkit.solve`, every solution box in `solutions`; `lm` fills `iterations`.
    """

    status: str
    method: str = "interval"
    position: np.ndarray | None = None          # (3,) best pose: the first proven solution
    rotation: np.ndarray | None = None          # (3, 3)
    position_box: np.ndarray | None = None      # (3, 2) enclosure of the position (interval methods)
    boxes: int | None = None                    # interval methods: boxes processed
    iterations: int | None = None               # lm: iterations
    time_s: float = 0.0
    max_residual: float = math.nan              # largest |l_i(pose) - l_i| over the cables, metres
    reason: str = ""                            # why a status is undecided / invalid_input
    solutions: tuple[Solution, ...] = ()        # every solution box (cdprkit.solve / solve_batch)
    proofs: int | None = None                   # successful Krawczyk proofs (cdprkit.solve)
    region: np.ndarray | None = field(default=None, repr=False)  # the searched box (3f, 2)
    residuals: np.ndarray | None = None          # (m,) least-squares pose's residuals (tolerance path)
    worst_cable: int | None = None               # the cable that fits worst, None without a fit
    angle_box: np.ndarray | None = None          # (3, 2) XYZ angle enclosure, radians (tolerance path)
    injective: bool | None = None                # injectivity proven too (tolerance path)
    tolerance: float | None = None               # the length tolerance used (metres; certified methods)

    @classmethod
    def of(cls, **values) -> "Result":
        """The same Result as Result(**values), built without the frozen dataclass __init__ (one
        guarded setattr per field, about 2 µs): the defaults and `values` through from_state."""
        state = {**_RESULT_DEFAULTS, **values}
        if len(state) != _RESULT_FIELD_COUNT:  # a misspelt or missing (status) field
            raise TypeError(f"Result.of: unknown or missing fields in {sorted(values)}")
        return cls.from_state(state)

    @classmethod
    def from_state(cls, state: dict) -> "Result":
        """The Result whose fields are `state`, a dict of every field by name that becomes the
        result's own: what Result.of builds, without the keyword arguments (about 0.6 µs less).
        Only the count of fields is checked here. The compiled one-pose calls (PoseSolver and
        Tracker solve) make their Result the same way in C++ (bindings.cpp, result_of); test_pose_solver
        compares it field by field with Result(...)."""
        if len(state) != _RESULT_FIELD_COUNT:
            raise TypeError(f"Result.from_state: expected every field, got {sorted(state)}")
        result = object.__new__(cls)
        object.__setattr__(result, "__dict__", state)
        return result

    @property
    def best(self) -> Solution | None:
        """The first proven solution, else the first undecided one, else None."""
        return self.solutions[0] if self.solutions else None

    @property
    def enclosure_width(self) -> float | None:
        """Widest side of the certified position enclosure, metres (None: not an interval method)."""
        if self.method not in CERTIFYING_METHODS:
            return None
        if self.position_box is None:
            return math.nan
        return float(np.max(self.position_box[:, 1] - self.position_box[:, 0]))

    @property
    def certified(self) -> bool:
        return self.method in CERTIFYING_METHODS and self.status in CERTIFYING_STATUSES


_RESULT_DEFAULTS = {f.name: f.default for f in fields(Result) if f.default is not MISSING}
_RESULT_FIELD_COUNT = len(fields(Result))


# What the earlier releases called the two scalar results; the same type now.
SolveResult = PoseResult = Result


@dataclass(frozen=True)
class Results:
    """Results of many samples, arrays in input order (NaN where a sample has no pose)."""

    method: str
    status: np.ndarray                     # (N,) str (object array)
    position: np.ndarray                   # (N, 3)
    rotation: np.ndarray                   # (N, 3, 3)
    time_s: np.ndarray                     # (N,) per pose, the network's share included
    max_residual: np.ndarray               # (N,)
    reason: np.ndarray                     # (N,) str (object array), "" when nothing to say
    position_box: np.ndarray | None = None  # (N, 3, 2), interval methods
    boxes: np.ndarray | None = None        # (N,) int, interval methods
    iterations: np.ndarray | None = None   # (N,) int, lm
    network_time_s: float = 0.0            # the network's share of each time_s (its batch time / batch size)
    solutions: tuple | None = None         # per sample, the tuple of Solution (cdprkit.solve_batch)
    proofs: np.ndarray | None = None       # (N,) int (cdprkit.solve_batch)
    regions: np.ndarray | None = None      # (N, 3f, 2) searched boxes (cdprkit.solve_batch)
    # With a length tolerance (certified's enclose path, docs/interval.md): the least-squares pose's
    # per-cable residuals (N, m; fitted length minus measured, metres; NaN without a fit), the cable
    # that fits worst (N,; -1 without a fit), the XYZ angle enclosure (N, 3, 2; radians) and whether
    # injectivity was proven too (N,); `tolerance` is the one used (metres).
    residuals: np.ndarray | None = None
    worst_cable: np.ndarray | None = None
    angle_box: np.ndarray | None = None
    injective: np.ndarray | None = None
    tolerance: float | None = None

    def __len__(self) -> int:
        return len(self.status)

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    def __getitem__(self, k: int) -> Result:
        if not -len(self) <= k < len(self):
            raise IndexError(f"sample {k} of {len(self)}")
        has_pose = bool(np.all(np.isfinite(self.position[k])))
        pick = lambda a, cast: None if a is None else cast(a[k])  # noqa: E731
        return Result(
            method=self.method,
            status=str(self.status[k]),
            position=self.position[k].copy() if has_pose else None,
            rotation=self.rotation[k].copy() if has_pose else None,
            position_box=None if self.position_box is None or not has_pose else self.position_box[k].copy(),
            boxes=pick(self.boxes, int),
            iterations=pick(self.iterations, int),
            time_s=float(self.time_s[k]),
            max_residual=float(self.max_residual[k]),
            reason=str(self.reason[k]),
            solutions=() if self.solutions is None else self.solutions[k],
            proofs=pick(self.proofs, int),
            region=None if self.regions is None else self.regions[k],
            residuals=None if self.residuals is None or np.isnan(self.residuals[k]).all() else self.residuals[k].copy(),
            worst_cable=None if self.worst_cable is None or self.worst_cable[k] < 0 else int(self.worst_cable[k]),
            angle_box=None if self.angle_box is None or np.isnan(self.angle_box[k]).all() else self.angle_box[k].copy(),
            injective=pick(self.injective, bool),
            tolerance=self.tolerance,
        )

    @property
    def enclosure_width(self) -> np.ndarray | None:
        """(N,) widest side of each certified position enclosure, metres (interval methods)."""
        if self.position_box is None:
            return None
        return np.max(self.position_box[:, :, 1] - self.position_box[:, :, 0], axis=1)

    @property
    def certified(self) -> np.ndarray:
        """(N,) bool: the sample's status is a proven fact."""
        if self.method not in CERTIFYING_METHODS:
            return np.zeros(len(self), dtype=bool)
        return np.isin(self.status.astype(str), CERTIFYING_STATUSES)

    def counts(self) -> dict[str, int]:
        names, counts = np.unique(self.status.astype(str), return_counts=True)
        return {str(n): int(c) for n, c in zip(names, counts)}

    @staticmethod
    def interleave(parts: list[tuple[np.ndarray, "Results"]], n: int) -> "Results":
        """One Results of n rows from parts (rows, results) that cover 0..n-1 between them."""
        first = parts[0][1]
        merged = {}
        for name, value in first._fields():
            if not isinstance(value, (np.ndarray, tuple)):
                merged[name] = value
                continue
            if isinstance(value, tuple):
                rows = [None] * n
                for index, part in parts:
                    for i, item in zip(index, getattr(part, name)):
                        rows[i] = item
                merged[name] = tuple(rows)
                continue
            out = np.empty((n,) + value.shape[1:], dtype=value.dtype)
            for index, part in parts:
                out[index] = getattr(part, name)
            merged[name] = out
        return Results(**merged)

    def _fields(self):
        return ((name, getattr(self, name)) for name in self.__dataclass_fields__)


def empty_results(method: str, n: int, interval: bool = False, iterations: bool = False, m: int = 0) -> dict:
    """Arrays for n samples, filled as 'invalid_input' with no pose: what a solver then fills in.
    m: the number of cables, for the tolerance path's per-cable fields (interval methods)."""
    return dict(
        method=method,
        status=np.full(n, "invalid_input", dtype=object),
        position=np.full((n, 3), np.nan),
        rotation=np.full((n, 3, 3), np.nan),
        time_s=np.zeros(n),
        max_residual=np.full(n, np.nan),
        reason=np.full(n, "", dtype=object),
        position_box=np.full((n, 3, 2), np.nan) if interval else None,
        boxes=np.zeros(n, dtype=int) if interval else None,
        iterations=np.zeros(n, dtype=int) if iterations else None,
        residuals=np.full((n, m), np.nan) if interval and m else None,
        worst_cable=np.full(n, -1, dtype=int) if interval and m else None,
        angle_box=np.full((n, 3, 2), np.nan) if interval and m else None,
        injective=np.zeros(n, dtype=bool) if interval and m else None,
    )


def max_residuals(geometry, position: np.ndarray, rotation: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(N,) largest |l_i(pose) - l_i| over the cables; NaN where there is no pose."""
    out = np.full(len(lengths), np.nan)
    ok = np.all(np.isfinite(position), axis=1)
    if ok.any():
        out[ok] = np.max(np.abs(geometry.inverse_kinematics(position[ok], rotation[ok]) - lengths[ok]), axis=1)
    return out
