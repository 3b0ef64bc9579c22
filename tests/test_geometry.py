"""Geometry layer: loading, IK against fixed reference values, rotations, sampling."""

from pathlib import Path

import numpy as np
import pytest
import yaml

import cdprkit

DATA = Path(__file__).parent / "data"


def test_every_shipped_geometry_loads(geometry_dir):
    files = sorted(geometry_dir.glob("*.yaml"))
    names = {cdprkit.Geometry.from_yaml(f).name for f in files}
    assert {"ipanema3-wek", "ipanema1", "cogiro", "segesta"} <= names
    segesta = cdprkit.Geometry.from_yaml(geometry_dir / "segesta.yaml")
    assert segesta.num_cables == 10


def test_geometry_is_immutable(ipanema3):
    with pytest.raises(ValueError):
        ipanema3.anchors[0, 0] = 1.0
    with pytest.raises(AttributeError):
        ipanema3.name = "other"


@pytest.mark.parametrize("case", ["ik_1", "ik_2"])
def test_ik_matches_wirex_reference(geometry_dir, case):
    reference = yaml.safe_load((DATA / "wirex_ipanema1_reference.yaml").read_text())[case]
    geometry = cdprkit.Geometry.from_yaml(geometry_dir / "ipanema1.yaml")
    lengths = geometry.inverse_kinematics_xyz(reference["position"], np.radians(reference["rotation_xyz"]))
    np.testing.assert_allclose(lengths, reference["lengths"], rtol=0, atol=1e-12)


def test_ik_single_and_batched_agree(ipanema3):
    positions, angles = cdprkit.sample_poses(ipanema3.workspace, 20, seed=5)
    rotations = cdprkit.rotation_xyz(angles)
    batched = ipanema3.inverse_kinematics(positions, rotations)
    assert batched.shape == (20, 8)
    for k in range(20):
        single = ipanema3.inverse_kinematics(positions[k], rotations[k])
        assert single.shape == (8,)
        np.testing.assert_array_equal(single, batched[k])


@pytest.mark.parametrize(
    "position, rotation",
    [((3,), (3,)), ((2, 3), (3, 3, 3)), ((4,), (3, 3)), ((2, 3), (2, 3))],
)
def test_ik_checks_sizes(ipanema3, position, rotation):
    with pytest.raises(ValueError, match="expected position"):
        ipanema3.inverse_kinematics(np.zeros(position), np.zeros(rotation))


def test_rotation_xyz_is_the_product_rx_ry_rz():
    a, b, c = 0.3, -0.7, 1.1
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    np.testing.assert_allclose(cdprkit.rotation_xyz([a, b, c]), rx @ ry @ rz, atol=1e-15)


def test_angles_round_trip():
    rng = np.random.default_rng(0)
    angles = np.column_stack([rng.uniform(-3, 3, 500), rng.uniform(-1.5, 1.5, 500), rng.uniform(-3, 3, 500)])
    R = cdprkit.rotation_xyz(angles)
    np.testing.assert_allclose(cdprkit.angles_xyz(R), angles, atol=1e-12)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)


def test_sampling_is_seeded_and_inside_the_workspace(ipanema3):
    ws = ipanema3.workspace
    p1, a1 = cdprkit.sample_poses(ws, 1000, seed=42)
    p2, a2 = cdprkit.sample_poses(ws, 1000, seed=42)
    p3, _ = cdprkit.sample_poses(ws, 1000, seed=43)
    np.testing.assert_array_equal(p1, p2)
    np.testing.assert_array_equal(a1, a2)
    assert not np.array_equal(p1, p3)
    assert ws.contains(p1, a1).all()
    # Uniform: each coordinate spreads over most of its range.
    span = (p1.max(axis=0) - p1.min(axis=0)) / (ws.position_max - ws.position_min)
    assert (span > 0.95).all()


def test_centred_box_matches_the_paper_regions(ipanema3):
    ws = ipanema3.workspace
    np.testing.assert_allclose(ws.position_max - ws.position_min, [6, 5, 4])
    np.testing.assert_allclose(ws.rotation_max_deg, [20, 20, 20])
    test_region = ws.centred_box([4, 4, 3], 10)
    assert np.all(test_region.position_min >= ws.position_min)
    assert np.all(test_region.position_max <= ws.position_max)
    np.testing.assert_allclose(test_region.centre, ws.centre)


def test_bench_region_is_the_paper_region_on_ipanema3_and_scaled_elsewhere(ipanema3, geometry_dir):
    from cdprkit.apps.bench import bench_region

    ws = ipanema3.workspace
    paper = ws.centred_box([4, 4, 3], 10)
    region = bench_region(ws)
    for key in ("position_min", "position_max", "rotation_min", "rotation_max"):
        np.testing.assert_allclose(getattr(region, key), getattr(paper, key), rtol=0, atol=1e-12)
    # FAST: a 200 x 200 x 100 m / ±10° workspace gets 133.3 x 160 x 75 m / ±5°, at the same centre.
    fast = cdprkit.Geometry.from_yaml(geometry_dir / "fast-telescope.yaml").workspace
    scaled = bench_region(fast)
    np.testing.assert_allclose(scaled.position_max - scaled.position_min, [200 * 2 / 3, 160, 75])
    np.testing.assert_allclose(scaled.centre, fast.centre)
    np.testing.assert_allclose(scaled.rotation_max_deg, [5, 5, 5])
    # An off-centre angle range keeps its middle.
    skew = cdprkit.Workspace.from_degrees([0, 0, 0], [1, 1, 1], [0, -10, 10], [20, 10, 30])
    np.testing.assert_allclose(bench_region(skew).rotation_min_deg, [5, -5, 15])
    np.testing.assert_allclose(bench_region(skew).rotation_max_deg, [15, 5, 25])


def test_sha256_follows_the_numbers_not_the_comments(ipanema3, tmp_path):
    text = (Path(ipanema3.path)).read_text()
    commented = tmp_path / "a.yaml"
    commented.write_text("# another comment\n" + text.replace("description:", "description: changed"))
    assert cdprkit.Geometry.from_yaml(commented).sha256 == ipanema3.sha256
    data = yaml.safe_load(text)
    data["cables"][0]["anchor"][0] += 1e-6
    moved = tmp_path / "b.yaml"
    moved.write_text(yaml.safe_dump(data))
    assert cdprkit.Geometry.from_yaml(moved).sha256 != ipanema3.sha256
