"""The IK Jacobian and the conditioning report: checked against finite differences and known designs."""

import numpy as np
import pytest
import yaml

import cdprkit
from cdprkit.model.conditioning import (
    ik_jacobian, platform_radius, smallest_singular_value, workspace_conditioning,
)
from cdprkit.model.sampling import sample_poses


@pytest.mark.parametrize("name", ["ipanema3.yaml", "nist-robocrane.yaml", "segesta.yaml"])
def test_jacobian_matches_finite_differences(geometry_dir, name):
    geometry = cdprkit.Geometry.from_yaml(geometry_dir / name)
    positions, angles = sample_poses(geometry.workspace, 20, seed=3)
    jacobian = ik_jacobian(geometry, positions, angles, scaled=False)
    x = np.hstack([positions, angles])
    h = 1e-6
    for k in range(6):
        step = np.zeros(6)
        step[k] = h
        up, down = x + step, x - step
        fd = (geometry.inverse_kinematics_xyz(up[:, :3], up[:, 3:]) - geometry.inverse_kinematics_xyz(down[:, :3], down[:, 3:])) / (2 * h)
        assert np.max(np.abs(fd - jacobian[:, :, k])) < 1e-7, k
    scaled = ik_jacobian(geometry, positions, angles)
    assert np.allclose(scaled[:, :, :3], jacobian[:, :, :3])
    assert np.allclose(scaled[:, :, 3:] * platform_radius(geometry), jacobian[:, :, 3:])


def test_smallest_singular_value_is_scale_free(geometry_dir):
    # The same robot in millimetres-as-metres (all lengths x 1000) has the same conditioning: the point of
    # dividing the rotation columns by the platform radius.
    data = yaml.safe_load((geometry_dir / "ipanema3.yaml").read_text())
    geometry = cdprkit.Geometry.from_yaml_text(yaml.safe_dump(data))
    for cable in data["cables"]:
        cable["anchor"] = [1000 * v for v in cable["anchor"]]
        cable["platform"] = [1000 * v for v in cable["platform"]]
    for key in ("position_min", "position_max"):
        data["workspace"][key] = [1000 * v for v in data["workspace"][key]]
    big = cdprkit.Geometry.from_yaml_text(yaml.safe_dump(data))
    positions, angles = sample_poses(geometry.workspace, 50, seed=1)
    assert np.allclose(smallest_singular_value(geometry, positions, angles),
                       smallest_singular_value(big, 1000 * positions, angles), rtol=1e-9)


def test_a_singular_design_reads_zero(geometry_dir):
    # Flat platform, all anchors in its plane: out-of-plane motion does not change any length to first order.
    anchors = [[4, 3, 0], [4, -3, 0], [-4, -3, 0], [-4, 3, 0], [0, 5, 0], [5, 0, 0]]
    platform = [[0.3, 0.2, 0], [0.3, -0.2, 0], [-0.3, -0.2, 0], [-0.3, 0.2, 0], [0, 0.3, 0], [0.3, 0, 0]]
    workspace = cdprkit.Geometry.from_yaml(geometry_dir / "ipanema3.yaml").workspace
    geometry = cdprkit.Geometry("flat", anchors, platform, workspace)
    assert smallest_singular_value(geometry, np.zeros((1, 3)), np.zeros((1, 3)))[0] < 1e-12


def test_workspace_report_and_warning(geometry_dir):
    ipanema3 = workspace_conditioning(cdprkit.Geometry.from_yaml(geometry_dir / "ipanema3.yaml"), poses=5000)
    assert 0.55 < ipanema3.minimum < ipanema3.percentiles[50] < 0.75
    assert ipanema3.warning() is None and "median 0.67" in ipanema3.describe()
    fast = workspace_conditioning(cdprkit.Geometry.from_yaml(geometry_dir / "fast-telescope.yaml"), poses=5000)
    assert fast.minimum < 0.05 < fast.percentiles[50]
    assert 0 < fast.ill_fraction < 0.05
    assert "ill-conditioned (below 0.05)" in fast.warning()
    lo, hi = fast.ill_box
    assert lo[2] > 150  # the ill-conditioned poses are the high ones, close to the towers' plane
