"""Seeded, reproducible pose sampling in a workspace box."""

from __future__ import annotations

import numpy as np

from .geometry import Workspace


def sample_poses(workspace: Workspace, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n poses drawn uniformly: positions (n, 3) in metres and XYZ angles (n, 3) in radians."""
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    rng = np.random.default_rng(seed)
    positions = rng.uniform(workspace.position_min, workspace.position_max, size=(n, 3))
    angles = rng.uniform(workspace.rotation_min, workspace.rotation_max, size=(n, 3))
    return positions, angles
