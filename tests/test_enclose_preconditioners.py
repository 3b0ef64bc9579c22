"""The enclose path's preconditioners (solver.cpp, ToleranceProver::run): each square 6-cable
subset's left inverse is built from the least-squares one and the left null space of J, not by
inverting its 6 x 6 Jacobian. Checked here against numpy's inverse of each subset: the same
matrices, the best rows the smallest sum |y_i| rad(T_i) over every left inverse tried, and the
subsets built only when the least-squares pose misses the tolerance (the inconsistency proof)."""

from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
import yaml

import cdprkit
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parents[1] / "geometries"
WITNESS, EMPTY = 0, 1


def setup(name, drop, seed):
    """The geometry with its last `drop` cables removed (7 and 9 cables: k = 1 and 3 left out)."""
    data = yaml.safe_load((GEOMETRIES / f"{name}.yaml").read_text())
    data["cables"] = data["cables"][:len(data["cables"]) - drop]
    geometry = cdprkit.Geometry.from_yaml_text(yaml.safe_dump(data))
    reference, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 1, seed=seed)
    lengths = geometry.inverse_kinematics_xyz(positions, angles)[0]
    points = positions[0] + reference.points @ cdprkit.rotation_xyz(angles)[0].T  # r + R b_k
    region = np.stack([points.ravel() - 2e-3, points.ravel() + 2e-3], axis=1)
    return geometry, model, lengths, region


def jacobian_at(model, u):
    _, J = _testing.pose_equations(model, np.stack([u, u], axis=1))
    return J.mean(axis=2)  # a point: thin enclosures (m, 6)


def score(Z, rad):
    return np.abs(Z) @ rad  # per row: sum_i |Z_ai| rad(T_i)


@pytest.mark.parametrize("name,drop,cables", [("ipanema3", 0, 8), ("ipanema3", 1, 7), ("segesta", 1, 9)])
@pytest.mark.parametrize("seed", [0, 1])
def test_subset_left_inverses_match_numpy_and_the_best_rows_are_the_smallest(name, drop, cables, seed):
    geometry, model, lengths, region = setup(name, drop, seed)
    m = geometry.num_cables
    assert m == cables  # the subsets are tried for 7 to 9 cables
    tolerance = 1e-3
    rad = np.diff(_testing.targets(model, lengths, tolerance)[:m], axis=1)[:, 0] / 2
    for outlier in (False, True):
        bad = lengths.copy()
        if outlier:
            bad[seed % m] += 0.02
        Z, u, kind = _testing.tolerance_preconditioners(model, bad, tolerance, region)
        J = jacobian_at(model, u)
        subsets = [rows for rows in combinations(range(m), 6) if np.linalg.cond(J[list(rows)]) < 1e10]
        assert kind == (EMPTY if outlier else WITNESS)
        # Least squares, then the best rows; the subsets only for the inconsistency proof.
        assert len(Z) == (2 + len(subsets) if outlier else 2)
        for k in range(len(Z)):
            np.testing.assert_allclose(Z[k] @ J, np.eye(6), atol=1e-8)  # a left inverse each
        for k, rows in enumerate(subsets if outlier else []):
            Zk = Z[2 + k]
            out = [i for i in range(m) if i not in rows]
            assert np.all(Zk[:, out] == 0.0)
            np.testing.assert_allclose(Zk[:, list(rows)], np.linalg.inv(J[list(rows)]), rtol=1e-7,
                                       atol=1e-9 * np.abs(Zk).max())
        # Row by row the smallest score over least squares and every subset (numpy's inverses).
        candidates = [score(Z[0], rad)]
        for rows in subsets:
            inverse = np.zeros((6, m))
            inverse[:, list(rows)] = np.linalg.inv(J[list(rows)])
            candidates.append(score(inverse, rad))
        np.testing.assert_allclose(score(Z[1], rad), np.min(candidates, axis=0), rtol=1e-8)
        assert np.all(score(Z[1], rad) < score(Z[0], rad))  # the point of the second one


@pytest.mark.parametrize("name,drop", [("ipanema3", 0), ("segesta", 1)])
def test_streaming_best_rows_come_from_the_last_winners_and_a_rotating_share(name, drop):
    """A tracker's prover (set_streaming) scores only the subsets that won its last run and every
    stream_turns-th (8th) of the rest, in turn. Its first run (no winners yet) is the full scan's;
    after a jump to another pose its best rows are left inverses of J that score no better than
    the full scan's, and they are the full scan's again, bit for bit, once every subset has had its
    turn there (8 runs) and from then on."""
    geometry, model, lengths, region = setup(name, drop, 0)
    _, _, other, other_region = setup(name, drop, 1)
    m = geometry.num_cables
    tolerance = 1e-3
    rad = np.diff(_testing.targets(model, other, tolerance)[:m], axis=1)[:, 0] / 2
    runs = 12
    seq = np.vstack([lengths[None], np.repeat(other[None], runs - 1, axis=0)])
    boxes = np.stack([region] + [other_region] * (runs - 1))
    full = _testing.tolerance_best_rows(model, seq, tolerance, boxes, False)
    stream = _testing.tolerance_best_rows(model, seq, tolerance, boxes, True)
    np.testing.assert_array_equal(full[2:], np.repeat(full[1:2], runs - 2, axis=0))  # one answer per pose
    np.testing.assert_array_equal(stream[0], full[0])
    _, u, _ = _testing.tolerance_preconditioners(model, other, tolerance, other_region)
    J = jacobian_at(model, u)
    for Z in stream[1:]:
        np.testing.assert_allclose(Z @ J, np.eye(6), atol=1e-8)
        assert np.all(score(Z, rad) >= score(full[1], rad) * (1 - 1e-12))
    np.testing.assert_array_equal(stream[8:], full[8:])  # runs 1..8 gave every subset its turn
    assert not np.array_equal(stream[1], full[1])  # the jump: the old winners and one share did not suffice
