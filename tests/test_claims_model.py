"""docs/interval.md, "What is solved": e_i bounds what the double-precision conversion matrix C
misses of the real platform points, and the targets enclose [l_i -+ eps_i]^2 and
[delta_pq -+ eps_0]^2 with delta_pq = ||b_p - b_q||. Oracle: mpmath at 60 digits on the same
doubles (C, b, anchors, poses), independent of the compiled core's interval arithmetic.
"""

from pathlib import Path

import mpmath
import numpy as np
import pytest

import cdprkit
from cdprkit._core import _testing
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
ROBOTS = sorted(p.stem for p in GEOMETRIES.glob("*.yaml"))
EPS0 = 1e-10  # min_tolerance


def mp(v):
    return mpmath.mpf(float(v))


def body_miss(reference, platform, i):
    """|| sum_k C_ik b_k - b_i || and |1 - sum_k C_ik|, exactly enough (60 digits)."""
    C, B = reference.conversion, reference.points
    f = reference.count
    d = [sum(mp(C[i, k]) * mp(B[k, c]) for k in range(f)) - mp(platform[i, c]) for c in range(3)]
    return mpmath.sqrt(sum(v * v for v in d)), abs(1 - sum(mp(C[i, k]) for k in range(f)))


@pytest.mark.parametrize("name", ROBOTS)
def test_model_error_bounds_what_the_conversion_matrix_misses(name):
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 5, seed=2)
    with mpmath.workdps(60):
        for i in range(geometry.num_cables):
            miss, defect = body_miss(reference, geometry.platform_points, i)
            assert miss <= mp(model.model_error[i]), (name, i, float(miss), model.model_error[i])
            # in the world frame, for real poses: sum_k C_ik P_k with P_k = r + R b_k misses the
            # attachment point r + R b_i by at most e_i = model_error_i + |1 - sum C_i| |r|
            for p, a in zip(positions, angles):
                R = cdprkit.rotation_xyz(a)
                Rm = mpmath.matrix([[mp(R[j, c]) for c in range(3)] for j in range(3)])
                r = mpmath.matrix([mp(v) for v in p])
                P = [r + Rm * mpmath.matrix([mp(v) for v in reference.points[k]]) for k in range(reference.count)]
                combined = sum((mp(reference.conversion[i, k]) * P[k] for k in range(reference.count)), mpmath.matrix(3, 1))
                attached = r + Rm * mpmath.matrix([mp(v) for v in geometry.platform_points[i]])
                world_miss = mpmath.norm(combined - attached)
                assert world_miss <= mp(model.model_error[i]) + defect * mpmath.norm(r) * (1 + mpmath.mpf("1e-30"))
    # and the bound is tight enough to mean something (it is added to every tolerance)
    assert np.all(model.model_error < 1e-13)


@pytest.mark.parametrize("name", ["ipanema3", "cogiro", "segesta"])
@pytest.mark.parametrize("tolerance", [0.0, 1e-4])
def test_targets_enclose_the_length_and_pair_distance_intervals(name, tolerance):
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / f"{name}.yaml")
    reference, model = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace, 3, seed=4)
    B = reference.points
    with mpmath.workdps(60):
        deltas = [mpmath.sqrt(sum((mp(B[p, c]) - mp(B[q, c])) ** 2 for c in range(3))) for p, q in reference.pairs]
        for lengths in geometry.inverse_kinematics_xyz(positions, angles):
            T = _testing.targets(model, lengths, tolerance)
            m = geometry.num_cables
            for i in range(m):
                eps = mp(max(tolerance, 0.0)) + mp(model.model_error[i])
                lo, hi = (mp(lengths[i]) - eps) ** 2, (mp(lengths[i]) + eps) ** 2
                assert mp(T[i, 0]) <= lo and hi <= mp(T[i, 1]), (name, i)
                # outward, but not by much: within a few ulps of the exact squares
                assert mp(T[i, 1]) - hi < 8 * mp(np.spacing(T[i, 1])) and lo - mp(T[i, 0]) < 8 * mp(np.spacing(T[i, 0]))
            for j, delta in enumerate(deltas):
                lo, hi = (delta - mp(EPS0)) ** 2, (delta + mp(EPS0)) ** 2
                assert mp(T[m + j, 0]) <= lo and hi <= mp(T[m + j, 1]), (name, reference.pairs[j])


def test_overlapping_proven_enclosures_make_the_result_undecided():
    """docs/interval.md: `undecided` when two proven enclosures overlap; `multiple` needs disjoint
    enclosures; proofs that a domain holds no solution leave `none`. No public input is known to
    produce overlapping proofs, so the solution set is fed them directly."""
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, model = interval_model(geometry)
    n = 3 * reference.count
    region = np.tile([-10.0, 10.0], (n, 1))

    def around(c, r):
        return np.stack([np.full(n, c - r), np.full(n, c + r)], axis=1)

    summary = lambda kinds, domains, boxes: _testing.summarize_proofs(model, region, kinds, domains, boxes)  # noqa: E731
    assert summary(["solution"], [around(0, 1)], [around(0, 1e-6)])[:2] == ("unique", "")
    # two solutions far apart, each box outside the other's domain: multiple
    assert summary(["solution"] * 2, [around(0, 1), around(5, 1)], [around(0, 1e-6), around(5, 1e-6)])[0] == "multiple"
    # overlapping enclosures, neither inside the other's domain (small domains): ambiguous
    status, reason, count = summary(["solution"] * 2, [around(0, 1e-3), around(1.5e-3, 1e-3)],
                                    [around(0, 1e-3), around(1.5e-3, 1e-3)])
    assert status == "undecided" and "overlap" in reason and count == 2
    # a box inside another proof's domain is the same solution, not a second one
    assert summary(["solution"] * 2, [around(0, 1), around(1e-7, 1)], [around(0, 1e-6), around(1e-7, 1e-6)])[0] == "unique"
    # a domain proven to hold no solution adds none
    assert summary(["empty"], [around(0, 1)], [around(0, 1e-6)])[0] == "none"
    assert summary(["empty", "solution"], [around(0, 1), around(5, 1)], [around(0, 1e-6), around(5, 1e-6)])[0] == "unique"
