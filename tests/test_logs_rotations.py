"""Quaternions <-> rotation matrices."""

import numpy as np
import pytest

from cdprkit.model.rotations import quaternion_from_rotation, rotation_from_quaternion, rotation_xyz


def test_round_trip_on_random_rotations():
    R = rotation_xyz(np.random.default_rng(0).uniform(-np.pi, np.pi, (2000, 3)))
    q = quaternion_from_rotation(R)
    assert q.shape == (2000, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-15)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(rotation_from_quaternion(q), R, atol=1e-14)


@pytest.mark.parametrize("angles", [[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [0, 0, 0], [np.pi / 2, 0, np.pi]])
def test_half_turns_and_identity(angles):
    R = rotation_xyz(np.array(angles, dtype=float))
    np.testing.assert_allclose(rotation_from_quaternion(quaternion_from_rotation(R)), R, atol=1e-15)


def test_convention_is_x_y_z_w():
    # 90 degrees about z: q = (0, 0, sin 45, cos 45).
    R = rotation_xyz(np.array([0, 0, np.pi / 2]))
    np.testing.assert_allclose(quaternion_from_rotation(R), [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-15)
    np.testing.assert_allclose(rotation_from_quaternion([0, 0, 2.0, 2.0]), R, atol=1e-15)  # normalised first


def test_bad_shapes_and_zero_quaternion():
    with pytest.raises(ValueError):
        quaternion_from_rotation(np.eye(2))
    with pytest.raises(ValueError):
        rotation_from_quaternion([0, 0, 0])
    with pytest.raises(ValueError):
        rotation_from_quaternion([0, 0, 0, 0])
