from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
GEOMETRIES = ROOT / "geometries"
SHARED_ROBOTS = ROOT.parent / "shared" / "robots"


@pytest.fixture(scope="session")
def geometry_dir() -> Path:
    return GEOMETRIES


@pytest.fixture(scope="session")
def ipanema3():
    import cdprkit

    return cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")


def other_robot() -> dict:
    """A robot that is not in geometries/: IPAnema 3's platform on a smaller, skewed frame."""
    import yaml

    data = yaml.safe_load((GEOMETRIES / "ipanema3.yaml").read_text())
    data["name"] = "test-other-robot"
    for i, cable in enumerate(data["cables"]):
        x, y, z = cable["anchor"]
        cable["anchor"] = [0.8 * x + 0.05 * i, 0.9 * y - 0.03 * i, 1.1 * z + 0.1]
    data["workspace"] = {
        "position_min": [-1.5, -1.0, 0.5], "position_max": [1.5, 1.5, 2.5],
        "rotation_min_deg": [-10, -10, -10], "rotation_max_deg": [10, 10, 10],
    }
    return data


def _quick_bundle(tmp_path_factory, geometry_path, name):
    from cdprkit.train import train_bundle

    root = tmp_path_factory.mktemp(f"bundle-{name}")
    train_bundle(geometry_path, ROOT / "pipelines" / "quick.yaml", root / name, progress=False, threads=1)
    import cdprkit

    return cdprkit.load_bundle(root / name)


@pytest.fixture(scope="session")
def ipanema3_bundle(tmp_path_factory):
    """IPAnema 3 trained with pipelines/quick.yaml, once per test session."""
    return _quick_bundle(tmp_path_factory, GEOMETRIES / "ipanema3.yaml", "ipanema3")


@pytest.fixture(scope="session")
def other_robot_bundle(tmp_path_factory):
    """`other_robot()` (not a shipped geometry) trained with pipelines/quick.yaml."""
    import yaml

    path = tmp_path_factory.mktemp("other-robot") / "other.yaml"
    path.write_text(yaml.safe_dump(other_robot(), sort_keys=False))
    return _quick_bundle(tmp_path_factory, path, "other")


@pytest.fixture(scope="session")
def mirror_robot():
    """All anchors in the plane z = 2 and a planar platform: a pose and its mirror image through
    that plane (position z -> 4 - z, XYZ angles (a, b, c) -> (-a, -b, c)) have the same lengths."""
    import numpy as np

    import cdprkit

    anchors = np.array(
        [[-2, 1.5, 2], [0, 1.6, 2], [2, 1.5, 2], [2.1, 0, 2], [2, -1.5, 2], [0, -1.6, 2], [-2, -1.5, 2], [-2.1, 0, 2]],
        dtype=float,
    )
    phi = np.radians(np.arange(8) * 45 + 10)
    platform = np.stack([0.1 * np.cos(phi), 0.08 * np.sin(phi), np.zeros(8)], axis=1)
    workspace = cdprkit.Workspace.from_degrees([-0.5, -0.5, 1.0], [0.5, 0.5, 3.0], [-15] * 3, [15] * 3)
    return cdprkit.Geometry(name="mirror", anchors=anchors, platform_points=platform, workspace=workspace)
