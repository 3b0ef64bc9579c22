"""cdprkit: certified forward kinematics for cable-driven parallel robots."""

from pathlib import Path as _Path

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



def cmake_dir() -> str:
    """The folder of the installed CMake package (cdprkitConfig.cmake) for C++ controllers: put it on
    CMAKE_PREFIX_PATH (or pass it as cdprkit_DIR), then find_package(cdprkit CONFIG REQUIRED) and link
    cdprkit::cdprkit. See docs/user-guide.md, "From a C++ controller"."""
    return str(_Path(__file__).resolve().parent / "lib" / "cmake" / "cdprkit")


__all__ = [
    "__version__",
    "cmake_dir",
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
