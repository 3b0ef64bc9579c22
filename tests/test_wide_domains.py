"""Wide uniqueness domains (docs/interval.md, "Wide domains"): the H-matrix test that proves an
interval matrix regular, and the injectivity of the square subsystem that it proves over a box.

Oracles: exact rationals (Fraction) for the rounded inequality; exact determinants of matrices drawn
from a proven set; singular matrices (graph Laplacians, on the very boundary of the H-matrices)
that a proven set must never hold; robots with two poses of the same lengths, whose hull no
injectivity claim may cover. Codac re-proves the solver's wide domains in test_claims_codac.py.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit import _core
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
T = _core._testing


def exact_rows(Am, Ar, u):
    """(|m_ii| - r_ii) u_i - sum_{j != i} (|m_ij| + r_ij) u_j, exactly."""
    n = len(u)
    rows = []
    for i in range(n):
        v = (abs(Fraction(Am[i, i])) - Fraction(Ar[i, i])) * Fraction(u[i])
        for j in range(n):
            if j != i:
                v -= (abs(Fraction(Am[i, j])) + Fraction(Ar[i, j])) * Fraction(u[j])
        rows.append(v)
    return rows


def test_the_comparison_check_agrees_with_exact_rationals():
    rng = np.random.default_rng(0)
    said = {True: 0, False: 0}
    for _ in range(2000):
        n = int(rng.integers(1, 13))
        scale = 10.0 ** rng.integers(-6, 7)
        Am = rng.normal(size=(n, n)) * scale / n
        Am[np.diag_indices(n)] += rng.choice([-1, 1], n) * rng.uniform(0.5, 2.0, n) * scale
        Ar = np.abs(rng.normal(size=(n, n))) * scale * 10.0 ** rng.integers(-16, -1)
        u = rng.uniform(0.2, 2.0, n)
        got = T.comparison_positive(Am, Ar, u)
        exact = exact_rows(Am, Ar, u)
        said[got] += 1
        if got:
            assert all(v > 0 for v in exact)
        else:  # refused only at a row that is not clearly positive (within rounding of its terms)
            size = [sum(abs(Fraction(Am[i, j])) * Fraction(u[j]) for j in range(n)) for i in range(n)]
            assert any(v <= Fraction(1, 10**12) * s for v, s in zip(exact, size))
    assert said[True] > 100 and said[False] > 100, said


def test_the_comparison_check_refuses_a_row_that_is_exactly_zero_and_bad_input():
    assert not T.comparison_positive(np.array([[1.0, 1.0], [0.0, 1.0]]), np.zeros((2, 2)), np.array([1.0, 1.0]))
    assert T.comparison_positive(np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros((2, 2)), np.array([1.0, 1.0]))
    # a radius of one ulp on a diagonal of 1, with the row at 1 - (1 - 2^-52): the exact value is 0
    Am = np.array([[1.0, 1.0 - 2.0**-52], [0.0, 1.0]])
    assert not T.comparison_positive(Am, np.array([[2.0**-53, 0.0], [0.0, 0.0]]), np.array([1.0, 1.0]))
    for u in ([1.0, 0.0], [1.0, -1.0], [1.0, np.nan]):
        assert not T.comparison_positive(np.eye(2), np.zeros((2, 2)), np.array(u))
    assert not T.comparison_positive(np.array([[np.nan, 0.0], [0.0, 1.0]]), np.zeros((2, 2)), np.array([1.0, 1.0]))


def laplacian(rng, n):
    """A weighted graph Laplacian: singular (its rows sum to 0) and its own comparison matrix, so it
    lies exactly on the boundary of the H-matrices; with random signs on its off-diagonal entries
    it stays singular only when they are all negative."""
    W = rng.uniform(0.1, 2.0, size=(n, n))
    W = np.triu(W, 1) + np.triu(W, 1).T
    return np.diag(W.sum(axis=1)) - W


def interval(mid, rad):
    return np.stack([mid - rad, mid + rad], axis=-1)


def test_a_set_holding_a_singular_matrix_is_never_called_regular():
    """The Laplacians (singular, exactly on the boundary), scaled rows and columns of them (still
    singular), and the same with the smallest radius the test could still confuse with none."""
    rng = np.random.default_rng(1)
    for _ in range(400):
        n = int(rng.integers(2, 13))
        L = laplacian(rng, n)
        D1, D2 = np.diag(rng.uniform(0.5, 2.0, n)), np.diag(rng.uniform(0.5, 2.0, n))
        S = D1 @ L @ D2  # singular; its computed entries are within rounding of a singular matrix
        for rad in (np.abs(S) * 1e-13 + 1e-300, np.abs(S) * 1e-6, np.full((n, n), 1e-3)):
            assert not T.h_matrix(interval(S, rad)), (n, rad.max())


def test_matrices_drawn_from_a_proven_set_are_nonsingular():
    """Where the test holds, every vertex matrix drawn (each entry at an end of its interval, and
    points inside) has an exact determinant of one sign: the set is regular (and connected)."""
    rng = np.random.default_rng(2)
    proven = 0
    for _ in range(300):
        n = int(rng.integers(2, 6))
        mid = np.eye(n) + rng.normal(size=(n, n)) * rng.uniform(0.05, 0.5)
        rad = np.abs(rng.normal(size=(n, n))) * rng.uniform(0.01, 0.3)
        A = interval(mid, rad)
        if not T.h_matrix(A):
            continue
        proven += 1
        signs = set()
        for _ in range(20):
            pick = rng.integers(0, 3, size=(n, n))  # lower end, upper end, or a point inside
            M = np.where(pick == 0, A[..., 0], np.where(pick == 1, A[..., 1], mid + rad * rng.uniform(-1, 1, (n, n))))
            det = exact_det([[Fraction(v) for v in row] for row in M])
            assert det != 0
            signs.add(det > 0)
        assert len(signs) == 1
    assert proven > 30, proven


def exact_det(M):
    n = len(M)
    M = [row[:] for row in M]
    det = Fraction(1)
    for c in range(n):
        p = next((r for r in range(c, n) if M[r][c] != 0), None)
        if p is None:
            return Fraction(0)
        if p != c:
            M[c], M[p] = M[p], M[c]
            det = -det
        det *= M[c][c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            M[r] = [a - f * b for a, b in zip(M[r], M[c])]
    return det


def hull_of(points, pad):
    points = np.asarray(points)
    return np.stack([points.min(axis=0) - pad, points.max(axis=0) + pad], axis=1)


def test_injectivity_is_refused_on_a_box_holding_two_poses_with_the_same_lengths(mirror_robot):
    """The mirror robot's pose and its mirror image, and FAST's several solutions of one length vector:
    the subsystem takes equal values at two points of their hull, so the test must fail there,
    whatever point it is preconditioned at; on a box around one of them it holds."""
    reference, model = interval_model(mirror_robot)
    position, angles = np.array([0.1, -0.2, 1.6]), np.radians([4.0, -6.0, 10.0])
    mirror_position, mirror_angles = position * [1, 1, -1] + [0, 0, 4], angles * [-1, -1, 1]
    lengths = mirror_robot.inverse_kinematics_xyz(position, angles)
    np.testing.assert_allclose(mirror_robot.inverse_kinematics_xyz(mirror_position, mirror_angles), lengths, atol=1e-12)
    points = [cdprkit.pose_to_points(reference, p, cdprkit.rotation_xyz(a)).ravel()
              for p, a in ((position, angles), (mirror_position, mirror_angles))]
    box = hull_of(points, 0.01)
    # (at their middle every reference point lies in the anchors' plane: no square subsystem there)
    for at in (points[0], points[1], 0.75 * points[0] + 0.25 * points[1]):
        assert not T.subsystem_injective(model, lengths, 0.0, box, at)[0]
    assert T.subsystem_injective(model, lengths, 0.0, hull_of(points[:1], 0.001), points[0])[0]  # 1 % of the platform

    fast = cdprkit.Geometry.from_yaml(GEOMETRIES / "fast-telescope.yaml")
    reference, model = interval_model(fast)
    positions, angles = cdprkit.sample_poses(fast.workspace, 1, seed=7)
    lengths = fast.inverse_kinematics_xyz(positions[0], angles[0])
    result = cdprkit.solve(fast, lengths)  # test_claims_codac re-proves these four
    assert result.status == "multiple" and len(result.solutions) >= 2
    zeros = [s.box.mean(axis=1) for s in result.solutions]
    for k in range(1, len(zeros)):
        box = hull_of([zeros[0], zeros[k]], 0.0)
        for at in (zeros[0], zeros[k]):
            assert not T.subsystem_injective(model, lengths, 0.0, box, at)[0]


@pytest.fixture(scope="module")
def fast_wide_regions():
    """FAST poses in boxes of +-0.5 m (7.7 % of its 6.5 m platform radius) around their reference
    points, the pose off the middle by up to 0.3 m: the certified path's situation with a network
    guess that far off, wider than a Krawczyk domain."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "fast-telescope.yaml")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace.scaled(0.9, 0.9), 12, seed=3)
    lengths = geometry.inverse_kinematics_xyz(positions, angles)
    truth = cdprkit.pose_to_points(reference, positions, cdprkit.rotation_xyz(angles)).reshape(len(positions), -1)
    offset = np.random.default_rng(4).uniform(-0.3, 0.3, truth.shape)
    regions = np.stack([truth + offset - 0.5, truth + offset + 0.5], axis=-1)
    return geometry, lengths, truth, regions


def test_wide_regions_are_decided_in_one_box_with_the_pose_enclosed(fast_wide_regions):
    geometry, lengths, truth, regions = fast_wide_regions
    wide, narrow = 0, 0
    for k in range(len(lengths)):
        with_widen = cdprkit.solve(geometry, lengths[k], region=regions[k], fast_proof=True)
        without = cdprkit.solve(geometry, lengths[k], region=regions[k], fast_proof=True, widen=False)
        for result in (with_widen, without):
            assert result.status == "unique", result.reason
            assert inside(result.solutions[0].box, truth[k])
        wide += with_widen.boxes
        narrow += without.boxes
        domains = [r.solutions[0].domain for r in (with_widen, without)]
        assert all(inside(d, truth[k]) for d in domains)
    assert wide < narrow, (wide, narrow)


def inside(box, x):
    return bool(np.all((box[:, 0] <= x) & (x <= box[:, 1])))
