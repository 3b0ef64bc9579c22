"""Branch-and-bound forward kinematics: soundness over many poses, none, several solutions, limits."""

from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit import Workspace
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
ACCURACY = 1e-5


def load(name):
    return cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")


def poses(geometry, n, seed, workspace=None):
    positions, angles = cdprkit.sample_poses(workspace or geometry.workspace, n, seed=seed)
    rotations = cdprkit.rotation_xyz(angles)
    return positions, angles, rotations, geometry.inverse_kinematics(positions, rotations)


def local_boxes(geometry, positions, angles, half_position, half_angle_deg):
    """Per-pose search boxes: the reference-point enclosure of a small pose box around each pose."""
    half_angle = np.radians(half_angle_deg)
    return np.stack(
        [
            cdprkit.search_box(geometry, Workspace(p - half_position, p + half_position, a - half_angle, a + half_angle))
            for p, a in zip(positions, angles)
        ]
    )


def inside(box, x):
    return bool(np.all((box[:, 0] <= x) & (x <= box[:, 1])))


def check_unique(result, reference, position, rotation, accuracy=ACCURACY):
    points = cdprkit.pose_to_points(reference, position, rotation).ravel()
    assert result.status == "unique", result.reason
    assert len(result.solutions) == 1
    sol = result.solutions[0]
    assert sol.proven
    assert inside(sol.box, points)
    assert sol.width <= accuracy
    assert inside(sol.position_box, position)
    assert inside(sol.domain, points)
    np.testing.assert_allclose(result.position, position, atol=1e-6)
    np.testing.assert_allclose(result.rotation, rotation, atol=1e-5)


# Local search regions (the later network path; the paper's network error bound is +-2 cm): +-2 cm
# and +-1 deg, scaled down for the small SEGESTA platform.
LOCAL = {"ipanema3": 0.02, "cogiro": 0.02, "segesta": 0.002}


@pytest.mark.parametrize("name", sorted(LOCAL))
def test_true_pose_is_enclosed_for_a_thousand_poses(name):
    geometry = load(name)
    reference, _ = interval_model(geometry)
    positions, angles, rotations, lengths = poses(geometry, 1000, seed=17)
    boxes = local_boxes(geometry, positions, angles, LOCAL[name], 1.0)
    results = cdprkit.solve_batch(geometry, lengths, region=boxes, threads=2)
    assert len(results) == len(lengths)
    for result, p, R in zip(results, positions, rotations):
        check_unique(result, reference, p, R)
        assert result.boxes >= 1 and result.time_s > 0


@pytest.mark.parametrize("name", ["ipanema3", "cogiro", "segesta"])
def test_whole_workspace_solves(name):
    geometry = load(name)
    reference, _ = interval_model(geometry)
    region = geometry.workspace.centred_box([4, 4, 3], 10) if name == "ipanema3" else None
    positions, angles, rotations, lengths = poses(geometry, 2, seed=5, workspace=region)
    for p, R, l in zip(positions, rotations, lengths):
        result = cdprkit.solve(geometry, l, region=region, max_time_s=60)
        check_unique(result, reference, p, R)
        assert result.boxes > 10  # a real search, not a lucky first box


def test_planar_platform_whole_workspace():
    geometry = load("ipanema1")
    reference, _ = interval_model(geometry)
    assert reference.count == 3
    positions, angles, rotations, lengths = poses(geometry, 2, seed=3)
    for p, R, l in zip(positions, rotations, lengths):
        check_unique(cdprkit.solve(geometry, l, max_time_s=60), reference, p, R)


def test_length_tolerance_still_encloses_the_true_pose():
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    positions, angles, rotations, lengths = poses(geometry, 40, seed=23)
    rng = np.random.default_rng(0)
    tol = 1e-4
    noisy = lengths + rng.uniform(-tol, tol, size=lengths.shape)  # measurements within the tolerance
    boxes = local_boxes(geometry, positions, angles, 0.02, 1.0)
    results = cdprkit.solve_batch(geometry, noisy, region=boxes, tolerance=tol, threads=2)
    for result, p, R in zip(results, positions, rotations):
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        assert result.status == "unique", result.reason
        sol = result.solutions[0]
        assert inside(sol.box, points) and inside(sol.position_box, p)  # never lost
        assert 1e-5 < sol.width < 0.01  # an enclosure of all poses within the tolerance
    # the exact lengths with the same tolerance: unique, and the box is wider than without it
    loose = cdprkit.solve(geometry, lengths[0], region=boxes[0], tolerance=tol)
    tight = cdprkit.solve(geometry, lengths[0], region=boxes[0])
    assert loose.status == tight.status == "unique"
    assert loose.solutions[0].width > 100 * tight.solutions[0].width
    assert inside(loose.solutions[0].box, tight.solutions[0].box.mean(axis=1))


def test_large_tolerance_or_limits_never_lose_the_pose():
    """A 1 mm tolerance is beyond what the parametric Krawczyk test proves here; injectivity on a
    box around the Newton point proves it (unique, an enclosure of millimetres). A search cut
    short by a limit is undecided, yet its boxes still enclose the true pose."""
    geometry = load("ipanema3")
    reference, _ = interval_model(geometry)
    positions, angles, rotations, lengths = poses(geometry, 2, seed=23)
    boxes = local_boxes(geometry, positions, angles, 0.05, 2.0)
    for l, box, p, R in zip(lengths, boxes, positions, rotations):
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        result = cdprkit.solve(geometry, l, region=box, tolerance=1e-3, max_time_s=5.0)
        assert result.status == "unique", result.reason
        assert inside(result.solutions[0].box, points) and inside(result.solutions[0].position_box, p)
        assert 1e-3 < result.solutions[0].width < 0.05
        for options in ({"tolerance": 1e-3, "max_boxes": 1}, {"max_boxes": 5}):
            result = cdprkit.solve(geometry, l, region=box, **options)
            assert result.status == "undecided" and "limit" in result.reason
            assert result.solutions and any(inside(s.box, points) for s in result.solutions)


def test_lengths_from_no_pose_give_none():
    geometry = load("ipanema3")
    positions, angles, rotations, lengths = poses(geometry, 6, seed=31)
    boxes = local_boxes(geometry, positions, angles, 0.05, 2.0)
    bad = lengths.copy()
    bad[:, 0] += 0.01  # one cable 1 cm too long: no pose fits all eight
    for result in cdprkit.solve_batch(geometry, bad, region=boxes, threads=2):
        assert result.status == "none", result.reason
        assert result.solutions == ()
        assert result.position is None and result.rotation is None
    # over the whole test region too
    region = geometry.workspace.centred_box([4, 4, 3], 10)
    result = cdprkit.solve(geometry, lengths[0] * 1.3, region=region, max_time_s=60)
    assert result.status == "none", result.reason


@pytest.mark.parametrize("pose", [([0.1, 0.2, 1.4], [5, -3, 10]), ([-0.3, 0.05, 1.7], [-8, 12, -4])])
def test_two_solutions_are_both_found(pose, mirror_robot):
    geometry = mirror_robot
    reference, _ = interval_model(geometry)
    position, angles = np.array(pose[0]), np.radians(pose[1])
    mirror_position = position * [1, 1, -1] + [0, 0, 4]
    mirror_angles = angles * [-1, -1, 1]
    lengths = geometry.inverse_kinematics_xyz(position, angles)
    np.testing.assert_allclose(geometry.inverse_kinematics_xyz(mirror_position, mirror_angles), lengths, atol=1e-12)
    result = cdprkit.solve(geometry, lengths, max_time_s=60)
    assert result.status == "multiple", result.reason
    assert len(result.solutions) == 2 and all(s.proven for s in result.solutions)
    for p, a in ((position, angles), (mirror_position, mirror_angles)):
        points = cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
        assert sum(inside(s.box, points) for s in result.solutions) == 1
    # restricted to the lower half, only the first one remains, proven unique
    lower = Workspace.from_degrees([-0.5, -0.5, 1.0], [0.5, 0.5, 1.9], [-15] * 3, [15] * 3)
    result = cdprkit.solve(geometry, lengths, region=lower)
    assert result.status == "unique"
    np.testing.assert_allclose(result.position, position, atol=1e-6)


def test_invalid_input():
    geometry = load("ipanema3")
    _, _, _, lengths = poses(geometry, 1, seed=1)
    good = lengths[0]
    for bad in (np.append(good, 1.0), good[:-1], np.where(np.arange(8) == 2, np.nan, good),
                np.where(np.arange(8) == 0, -1.0, good), np.where(np.arange(8) == 5, np.inf, good), "abc"):
        result = cdprkit.solve(geometry, bad)
        assert result.status == "invalid_input"
        assert result.reason and result.solutions == () and result.position is None
    batch = np.vstack([good, np.where(np.arange(8) == 1, np.nan, good)])
    box = cdprkit.search_box(geometry, Workspace(np.array([-3.16, -2.05, -0.67]), np.array([2.84, 2.95, 3.33]), -np.radians([20] * 3), np.radians([20] * 3)))
    results = cdprkit.solve_batch(geometry, batch, region=box, max_time_s=30)
    assert results[1].status == "invalid_input"
    assert results[0].status == "unique"
    with pytest.raises(ValueError):
        cdprkit.solve(geometry, good, method="newton")
    with pytest.raises(ValueError):
        cdprkit.solve(geometry, good, region=np.zeros((5, 2)))
    with pytest.raises(ValueError):
        cdprkit.solve(geometry, good, accuracy=0.0)
    with pytest.raises(ValueError):
        cdprkit.solve(geometry, good, frobnicate=1)


def test_limits_end_the_search_with_undecided():
    geometry = load("ipanema3")
    region = geometry.workspace.centred_box([4, 4, 3], 10)
    _, _, _, lengths = poses(geometry, 1, seed=2, workspace=region)
    result = cdprkit.solve(geometry, lengths[0], region=region, max_boxes=50)
    assert result.status == "undecided" and "box limit" in result.reason
    assert result.boxes == 50
    result = cdprkit.solve(geometry, lengths[0], region=region, max_time_s=0.0)
    assert result.status == "undecided" and "time limit" in result.reason


def test_reference_point_box_region_and_options():
    geometry = load("cogiro")
    reference, _ = interval_model(geometry)
    positions, angles, rotations, lengths = poses(geometry, 3, seed=4)
    for p, R, l in zip(positions, rotations, lengths):
        points = cdprkit.pose_to_points(reference, p, R).ravel()
        box = np.stack([points - 0.03, points + 0.01], axis=1)  # a box given directly, off-centre
        for options in ({}, {"bisector": "widest", "buffer": "fifo"}, {"hc4_ratio": 0.05}, {"newton": False}):
            check_unique(cdprkit.solve(geometry, l, region=box, **options), reference, p, R)
        coarse = cdprkit.solve(geometry, l, region=box, accuracy=1e-3)
        assert coarse.status == "unique"  # proofs do not depend on the accuracy
        # a box that misses the pose by a millimetre holds no solution
        assert cdprkit.solve(geometry, l, region=box + 0.031).status == "none"


def test_batch_matches_single_solves_and_threads():
    geometry = load("ipanema3")
    positions, angles, rotations, lengths = poses(geometry, 12, seed=8)
    boxes = local_boxes(geometry, positions, angles, 0.02, 1.0)
    one = cdprkit.solve_batch(geometry, lengths, region=boxes, threads=1)
    two = cdprkit.solve_batch(geometry, lengths, region=boxes, threads=2)
    single = [cdprkit.solve(geometry, l, region=b) for l, b in zip(lengths, boxes)]
    for a, b, c in zip(one, two, single):
        assert a.status == b.status == c.status == "unique"
        np.testing.assert_array_equal(a.solutions[0].box, b.solutions[0].box)
        np.testing.assert_array_equal(a.solutions[0].box, c.solutions[0].box)
        assert a.boxes == b.boxes == c.boxes


def test_injectivity_is_never_claimed_on_a_box_holding_two_poses_with_the_same_lengths(mirror_robot):
    """The uniqueness test used with a length tolerance (full column rank of the interval Jacobian)
    must fail on any box that holds two solutions: here the mirror robot's two poses."""
    geometry = mirror_robot
    reference, model = interval_model(geometry)
    position, angles = np.array([0.1, 0.2, 1.4]), np.radians([5, -3, 10])
    a = cdprkit.pose_to_points(reference, position, cdprkit.rotation_xyz(angles)).ravel()
    b = cdprkit.pose_to_points(reference, position * [1, 1, -1] + [0, 0, 4], cdprkit.rotation_xyz(angles * [-1, -1, 1])).ravel()
    both = np.stack([np.minimum(a, b) - 1e-3, np.maximum(a, b) + 1e-3], axis=1)
    for point in (a, b, 0.5 * (a + b)):
        assert not _testing.injective(model, both, point)
    # a small box around one of them is fine
    assert _testing.injective(model, np.stack([a - 1e-3, a + 1e-3], axis=1), a)


def test_noisy_lengths_with_a_tolerance_over_a_whole_region():
    """0.1 mm noise, 0.5 mm tolerance, no network: the branch and bound reaches boxes around the
    solution set and proves it by injectivity (unique), with every fitting pose enclosed."""
    geometry = load("ipanema3")
    ws = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5)
    positions, angles = cdprkit.sample_poses(ws, 3, seed=0)
    rotations = cdprkit.rotation_xyz(angles)
    rng = np.random.default_rng(1)
    noisy = geometry.inverse_kinematics(positions, rotations) + rng.normal(0, 1e-4, (3, geometry.num_cables))
    for l, p, R in zip(noisy, positions, rotations):
        result = cdprkit.solve(geometry, l, region=ws, tolerance=5e-4, max_time_s=20)
        assert result.status == "unique", result.reason
        box = result.solutions[0].position_box
        near = p + rng.uniform(-6e-4, 6e-4, (4000, 3))
        turned = cdprkit.rotation_xyz(rng.uniform(-6e-4, 6e-4, (4000, 3))) @ R
        fits = np.all(np.abs(geometry.inverse_kinematics(near, turned) - l) <= 5e-4, axis=1)
        assert fits.sum() > 10
        assert np.all((box[:, 0] <= near[fits]) & (near[fits] <= box[:, 1]))
        assert np.all((box[:, 0] <= p) & (p <= box[:, 1]))
