"""The tests run against the installed package, compiled core included, not the source folder."""

import importlib

import numpy as np


def test_compiled_core_imports_and_matches_numpy(ipanema3):
    core = importlib.import_module("cdprkit._core")
    rng = np.random.default_rng(3)
    positions = rng.uniform(-1, 1, size=(50, 3))
    import cdprkit

    rotations = cdprkit.rotation_xyz(rng.uniform(-0.5, 0.5, size=(50, 3)))
    lengths = core.inverse_kinematics(ipanema3.anchors, ipanema3.platform_points, positions, rotations)
    world = positions[:, None, :] + np.einsum("nij,mj->nmi", rotations, ipanema3.platform_points)
    expected = np.linalg.norm(ipanema3.anchors[None] - world, axis=-1)
    assert lengths.shape == (50, 8)
    np.testing.assert_allclose(lengths, expected, rtol=0, atol=1e-12)


def test_core_rejects_wrong_shapes(ipanema3):
    import pytest

    from cdprkit import _core

    with pytest.raises((ValueError, TypeError)):
        _core.inverse_kinematics(ipanema3.anchors, ipanema3.platform_points[:5], np.zeros((1, 3)), np.eye(3)[None])
