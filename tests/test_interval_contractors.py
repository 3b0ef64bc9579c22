"""The distance-equation model and each contractor on its own (HC4, orientation, Newton, Krawczyk)."""

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
TOL = 1e-9  # length tolerance of the targets in these tests (metres)


def load(name):
    return cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")


@pytest.fixture(scope="module", params=["ipanema3", "cogiro", "segesta", "ipanema1"])
def robot(request):
    geometry = load(request.param)
    reference, model = interval_model(geometry)
    return geometry, reference, model


def true_case(geometry, reference, seed):
    positions, angles = cdprkit.sample_poses(geometry.workspace, 1, seed=seed)
    rotation = cdprkit.rotation_xyz(angles[0])
    lengths = geometry.inverse_kinematics(positions[0], rotation)
    points = cdprkit.pose_to_points(reference, positions[0], rotation).ravel()
    return positions[0], rotation, lengths, points


def box_around(points, rng, max_half=0.05):
    half = rng.uniform(1e-6, max_half, size=points.shape)
    shift = rng.uniform(-1, 1, size=points.shape) * half  # the true point somewhere inside
    return np.stack([points - half + shift, points + half + shift], axis=1)


def inside(box, x):
    return bool(np.all((box[:, 0] <= x) & (x <= box[:, 1])))


def is_empty(box):
    return bool(np.all(box[:, 0] > box[:, 1]))


def test_model_sizes(robot):
    geometry, reference, model = robot
    f = reference.count
    assert model.num_unknowns == 3 * f
    assert model.num_equations == geometry.num_cables + f * (f - 1) // 2
    assert model.handedness == reference.handedness
    assert np.all(model.model_error < 1e-14)  # C reproduces the platform points to rounding


def test_equation_enclosures_contain_exact_values(robot):
    """g_e over a box contains the exact (rational) value of g_e at points of the box."""
    geometry, reference, model = robot
    rng = np.random.default_rng(11)
    C = [[Fraction(c) for c in row] for row in reference.conversion]
    A = [[Fraction(a) for a in row] for row in geometry.anchors]
    f, m = reference.count, geometry.num_cables
    for trial in range(40):
        _, _, _, points = true_case(geometry, reference, trial)
        box = box_around(points, rng, 0.5)
        enclosure = _testing.equations(model, box)
        for corner in range(3):
            t = rng.uniform(size=points.shape) if corner == 2 else np.full(points.shape, float(corner))
            x = [Fraction(lo) + Fraction(ti) * (Fraction(hi) - Fraction(lo)) for (lo, hi), ti in zip(box, t)]
            P = [x[3 * k : 3 * k + 3] for k in range(f)]
            exact = [sum((sum(C[i][k] * P[k][d] for k in range(f)) - A[i][d]) ** 2 for d in range(3)) for i in range(m)]
            exact += [sum((P[p][d] - P[q][d]) ** 2 for d in range(3)) for p, q in reference.pairs]
            for e, value in enumerate(exact):
                assert Fraction(enclosure[e, 0]) <= value <= Fraction(enclosure[e, 1])


def test_true_pose_satisfies_the_targets(robot):
    geometry, reference, model = robot
    for seed in range(20):
        _, _, lengths, points = true_case(geometry, reference, seed)
        values = _testing.equations_at(model, points)
        targets = _testing.targets(model, lengths, TOL)
        assert np.all((targets[:, 0] <= values) & (values <= targets[:, 1]))


@pytest.mark.parametrize("which", ["hc4", "hc4_fixpoint", "orientation", "newton", "krawczyk"])
def test_contractors_never_lose_the_true_solution(robot, which):
    geometry, reference, model = robot
    if which == "orientation" and reference.count != 4:
        pytest.skip("no handedness condition for a planar platform")
    rng = np.random.default_rng(["hc4", "hc4_fixpoint", "orientation", "newton", "krawczyk"].index(which))
    size = reference.distances[reference.distances > 0].min()  # platform size sets what "small" is
    shrunk = 0
    for seed in range(60):
        _, _, lengths, points = true_case(geometry, reference, seed)
        box = box_around(points, rng, 0.05 * size if which in ("newton", "krawczyk") else 1.0)
        out = _testing.contract(model, which, lengths, TOL, box)
        assert inside(out, points), (which, seed)
        assert np.all(out[:, 0] >= box[:, 0]) and np.all(out[:, 1] <= box[:, 1])  # a contraction
        shrunk += np.sum(out[:, 1] - out[:, 0]) < 0.99 * np.sum(box[:, 1] - box[:, 0])
    if which != "orientation":
        assert shrunk > 30  # and it does contract


def test_hc4_proves_infeasibility(robot):
    geometry, reference, model = robot
    _, _, lengths, points = true_case(geometry, reference, 3)
    box = np.stack([points - 0.01, points + 0.01], axis=1)
    out = _testing.contract(model, "hc4_fixpoint", lengths + 0.5, TOL, box)  # every cable 0.5 m too long
    assert is_empty(out)


def test_fixpoint_contracts_at_least_as_much_as_one_pass(robot):
    geometry, reference, model = robot
    rng = np.random.default_rng(2)
    for seed in range(10):
        _, _, lengths, points = true_case(geometry, reference, seed)
        box = box_around(points, rng, 1.0)
        once = _testing.contract(model, "hc4", lengths, TOL, box)
        fixed = _testing.contract(model, "hc4_fixpoint", lengths, TOL, box, ratio=0.01)
        assert np.all(fixed[:, 0] >= once[:, 0]) and np.all(fixed[:, 1] <= once[:, 1])
        assert inside(fixed, points)


def test_orientation_rejects_the_mirror_tetrahedron():
    geometry = load("ipanema3")
    reference, model = interval_model(geometry)
    _, _, lengths, points = true_case(geometry, reference, 1)
    mirror = points.reshape(4, 3) * np.array([1.0, 1.0, -1.0])  # reflection: same distances, opposite handedness
    box = np.stack([mirror.ravel() - 1e-3, mirror.ravel() + 1e-3], axis=1)
    assert is_empty(_testing.contract(model, "orientation", lengths, TOL, box))
    good = np.stack([points - 1e-3, points + 1e-3], axis=1)
    np.testing.assert_array_equal(_testing.contract(model, "orientation", lengths, TOL, good), good)
    lo, hi = _testing.orientation(model, np.stack([points, points], axis=1))
    det = abs(np.linalg.det((reference.points[1:] - reference.points[0]).T))
    assert lo <= det * (1 + 1e-12) and hi >= det * (1 - 1e-12)


def test_krawczyk_proves_existence_and_uniqueness(robot):
    geometry, reference, model = robot
    rng = np.random.default_rng(8)
    for seed in range(30):
        _, _, lengths, points = true_case(geometry, reference, seed)
        half = rng.uniform(1e-5, 1e-3)
        box = np.stack([points - half, points + half], axis=1)
        K, strict, rows, _ = _testing.krawczyk(model, lengths, TOL, box)
        assert strict, seed
        assert inside(K, points)
        assert len(rows) == model.num_unknowns and len(set(rows)) == len(rows)
        assert set(range(geometry.num_cables, model.num_equations)) <= set(rows)  # pair equations always in


def test_krawczyk_does_not_prove_a_box_without_solution():
    geometry = load("cogiro")
    reference, model = interval_model(geometry)
    _, _, lengths, points = true_case(geometry, reference, 4)
    box = np.stack([points + 2e-3, points + 3e-3], axis=1)  # near but not containing the solution
    K, strict, _, _ = _testing.krawczyk(model, lengths, TOL, box)
    assert not strict
    assert is_empty(_testing.contract(model, "krawczyk", lengths, TOL, box)) or is_empty(_testing.contract(model, "newton", lengths, TOL, box))


def test_region_box_encloses_every_pose_of_the_region(robot):
    geometry, reference, model = robot
    ws = geometry.workspace
    box = cdprkit.search_box(geometry, ws)
    positions, angles = cdprkit.sample_poses(ws, 500, seed=9)
    corners = np.array(np.meshgrid(*[[0, 1]] * 6)).reshape(6, -1).T
    lo = np.concatenate([ws.position_min, ws.rotation_min])
    hi = np.concatenate([ws.position_max, ws.rotation_max])
    extra = lo + corners * (hi - lo)
    positions = np.vstack([positions, extra[:, :3]])
    angles = np.vstack([angles, extra[:, 3:]])
    points = cdprkit.pose_to_points(reference, positions, cdprkit.rotation_xyz(angles)).reshape(len(positions), -1)
    assert np.all((box[:, 0] <= points) & (points <= box[:, 1]))


def test_position_enclosure_contains_the_position(robot):
    geometry, reference, model = robot
    for seed in range(20):
        position, _, _, points = true_case(geometry, reference, seed)
        enc = _testing.position_enclosure(model, np.stack([points - 1e-9, points + 1e-9], axis=1))
        assert np.all((enc[:, 0] <= position) & (position <= enc[:, 1]))
        assert np.all(enc[:, 1] - enc[:, 0] < 1e-7)
