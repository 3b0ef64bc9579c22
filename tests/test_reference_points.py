"""Reference points, conversion matrix and the distance equations (paper, equations 3-6)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import cdprkit

ROBOTS = ["ipanema3.yaml", "ipanema1.yaml", "cogiro.yaml", "segesta.yaml"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request, geometry_dir):
    geometry = cdprkit.Geometry.from_yaml(geometry_dir / request.param)
    return geometry, cdprkit.choose_reference_points(geometry)


def test_count_follows_the_platform_shape(robot):
    geometry, reference = robot
    assert reference.count == (3 if cdprkit.is_planar(geometry.platform_points) else 4)
    # The reference points are platform points of the cables they name.
    np.testing.assert_array_equal(reference.points, geometry.platform_points[list(reference.indices)])


def test_conversion_reproduces_every_platform_point(robot):
    geometry, reference = robot
    C = reference.conversion
    assert C.shape == (geometry.num_cables, reference.count)
    np.testing.assert_allclose(C.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(C @ reference.points, geometry.platform_points, atol=1e-12)
    for k, index in enumerate(reference.indices):
        np.testing.assert_array_equal(C[index], np.eye(reference.count)[k])


def test_choice_minimises_the_conversion_norm(geometry_dir):
    import itertools

    geometry = cdprkit.Geometry.from_yaml(geometry_dir / "ipanema3.yaml")
    chosen = np.abs(cdprkit.choose_reference_points(geometry).conversion).sum(axis=1).max()
    for combo in itertools.combinations(range(geometry.num_cables), 4):
        basis = geometry.platform_points[list(combo)]
        if abs(np.linalg.det((basis[1:] - basis[0]).T)) < 1e-9:
            continue
        norm = np.abs(cdprkit.model.reference_points.conversion_matrix(geometry.platform_points, basis)).sum(axis=1).max()
        assert chosen <= norm + 1e-9


def test_repeated_points_of_ipanema1_map_to_one_reference_point(geometry_dir):
    geometry = cdprkit.Geometry.from_yaml(geometry_dir / "ipanema1.yaml")
    reference = cdprkit.choose_reference_points(geometry)
    assert reference.handedness == 0 and reference.count == 3
    np.testing.assert_array_equal(reference.conversion[:4], reference.conversion[4:])


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_distance_equations_hold_and_pose_round_trips(robot, seed):
    geometry, reference = robot
    positions, angles = cdprkit.sample_poses(geometry.workspace, 5, seed=seed)
    rotations = cdprkit.rotation_xyz(angles)
    lengths = geometry.inverse_kinematics(positions, rotations)
    points = cdprkit.pose_to_points(reference, positions, rotations)
    residuals = cdprkit.distance_residuals(geometry, reference, points, lengths)
    scale = max(np.max(lengths) ** 2, 1.0)
    assert np.abs(residuals).max() <= 1e-13 * scale
    if reference.count == 4:
        assert (cdprkit.orientation_determinant(reference, points) > 0).all()
    back_position, back_rotation = cdprkit.points_to_pose(reference, points)
    np.testing.assert_allclose(back_position, positions, atol=1e-12)
    np.testing.assert_allclose(back_rotation, rotations, atol=1e-12)
    np.testing.assert_allclose(cdprkit.angles_xyz(back_rotation), angles, atol=1e-11)


def test_mirror_tetrahedron_fits_the_distances_but_fails_handedness(ipanema3):
    reference = cdprkit.choose_reference_points(ipanema3)
    points = cdprkit.pose_to_points(reference, ipanema3.workspace.centre, np.eye(3))
    mirrored = points * np.array([1.0, 1.0, -1.0])
    pairs = np.linalg.norm(mirrored[:, None] - mirrored[None], axis=-1)
    np.testing.assert_allclose(pairs, reference.distances, atol=1e-12)
    assert cdprkit.orientation_determinant(reference, points) > 0
    assert cdprkit.orientation_determinant(reference, mirrored) < 0
