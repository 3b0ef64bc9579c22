"""Reference points, the conversion matrix C and the distance equations (paper, equations 3-6).

The interval solver does not search the pose (r, R) but the world positions P_k of f reference
points on the platform: f = 4 non-coplanar points for a spatial platform, f = 3 for a planar one.
Every platform point is an affine combination of them, b_i = sum_k C_ik b_k with sum_k C_ik = 1,
so its world position is sum_k C_ik P_k as well. The unknowns then satisfy

  (4), (5)  || sum_k C_ik P_k - a_i ||^2 = l_i^2        for every cable i,
  (6)       || P_p - P_q ||^2 = delta_pq^2               for every pair p < q,

and, for f = 4, the handedness condition sign(det[P2-P1, P3-P1, P4-P1]) = sign of the same
determinant on the platform, which rules out the mirror image of the tetrahedron that (6)
alone allows. A planar triangle has no mirror image that a rotation cannot reach, so f = 3 needs
no such condition.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry, DEGENERACY_TOL, is_planar


@dataclass(frozen=True)
class ReferencePoints:
    """The chosen reference points of a geometry and everything derived from them."""

    indices: tuple[int, ...]     # for each reference point, the first cable whose platform point it is
    points: np.ndarray           # (f, 3) reference points b_k in the platform frame
    conversion: np.ndarray       # C, (m, f): b_i = sum_k C_ik b_k, rows sum to 1
    distances: np.ndarray        # delta, (f, f) pairwise distances between the reference points
    handedness: int              # sign of det[b2-b1, b3-b1, b4-b1] for f = 4; 0 for a planar set

    @property
    def count(self) -> int:
        return len(self.indices)

    @property
    def pairs(self) -> list[tuple[int, int]]:
        return list(itertools.combinations(range(self.count), 2))

    def to_dict(self) -> dict:
        return {
            "indices": list(self.indices),
            "points": self.points.tolist(),
            "conversion": self.conversion.tolist(),
            "distances": self.distances.tolist(),
            "handedness": self.handedness,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "ReferencePoints":
        """The inverse of `to_dict` (read-only arrays)."""
        arrays = [np.array(data[k], dtype=float) for k in ("points", "conversion", "distances")]
        for a in arrays:
            a.flags.writeable = False
        return cls(tuple(int(i) for i in data["indices"]), *arrays, int(data["handedness"]))


def affine_coordinates(basis: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Coefficients c (sum 1) with point = sum_k c_k basis_k; exact when the point is in their span."""
    system = np.vstack([basis.T, np.ones(len(basis))])
    rhs = np.append(point, 1.0)
    coeffs, *_ = np.linalg.lstsq(system, rhs, rcond=None)
    return coeffs


def conversion_matrix(platform_points: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """C (m, f) expressing every platform point in affine coordinates of the basis points."""
    return np.array([affine_coordinates(basis, b) for b in platform_points])


def _difference_matrix(basis: np.ndarray) -> np.ndarray:
    return (basis[1:] - basis[0]).T  # 3 x (f-1)


def choose_reference_points(geometry: Geometry) -> ReferencePoints:
    """Pick the best-conditioned set of f distinct platform points and derive C, delta, handedness.

    Every set of f distinct platform points is tried (at most a few hundred for real robots).
    A set is usable when its points are affinely independent (smallest singular value of the
    difference matrix above DEGENERACY_TOL of the platform size). Among usable sets the one with
    the smallest ||C||_inf wins: the worst factor by which the reference-point enclosures grow in
    equation (5), so the interval contractors lose the least. Ties go to the set with the larger
    smallest singular value (the better-conditioned pose recovery).
    """
    platform = geometry.platform_points
    f = 3 if is_planar(platform) else 4
    distinct, first = np.unique(platform, axis=0, return_index=True)
    order = np.argsort(first)
    distinct, first = distinct[order], first[order]
    size = max(float(np.ptp(platform, axis=0).max()), 1e-300)
    best_key, best = None, None
    for combo in itertools.combinations(range(len(distinct)), f):
        basis = distinct[list(combo)]
        sigma_min = np.linalg.svd(_difference_matrix(basis), compute_uv=False)[-1]
        if sigma_min <= DEGENERACY_TOL * size:
            continue
        conversion = conversion_matrix(platform, basis)
        key = (round(float(np.abs(conversion).sum(axis=1).max()), 9), -sigma_min)
        if best_key is None or key < best_key:
            best_key, best = key, (combo, basis, conversion)
    if best is None:  # unreachable for a validated geometry (collinear platforms are rejected)
        raise ValueError(f"{geometry.name}: no affinely independent set of {f} platform points")
    combo, basis, conversion = best
    # Snap the rows of the reference points themselves to exact unit vectors.
    for k, index in enumerate(combo):
        conversion[np.all(platform == distinct[index], axis=1)] = np.eye(f)[k]
    distances = np.linalg.norm(basis[:, None, :] - basis[None, :, :], axis=-1)
    handedness = int(np.sign(np.linalg.det(_difference_matrix(basis)))) if f == 4 else 0
    conversion.flags.writeable = basis.flags.writeable = distances.flags.writeable = False
    return ReferencePoints(tuple(int(first[i]) for i in combo), basis, conversion, distances, handedness)


def pose_to_points(reference: ReferencePoints, position, rotation) -> np.ndarray:
    """World positions P_k = r + R b_k of the reference points: (3,), (3,3) -> (f, 3), batched too."""
    position, rotation = np.asarray(position, dtype=float), np.asarray(rotation, dtype=float)
    return position[..., None, :] + np.einsum("...ij,kj->...ki", rotation, reference.points)


def points_to_pose(reference: ReferencePoints, points) -> tuple[np.ndarray, np.ndarray]:
    """Pose (r, R) that best maps the reference points onto world points (f, 3), batched (N, f, 3).

    Exact for points that satisfy the distance equations; otherwise the least-squares rigid fit
    (Kabsch), so it always returns a proper rotation.
    """
    points = np.asarray(points, dtype=float)
    body = reference.points
    body_mean, world_mean = body.mean(axis=0), points.mean(axis=-2)
    cov = (body - body_mean).T @ (points - world_mean[..., None, :])  # (..., 3, 3)
    u, _, vt = np.linalg.svd(cov)
    v, ut = np.swapaxes(vt, -1, -2), np.swapaxes(u, -1, -2)
    # R = V diag(1, 1, d) U^T with d = sign det(V U^T): a proper rotation even for a reflection
    v[..., :, 2] *= np.sign(np.linalg.det(v @ ut))[..., None]
    rotation = v @ ut
    position = world_mean - rotation @ body_mean
    return position, rotation


def distance_residuals(geometry: Geometry, reference: ReferencePoints, points, lengths) -> np.ndarray:
    """Residuals of equations (4)-(6) for world points (..., f, 3) and lengths (..., m): (..., m + pairs)."""
    points, lengths = np.asarray(points, dtype=float), np.asarray(lengths, dtype=float)
    attached = np.einsum("ik,...kj->...ij", reference.conversion, points)
    cables = np.sum((attached - geometry.anchors) ** 2, axis=-1) - lengths**2
    pairs = [
        np.sum((points[..., p, :] - points[..., q, :]) ** 2, axis=-1) - reference.distances[p, q] ** 2
        for p, q in reference.pairs
    ]
    return np.concatenate([cables, np.stack(pairs, axis=-1)], axis=-1)


def orientation_determinant(reference: ReferencePoints, points) -> np.ndarray:
    """handedness * det[P2-P1, P3-P1, P4-P1]: positive for a proper pose (f = 4 only)."""
    points = np.asarray(points, dtype=float)
    if reference.count != 4:
        raise ValueError("the handedness condition applies to 4 reference points only")
    diff = points[..., 1:, :] - points[..., :1, :]
    return reference.handedness * np.linalg.det(np.swapaxes(diff, -1, -2))
