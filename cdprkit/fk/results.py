"""Result types of the forward-kinematics solvers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import _core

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


@dataclass(frozen=True)
class SolveResult:
    status: str
    solutions: tuple[Solution, ...] = ()
    boxes: int = 0
    time_s: float = 0.0
    reason: str = ""
    proofs: int = 0
    method: str = "interval"
    region: np.ndarray | None = field(default=None, repr=False)  # the searched box (3f, 2)

    @property
    def best(self) -> Solution | None:
        """The first proven solution, else the first undecided one, else None."""
        return self.solutions[0] if self.solutions else None

    @property
    def position(self) -> np.ndarray | None:
        return None if self.best is None else self.best.position

    @property
    def rotation(self) -> np.ndarray | None:
        return None if self.best is None else self.best.rotation

    @property
    def certified(self) -> bool:
        return self.status in CERTIFYING_STATUSES
