"""XYZ angles (R = Rx(a) Ry(b) Rz(c), as CASPR and WireX use) and their conversions."""

from __future__ import annotations

import numpy as np


def rotation_xyz(angles) -> np.ndarray:
    """Rotation matrices for XYZ angles in radians, shape (..., 3) -> (..., 3, 3)."""
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1:] != (3,):
        raise ValueError(f"angles must have shape (..., 3), got {angles.shape}")
    ca, cb, cc = np.cos(angles[..., 0]), np.cos(angles[..., 1]), np.cos(angles[..., 2])
    sa, sb, sc = np.sin(angles[..., 0]), np.sin(angles[..., 1]), np.sin(angles[..., 2])
    R = np.empty(angles.shape[:-1] + (3, 3))
    # Product Rx(a) @ Ry(b) @ Rz(c), written out.
    R[..., 0, 0] = cb * cc
    R[..., 0, 1] = -cb * sc
    R[..., 0, 2] = sb
    R[..., 1, 0] = ca * sc + sa * sb * cc
    R[..., 1, 1] = ca * cc - sa * sb * sc
    R[..., 1, 2] = -sa * cb
    R[..., 2, 0] = sa * sc - ca * sb * cc
    R[..., 2, 1] = sa * cc + ca * sb * sc
    R[..., 2, 2] = ca * cb
    return R


def angles_xyz(rotation) -> np.ndarray:
    """XYZ angles in radians of rotation matrices, shape (..., 3, 3) -> (..., 3).

    The middle angle is in [-pi/2, pi/2]; the others in (-pi, pi].
    """
    R = np.asarray(rotation, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"rotation must have shape (..., 3, 3), got {R.shape}")
    a = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    b = np.arctan2(R[..., 0, 2], np.hypot(R[..., 0, 0], R[..., 0, 1]))
    c = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return np.stack([a, b, c], axis=-1)
