"""The tolerance edge (docs/interval.md: S is every pose with all lengths within eps_i; whatever the
status, every point of S lies in a returned box, and `none` means S is empty).

Lengths are computed with mpmath at 50 digits, then every cable is put at +-eps (1 - 1e-9) from
them: the true pose stays in S by a hair, and for the all-plus and all-minus patterns S is a thin
sliver around it. No method or limit may answer `none` (or an inconsistency status), some returned
box must hold the true reference points (compared in mpmath), and a search stopped by a limit
says `undecided`. The thin cases are proven too (a minimax witness, cpp/include/cdprkit/minimax.hpp):
searches that a box limit (deterministic) rather than the clock bounds end `unique`. How long these
take is measured by tests/benchmarks/bench_tolerance.py, not here.
"""

from pathlib import Path

import mpmath
import numpy as np
import pytest

import cdprkit
from cdprkit import Workspace
from cdprkit.fk import interval_model

GEOMETRIES = Path(__file__).resolve().parent.parent / "geometries"
EPSILONS = (1e-4, 5e-4, 2e-3)
NOT_ALLOWED = {"none", "inconsistent", "invalid_input"}
LIMIT = 0.3  # seconds: the whole-region search may end undecided here instead of at the 60 s default
BOXES = 5000  # the local and fast-path searches need at most a few hundred boxes, thin cases included


def mp_rotation(angles):
    a, b, c = (mpmath.mpf(float(v)) for v in angles)
    Rx = mpmath.matrix([[1, 0, 0], [0, mpmath.cos(a), -mpmath.sin(a)], [0, mpmath.sin(a), mpmath.cos(a)]])
    Ry = mpmath.matrix([[mpmath.cos(b), 0, mpmath.sin(b)], [0, 1, 0], [-mpmath.sin(b), 0, mpmath.cos(b)]])
    Rz = mpmath.matrix([[mpmath.cos(c), -mpmath.sin(c), 0], [mpmath.sin(c), mpmath.cos(c), 0], [0, 0, 1]])
    return Rx * Ry * Rz


def mp_vector(values):
    return mpmath.matrix([mpmath.mpf(float(v)) for v in values])


def exact_pose(geometry, reference, position, angles):
    """Cable lengths and reference points of a pose (given as doubles) at 50 digits."""
    with mpmath.workdps(50):
        R, r = mp_rotation(angles), mp_vector(position)
        lengths = [mpmath.norm(mp_vector(a) - r - R * mp_vector(b)) for a, b in zip(geometry.anchors, geometry.platform_points)]
        points = [x for b in reference.points for x in (r + R * mp_vector(b))]
    return lengths, points


def edge_lengths(lengths, signs, eps):
    with mpmath.workdps(50):
        return np.array([float(L + int(s) * mpmath.mpf(eps) * (1 - mpmath.mpf("1e-9"))) for L, s in zip(lengths, signs)])


def holds(box, points) -> bool:
    return all(mpmath.mpf(float(lo)) <= x <= mpmath.mpf(float(hi)) for (lo, hi), x in zip(box, points))


def sign_patterns(m):
    rng = np.random.default_rng(15)
    return [np.ones(m), -np.ones(m), np.resize([1.0, -1.0], m), rng.choice([-1.0, 1.0], m)]


@pytest.fixture(scope="module")
def edge_cases():
    geometry = cdprkit.Geometry.from_yaml(GEOMETRIES / "ipanema3.yaml")
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace.centred_box(np.array([4.0, 4.0, 3.0]), 10), 1, seed=5)
    lengths, points = exact_pose(geometry, reference, positions[0], angles[0])
    cases = [(eps, signs, edge_lengths(lengths, signs, eps)) for eps in EPSILONS for signs in sign_patterns(geometry.num_cables)]
    return geometry, reference, positions[0], angles[0], points, cases


def test_interval_solver_at_the_tolerance_edge_never_says_none(edge_cases):
    geometry, reference, p, a, points, cases = edge_cases
    float_points = np.array([float(x) for x in points])
    local = Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1))
    guess = np.stack([float_points - 4e-4, float_points + 7e-4], axis=1)
    region = geometry.workspace.centred_box(np.array([4.0, 4.0, 3.0]), 10)
    settings = {
        "local": dict(region=local, max_boxes=BOXES),
        "certified fast path": dict(region=guess, fast_proof=True, max_boxes=BOXES),
        "whole region": dict(region=region, max_time_s=LIMIT),
        "box limit": dict(region=local, max_boxes=20),
        "time limit": dict(region=region, max_time_s=0.005),
        "widest, fifo": dict(region=local, bisector="widest", buffer="fifo", max_boxes=BOXES),
    }
    proven = {"local", "certified fast path", "widest, fifo"}
    statuses = set()
    for eps, signs, lengths in cases:
        for name, options in settings.items():
            result = cdprkit.solve(geometry, lengths, tolerance=eps, **options)
            where = (name, eps, signs.astype(int).tolist())
            assert result.status not in NOT_ALLOWED, (where, result.status, result.reason)
            assert any(holds(s.box, points) for s in result.solutions), where
            assert any(np.all((s.position_box[:, 0] <= p) & (p <= s.position_box[:, 1])) for s in result.solutions), where
            if "limit" in result.reason or (name == "box limit" and result.boxes >= 20):
                # a stopped search is undecided and returns its unexplored boxes
                assert result.status == "undecided" and "limit" in result.reason and result.solutions, where
            if name == "time limit":  # 5 ms cannot search the whole region
                assert result.status == "undecided" and "time limit" in result.reason, (where, result.status)
            if name in proven:  # every sign pattern, the thin all-plus and all-minus ones included
                assert result.status == "unique", (where, result.status, result.reason, result.boxes)
            statuses.add(result.status)
    assert "unique" in statuses


@pytest.mark.parametrize("method", ["certified", "nn-interval"])
def test_bundle_methods_at_the_tolerance_edge_never_say_none(ipanema3_bundle, method):
    bundle = ipanema3_bundle
    geometry = bundle.geometry
    reference, _ = interval_model(geometry)
    positions, angles = cdprkit.sample_poses(geometry.workspace.centred_box(np.array([4.0, 4.0, 3.0]), 10), 1, seed=6)
    lengths, _ = exact_pose(geometry, reference, positions[0], angles[0])
    for eps in EPSILONS:
        rows = np.array([edge_lengths(lengths, s, eps) for s in sign_patterns(geometry.num_cables)])
        for options in ({"max_boxes": BOXES}, {"max_boxes": 20}, {"max_boxes": BOXES, "enclose": False}):
            batch = bundle.solve_many(rows, method=method, tolerance=eps, threads=1, **options)
            for k in range(len(rows)):
                r = batch[k]
                assert r.status not in NOT_ALLOWED, (method, eps, k, options, r.status)
                if options["max_boxes"] == BOXES:  # proven, thin sign patterns included
                    assert r.status == "unique", (method, eps, k, options, r.status, r.reason)
                box = r.position_box
                assert box is not None and np.all((box[:, 0] <= positions[0]) & (positions[0] <= box[:, 1])), (method, eps, k, options)


def test_just_beyond_the_tolerance_edge_nothing_is_called_unique(edge_cases):
    """Every cable at +eps (1 + 1e-4) (or every one at -eps): no pose near the true one fits (the
    cables of IPAnema 3 pull in every direction, so no motion lengthens or shortens all of them
    together), so a witness there would be a wrong proof. The minimax fit comes as close as it can;
    its interval check must refuse it, and the enclose path proves `inconsistent`."""
    geometry, reference, p, a, points, _ = edge_cases
    float_points = np.array([float(x) for x in points])
    local = Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1))
    lengths, _ = exact_pose(geometry, reference, p, a)
    for eps in EPSILONS:
        for sign in (1, -1):
            with mpmath.workdps(50):
                beyond = np.array([float(L + sign * mpmath.mpf(eps) * (1 + mpmath.mpf("1e-4"))) for L in lengths])
            where = (eps, sign)
            for options in (dict(region=local, max_boxes=2000),
                            dict(region=np.stack([float_points - 4e-4, float_points + 7e-4], axis=1), fast_proof=True, max_boxes=2000)):
                result = cdprkit.solve(geometry, beyond, tolerance=eps, **options)
                assert result.status in {"none", "undecided"}, (where, result.status)
            box = np.stack([float_points - 7e-4, float_points + 7e-4], axis=1)
            assert cdprkit.solve(geometry, beyond, region=box, tolerance=eps, enclose=True).status == "inconsistent", where
