"""How well a design's cable lengths determine the pose: the IK Jacobian and its smallest singular value.

Near a pose where the Jacobian ∂l/∂pose loses rank, small length changes move the platform far:
every solver, certified or not, slows down there and the network's guess is least accurate. The
rotation columns are divided by the platform radius so that both halves are dimensionless (a
rotation of 1/radius rad moves the platform points about as far as 1 m of translation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Geometry, Workspace
from .rotations import rotation_xyz
from .sampling import sample_poses

ILL_CONDITIONED = 0.05   # below this smallest singular value a pose counts as ill-conditioned
PERCENTILES = (0, 1, 5, 50)


def platform_radius(geometry: Geometry) -> float:
    """Largest distance of a platform point from the platform points' centroid, metres."""
    b = geometry.platform_points
    return float(np.max(np.linalg.norm(b - b.mean(axis=0), axis=1)))


def _axis_rotations(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rx(a), Ry(b), Rz(c) for angles (N, 3)."""
    n = len(angles)
    out = []
    for axis in range(3):
        c, s = np.cos(angles[:, axis]), np.sin(angles[:, axis])
        m = np.zeros((n, 3, 3))
        i, j = (axis + 1) % 3, (axis + 2) % 3  # cyclic, so every R_k(θ) is a right-handed rotation
        m[:, axis, axis] = 1.0
        m[:, i, i], m[:, j, j] = c, c
        m[:, i, j], m[:, j, i] = -s, s
        out.append(m)
    return tuple(out)


_GENERATORS = np.array([  # skew matrices K_k with d/dθ R_k(θ) = R_k(θ) K_k
    [[0, 0, 0], [0, 0, -1], [0, 1, 0]],
    [[0, 0, 1], [0, 0, 0], [-1, 0, 0]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 0]],
], dtype=float)


def ik_jacobian(geometry: Geometry, positions, angles, scaled: bool = True) -> np.ndarray:
    """∂l/∂(r, XYZ angles), (N, m, 6), for poses (N, 3) positions and (N, 3) angles in radians.

    With `scaled`, the three angle columns are divided by `platform_radius(geometry)`.
    """
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    angles = np.atleast_2d(np.asarray(angles, dtype=float))
    rx, ry, rz = _axis_rotations(angles)
    rotation = rx @ ry @ rz
    derivatives = np.stack([
        rx @ _GENERATORS[0] @ ry @ rz,
        rx @ ry @ _GENERATORS[1] @ rz,
        rotation @ _GENERATORS[2],
    ], axis=1)                                                        # (N, 3 angles, 3, 3)
    b = geometry.platform_points
    world = positions[:, None, :] + np.einsum("nij,mj->nmi", rotation, b)   # (N, m, 3)
    offset = world - geometry.anchors[None]
    unit = offset / np.linalg.norm(offset, axis=-1, keepdims=True)
    rotational = np.einsum("nmi,nkij,mj->nmk", unit, derivatives, b)          # (N, m, 3)
    if scaled:
        rotational = rotational / max(platform_radius(geometry), 1e-300)
    return np.concatenate([unit, rotational], axis=-1)


def smallest_singular_value(geometry: Geometry, positions, angles) -> np.ndarray:
    """σ_min of the scaled IK Jacobian at each pose, (N,)."""
    return np.linalg.svd(ik_jacobian(geometry, positions, angles), compute_uv=False)[:, -1]


@dataclass(frozen=True)
class Conditioning:
    """σ_min of the scaled IK Jacobian over sampled workspace poses."""

    poses: int
    percentiles: dict[int, float]        # percentile -> σ_min
    threshold: float
    ill_fraction: float                  # share of the poses with σ_min < threshold
    worst_position: np.ndarray           # the pose with the smallest σ_min
    worst_angles_deg: np.ndarray
    ill_box: tuple[np.ndarray, np.ndarray] | None  # bounding box of the ill-conditioned positions

    @property
    def minimum(self) -> float:
        return self.percentiles[0]

    def describe(self) -> str:
        """One line: the percentiles."""
        return "conditioning: smallest singular value of dl/dpose (rotation / platform radius) over " \
               f"{self.poses} workspace poses: " + ", ".join(
                   ("min" if p == 0 else "median" if p == 50 else f"p{p}") + f" {v:.3g}" for p, v in self.percentiles.items())

    def warning(self) -> str | None:
        """Where the workspace is ill-conditioned, or None when no sampled pose is."""
        if self.ill_box is None:
            return None
        fmt = lambda v: "[" + ", ".join(f"{x:.3g}" for x in v) + "]"  # noqa: E731
        lo, hi = self.ill_box
        return (f"{100 * self.ill_fraction:.2g} % of the workspace poses are ill-conditioned (below {self.threshold:g}), "
                f"at positions within {fmt(lo)} .. {fmt(hi)} m; the worst, {self.minimum:.2g}, at {fmt(self.worst_position)} m, "
                f"{fmt(self.worst_angles_deg)} deg. Solvers are slower and network guesses less accurate there.")


def workspace_conditioning(geometry: Geometry, poses: int = 20_000, seed: int = 0,
                           workspace: Workspace | None = None, threshold: float = ILL_CONDITIONED) -> Conditioning:
    """σ_min over `poses` seeded uniform poses of the workspace (or `workspace`)."""
    positions, angles = sample_poses(workspace or geometry.workspace, poses, seed)
    sigma = smallest_singular_value(geometry, positions, angles)
    ill = sigma < threshold
    worst = int(np.argmin(sigma))
    box = (positions[ill].min(axis=0), positions[ill].max(axis=0)) if ill.any() else None
    return Conditioning(
        poses=poses,
        percentiles={p: float(np.percentile(sigma, p)) for p in PERCENTILES},
        threshold=threshold,
        ill_fraction=float(ill.mean()),
        worst_position=positions[worst],
        worst_angles_deg=np.degrees(angles[worst]),
        ill_box=box,
    )
