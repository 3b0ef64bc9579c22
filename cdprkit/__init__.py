"""cdprkit: certified forward kinematics for cable-driven parallel robots."""

from importlib.metadata import PackageNotFoundError, version as _version

from .bundle import Bundle, load_bundle
from .errors import BundleError, CdprkitError, GeometryError, PipelineError
from .geometry import Geometry, Workspace, is_planar
from .reference_points import (
    ReferencePoints,
    choose_reference_points,
    distance_residuals,
    orientation_determinant,
    points_to_pose,
    pose_to_points,
)
from .rotations import angles_xyz, rotation_xyz
from .sampling import sample_poses
from .solvers import Solution, SolveResult, search_box, solve, solve_batch

try:
    __version__ = _version("cdprkit")
except PackageNotFoundError:  # running from a checkout that was never installed
    __version__ = "0+unknown"

__all__ = [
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
    "Solution",
    "SolveResult",
]
