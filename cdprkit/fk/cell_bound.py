"""A bound that follows the error: the half-width of the box around a guess, per workspace cell.

The network errs most near the workspace's boundary and its ill-conditioned corners; one uniform
half-width makes every guess pay for the worst corner. Here the box of guesses' centroids (the
mean of the f guessed reference points) is cut into a grid, and each cell's half-width is the
largest held-out error among the test poses whose *guess* fell in that cell, with the pipeline's
margin rule. The cell is looked up by the guess because that is all the solver knows.

What this claims: nothing statistical beyond the held-out maximum of each cell (as the uniform
bound claims it for the whole test set). Cells with fewer than the configured number of test poses,
and guesses outside the grid, use the uniform bound. The certificate does not rest on the bound:
a box that holds no pose is proven empty and widened until one does (fk/certified.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CellBound:
    lower: np.ndarray        # (3,) corner of the grid of guess centroids, metres
    upper: np.ndarray        # (3,)
    shape: tuple[int, int, int]
    bound: np.ndarray        # (cells,) half-width per cell, metres; NaN: too few poses, use the uniform bound

    def cell_of(self, points: np.ndarray) -> np.ndarray:
        """Flat cell index of each guess (N, f, 3), -1 outside the grid."""
        centroid = np.asarray(points, dtype=float).mean(axis=1)
        shape = np.array(self.shape)
        span = np.where(self.upper > self.lower, self.upper - self.lower, 1.0)
        scaled = (centroid - self.lower) / span * shape
        inside = np.all((scaled >= 0) & (scaled <= shape), axis=1) & np.all(np.isfinite(scaled), axis=1)
        ijk = np.clip(np.floor(np.where(np.isfinite(scaled), scaled, 0)).astype(int), 0, shape - 1)
        flat = np.ravel_multi_index(ijk.T, self.shape)
        return np.where(inside, flat, -1)

    def half_widths(self, points: np.ndarray, uniform: np.ndarray) -> np.ndarray:
        """Half-width (N, f, 3) of the box around each guess (N, f, 3); `uniform` (f, 3) where a cell has none."""
        cell = self.cell_of(points)
        scalar = np.where(cell >= 0, self.bound[np.maximum(cell, 0)], np.nan)
        uniform = np.broadcast_to(np.asarray(uniform, dtype=float), (len(cell),) + np.shape(uniform))
        # Both are held-out maxima with the margin, over a set that contains the cell's poses: the
        # smaller one is as valid as either.
        return np.where(np.isfinite(scalar)[:, None, None], np.minimum(scalar[:, None, None], uniform), uniform)

    def to_dict(self) -> dict:
        return {
            "lower": self.lower.tolist(), "upper": self.upper.tolist(), "shape": list(self.shape),
            "bound": [None if not np.isfinite(v) else float(v) for v in self.bound],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "CellBound":
        shape = tuple(int(v) for v in data["shape"])
        bound = np.array([np.nan if v is None else float(v) for v in data["bound"]], dtype=float)
        if len(shape) != 3 or min(shape) < 1 or len(bound) != int(np.prod(shape)):
            raise ValueError(f"cell bound: shape {shape} does not match {len(bound)} cells")
        return cls(np.array(data["lower"], dtype=float), np.array(data["upper"], dtype=float), shape, bound)


def calibrate_cells(predicted: np.ndarray, error: np.ndarray, per_axis: int, min_poses: int,
                    widen) -> tuple[CellBound, np.ndarray]:
    """Cell bound from held-out guesses (N, f, 3) and their absolute errors (N, f, 3).

    `widen(max_error)` applies the pipeline's margin rule. Returns the bound and each test pose's
    count of poses in its cell (for the report).
    """
    centroid = predicted.mean(axis=1)
    lower, upper = centroid.min(axis=0), centroid.max(axis=0)
    empty = CellBound(lower, upper, (per_axis,) * 3, np.full(per_axis**3, np.nan))
    cell = empty.cell_of(predicted)
    worst = error.reshape(len(error), -1).max(axis=1)
    counts = np.bincount(cell, minlength=per_axis**3)
    maxima = np.full(per_axis**3, -np.inf)
    np.maximum.at(maxima, cell, worst)
    bound = np.where(counts >= min_poses, widen(maxima), np.nan)
    return CellBound(lower, upper, empty.shape, bound), counts
