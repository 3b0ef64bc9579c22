"""cdprkit: certified forward kinematics for cable-driven parallel robots."""

from .util.version import __version__
from .bundle import Bundle, load_bundle
from .errors import BundleError, CdprkitError, GeometryError, PipelineError
from .model.geometry import Geometry, Workspace, is_planar
from .model.reference_points import (
    ReferencePoints,
    choose_reference_points,
    distance_residuals,
    orientation_determinant,
    points_to_pose,
    pose_to_points,
)
from .model.rotations import angles_xyz, rotation_xyz
from .model.sampling import sample_poses
from .fk import Result, Results, Solution, SolveResult, search_box, solve, solve_batch

__all__ = [
    "__version__",
    "Bundle",
    "BundleError",
    "PipelineError",
    "load_bundle",
    "CdprkitError",
    "Geometry",
    "GeometryError",
    "ReferencePoints",
    "Workspace",
    "angles_xyz",
    "choose_reference_points",
    "distance_residuals",
    "is_planar",
    "orientation_determinant",
    "points_to_pose",
    "pose_to_points",
    "rotation_xyz",
    "sample_poses",
    "search_box",
    "solve",
    "solve_batch",
    "Result",
    "Results",
    "Solution",
    "SolveResult",
]
