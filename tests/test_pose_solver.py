"""One pose in one compiled call (bundle.solve) and the streaming tracker (bundle.tracker)."""

from types import SimpleNamespace

import numpy as np
import pytest

import cdprkit
from cdprkit.apps.simulate import Trajectory


def region_poses(bundle, n, seed):
    ws = bundle.geometry.workspace
    region = ws.centred_box(0.6 * (ws.position_max - ws.position_min), 8)
    positions, angles = cdprkit.sample_poses(region, n, seed)
    rotations = cdprkit.rotation_xyz(angles)
    return positions, rotations, bundle.geometry.inverse_kinematics(positions, rotations)


def assert_same(one, batch):
    """The compiled single-pose path against solve_many's row: same solves, same figures."""
    assert (one.method, one.status, one.boxes, one.reason) == (batch.method, batch.status, batch.boxes, batch.reason)
    if batch.position is None:
        assert one.position is None and one.rotation is None and one.position_box is None
        assert np.isnan(one.max_residual) and np.isnan(batch.max_residual)
        return
    # The same solution box; only the rigid fit differs (quaternion vs SVD), by rounding.
    np.testing.assert_array_equal(one.position_box, batch.position_box)
    assert one.enclosure_width == batch.enclosure_width
    np.testing.assert_allclose(one.position, batch.position, rtol=0, atol=1e-12)
    np.testing.assert_allclose(one.rotation, batch.rotation, rtol=0, atol=1e-12)
    assert abs(one.max_residual - batch.max_residual) < 1e-12


@pytest.fixture(params=["ipanema3_bundle", "other_robot_bundle"])
def bundle(request):
    return request.getfixturevalue(request.param)


def test_single_pose_path_gives_the_batch_result(bundle):
    positions, _, lengths = region_poses(bundle, 30, seed=21)
    batch = bundle.solve_many(lengths, threads=1)
    for k in range(len(lengths)):
        one = bundle.solve(lengths[k])
        assert_same(one, batch[k])
        assert one.status == "unique" and one.certified and one.time_s > 0
        lo, hi = one.position_box[:, 0], one.position_box[:, 1]
        assert np.all((lo <= positions[k]) & (positions[k] <= hi))


def test_single_pose_path_widens_like_the_batch(other_robot_bundle):
    _, _, lengths = region_poses(other_robot_bundle, 2, seed=3)
    lengths[:, 0] += 0.05  # no pose fits: every widening step up to the workspace box runs
    batch = other_robot_bundle.solve_many(lengths, threads=1)
    for k in range(2):
        one = other_robot_bundle.solve(lengths[k])
        assert one.status == "none" and one.boxes > 1
        assert_same(one, batch[k])


def test_single_pose_path_options_and_bad_lengths(ipanema3_bundle):
    _, _, lengths = region_poses(ipanema3_bundle, 4, seed=22)
    bad = lengths.copy()
    bad[0, 2], bad[1, 3] = np.nan, -1.0
    batch = ipanema3_bundle.solve_many(bad, threads=1, tolerance=1e-4, max_time_s=5.0)
    for k in range(4):
        assert_same(ipanema3_bundle.solve(bad[k], tolerance=1e-4, max_time_s=5.0), batch[k])
    assert batch[0].status == batch[1].status == "invalid_input"
    with pytest.raises(ValueError, match="expected 8 cable lengths"):
        ipanema3_bundle.solve(lengths[0][:7])
    with pytest.raises(ValueError, match="unknown solver option 'max_box'"):
        ipanema3_bundle.solve(lengths[0], max_box=3)


def speed_limits(trajectory: Trajectory) -> tuple[float, float]:
    """Bounds of the trajectory's speed (m/s) and angular speed (rad/s) from its sinusoids."""
    ws = trajectory.workspace
    half = 0.5 * trajectory.margin * np.concatenate([ws.position_max - ws.position_min, ws.rotation_max - ws.rotation_min])
    rate = half * np.sum(trajectory.amplitudes * 2 * np.pi * trajectory.frequencies, axis=1)
    # angular velocity = sum of the XYZ angle rates times unit axes: at most the sum of the rates
    return float(np.linalg.norm(rate[:3])), float(np.sum(rate[3:]))


def test_tracker_agrees_with_solve_along_a_trajectory(bundle):
    trajectory = Trajectory.random(bundle.geometry.workspace, seed=5, max_frequency=0.5)
    t = np.arange(300) * 1e-3  # 1 kHz
    positions, angles = trajectory.at(t)
    rotations = cdprkit.rotation_xyz(angles)
    lengths = bundle.geometry.inverse_kinematics(positions, rotations)
    v, w = speed_limits(trajectory)
    tracker = bundle.tracker(max_speed=1.2 * v, max_angular_speed=1.2 * w)
    for k in range(len(t)):
        result = tracker.solve(lengths[k], t[k])
        assert result.status == "unique" and result.certified, result.reason
        lo, hi = result.position_box[:, 0], result.position_box[:, 1]
        assert np.all((lo <= positions[k]) & (positions[k] <= hi)), "the enclosure must hold the true pose"
        if k % 50 == 0:
            direct = bundle.solve(lengths[k])
            np.testing.assert_allclose(result.position, direct.position, rtol=0, atol=1e-8)
            np.testing.assert_allclose(result.rotation, direct.rotation, rtol=0, atol=1e-8)
    assert tracker.fallbacks == 1 and tracker.tracked == len(t) - 1  # only the first sample used the network


def straight_line(bundle, speed, n, reverse_at):
    """Times (1 kHz), positions and lengths of a pure translation at `speed` (m/s) along x through
    the workspace centre, turning back at sample `reverse_at`."""
    ws = bundle.geometry.workspace
    centre = 0.5 * (ws.position_min + ws.position_max)
    t = np.arange(n) * 1e-3
    s = speed * np.minimum(t, 2 * t[reverse_at] - t)
    positions = centre + np.outer(s - s.mean(), [1.0, 0.0, 0.0])
    rotations = cdprkit.rotation_xyz(np.tile(0.5 * (ws.rotation_min + ws.rotation_max), (n, 1)))
    return t, positions, bundle.geometry.inverse_kinematics(positions, rotations)


def test_tracker_proves_poses_near_the_edge_of_its_box_in_one_test(ipanema3_bundle):
    """On this stretch of bench_tracker.py's trajectory (seed 0, 0.69-0.76 s, its limits) the new
    pose lies near the edge of the box the limits allow around the last one: there the one-box
    Krawczyk test fails and, without the wide-domain proof (widen=False) and with the subsystem
    chosen afresh each time by Gram-Schmidt (reuse_rows=False, model_rows=False), the branch and bound runs (predict=False, the box
    before). Centred on the predicted pose, the box, which still holds the limits' box, is decided
    by that one test; with the wide-domain proof (the default) the box around the last pose is
    decided at once as well (Krawczyk near the pose, injectivity over the rest of the box). The
    tracker's default keeps the last subsystem, and that one proves every pose here at once too."""
    geometry = ipanema3_bundle.geometry
    t = np.arange(690, 760) * 1e-3
    positions, angles = Trajectory.random(geometry.workspace, seed=0).at(t)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))

    def tracked(**options):
        """The stretch through a fresh tracker: every pose unique and enclosed, every one but the first tracked."""
        tracker = ipanema3_bundle.tracker(max_speed=2.13, max_angular_speed=0.33, **options)
        for k in range(len(t)):
            result = tracker.solve(lengths[k], t[k])
            assert result.status == "unique", result.reason
            lo, hi = result.position_box[:, 0], result.position_box[:, 1]
            assert np.all((lo <= positions[k]) & (positions[k] <= hi))
        assert tracker.tracked == len(t) - 1
        return tracker

    counts = {}
    for predict, widen in ((False, False), (True, False), (False, True)):
        counts[predict, widen] = tracked(predict=predict, widen=widen, reuse_rows=False, model_rows=False).at_once
    assert counts[False, False] < 0.5 * (len(t) - 1), counts  # the edge case is real on this stretch
    assert counts[True, False] == len(t) - 1, counts  # every tracked pose proven by the first test
    assert counts[False, True] == len(t) - 1, counts  # ... or by the wide-domain proof
    for predict in (False, True):  # the default, the subsystem kept while it stays good
        assert tracked(predict=predict).at_once == len(t) - 1


def test_tracker_box_still_holds_what_the_limits_allow_when_the_motion_turns(ipanema3_bundle):
    """A reversal at the speed limit: the prediction points the wrong way by 2 v dt, but the box
    searched holds the limits' box, so the pose is still tracked and enclosed."""
    t, positions, lengths = straight_line(ipanema3_bundle, 2.0, 60, reverse_at=30)
    tracker = ipanema3_bundle.tracker(max_speed=2.1, max_angular_speed=0.0)
    for k in range(len(t)):
        result = tracker.solve(lengths[k], t[k])
        assert result.status == "unique", result.reason
        lo, hi = result.position_box[:, 0], result.position_box[:, 1]
        assert np.all((lo <= positions[k]) & (positions[k] <= hi))
    assert tracker.tracked == len(t) - 1 and tracker.fallbacks == 1


def test_tracker_certifies_jumps_beyond_its_limits(ipanema3_bundle):
    positions, rotations, lengths = region_poses(ipanema3_bundle, 3, seed=23)
    tracker = ipanema3_bundle.tracker(max_speed=0.5, max_angular_speed=0.5)
    times = [0.0, 0.001, 0.001, 0.0005]  # a jump of metres in 1 ms, then time going back
    for k, t in zip([0, 1, 2, 0], times):
        result = tracker.solve(lengths[k], t)
        assert result.status == "unique", result.reason
        lo, hi = result.position_box[:, 0], result.position_box[:, 1]
        assert np.all((lo <= positions[k]) & (positions[k] <= hi))
        np.testing.assert_allclose(result.position, positions[k], atol=1e-7)
    assert tracker.fallbacks == 4 and tracker.tracked == 0
    with pytest.raises(ValueError, match="max_speed"):
        ipanema3_bundle.tracker(max_speed=-1.0, max_angular_speed=0.5)


@pytest.mark.parametrize("f", [3, 4])
def test_rigid_fit_is_the_least_squares_fit_of_points_to_pose(f):
    """Horn's quaternion fit (C++) against the SVD fit (points_to_pose): the same least-squares
    problem, so the same pose, for exact and for perturbed points, planar and spatial."""
    from cdprkit import _core
    from cdprkit.model.reference_points import points_to_pose

    rng = np.random.default_rng(f)
    body = rng.normal(0, 0.4, (f, 3))
    positions = rng.uniform(-2, 2, (200, 3))
    rotations = cdprkit.rotation_xyz(rng.uniform(-np.pi, np.pi, (200, 3)))
    exact = positions[:, None, :] + np.einsum("nij,kj->nki", rotations, body)
    for noise in (0.0, 1e-3, 0.05):
        points = np.ascontiguousarray(exact + rng.normal(0, noise, exact.shape))
        position, rotation = _core.rigid_fit(np.ascontiguousarray(body), points)
        want_position, want_rotation = points_to_pose(SimpleNamespace(points=body), points)  # reads .points only
        np.testing.assert_allclose(rotation, want_rotation, rtol=0, atol=1e-9)
        np.testing.assert_allclose(position, want_position, rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-12)
        if noise == 0.0:
            np.testing.assert_allclose(rotation, rotations, rtol=0, atol=1e-12)


def test_rigid_fit_where_the_rotation_is_not_unique():
    """Collinear body points leave the turn about their line free, and coincident ones every turn:
    the largest eigenvalue of Horn's matrix is repeated, the fast eigenvector (characteristic
    polynomial and adjugate) is refused and the Jacobi rotations decide. The result is still a
    rotation that maps the body onto the points (any such rotation is a least-squares fit)."""
    from cdprkit import _core

    rotation = cdprkit.rotation_xyz(np.array([[0.3, -0.2, 0.5]]))[0]
    for body in (np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]), np.zeros((4, 3))):
        points = np.ascontiguousarray((body @ rotation.T + [1.0, 2.0, 3.0])[None])
        position, fitted = _core.rigid_fit(body, points)
        np.testing.assert_allclose(fitted[0] @ fitted[0].T, np.eye(3), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(fitted[0]), 1.0, atol=1e-12)
        np.testing.assert_allclose(body @ fitted[0].T + position[0], points[0], rtol=0, atol=1e-12)
    # A half turn (a quaternion with w = 0) is a simple eigenvalue: the fast path gives it exactly.
    body = np.random.default_rng(5).normal(0, 0.4, (4, 3))
    half_turn = np.diag([1.0, -1.0, -1.0])
    position, fitted = _core.rigid_fit(body, np.ascontiguousarray((body @ half_turn.T)[None]))
    np.testing.assert_allclose(fitted[0], half_turn, rtol=0, atol=1e-12)


def test_single_pose_path_uses_the_per_cell_bound_like_the_batch(ipanema3_bundle):
    """A per-cell bound (fk/cell_bound.py) sets the first box in both paths: cells narrower than
    the network's error make that box empty, so the widening runs too."""
    import dataclasses

    from cdprkit.fk.cell_bound import CellBound

    positions, _, lengths = region_poses(ipanema3_bundle, 40, seed=24)
    centroids = ipanema3_bundle.predict_points(lengths).mean(axis=1)
    lower, upper = centroids.min(axis=0), centroids.max(axis=0)
    small = 1e-3 * float(np.max(ipanema3_bundle.bound))  # far below the network's error
    cells = CellBound(lower, upper, (2, 2, 2), np.array([small, np.nan, 0.5 * np.max(ipanema3_bundle.bound), small,
                                                         np.nan, 0.8 * np.max(ipanema3_bundle.bound), small, np.nan]))
    bundle = dataclasses.replace(ipanema3_bundle, cells=cells)
    batch = bundle.solve_many(lengths, threads=1)
    widened = 0
    for k in range(len(lengths)):
        one = bundle.solve(lengths[k])
        assert_same(one, batch[k])
        assert one.status == "unique"
        widened += one.boxes > 1
    assert widened > 0  # some guesses fell in the narrow cells and needed the widening
    uniform = [ipanema3_bundle.solve(lengths[k]).boxes for k in range(len(lengths))]
    assert uniform != [int(v) for v in batch.boxes]  # so the cells did decide those boxes


def test_reusing_the_square_subsystem_keeps_statuses_and_enclosures(ipanema3_bundle):
    """reuse_rows (set by the tracker): each fast proof of one workspace (one thread) starts from the
    last solve's square subsystem, kept while its Newton pivots stay good, chosen again otherwise;
    poses far apart need both. Any subsystem gives a sound proof: the statuses must be the same as
    with a fresh choice every time, the enclosures as narrow up to rounding and hold the true pose."""
    from cdprkit.fk.certified import solve_many

    positions, _, lengths = region_poses(ipanema3_bundle, 60, seed=3)
    fresh = solve_many(ipanema3_bundle, lengths, threads=1)
    reused = solve_many(ipanema3_bundle, lengths, threads=1, reuse_rows=True)
    assert list(fresh.status) == list(reused.status) == ["unique"] * len(lengths)
    # (the box counts may differ: whether a wide box's proof needs bisecting depends on the subsystem)
    lo, hi = reused.position_box[..., 0], reused.position_box[..., 1]
    assert np.all((lo <= positions) & (positions <= hi)), "every enclosure must hold the true pose"
    widths = [r.position_box[..., 1] - r.position_box[..., 0] for r in (fresh, reused)]
    # Another subsystem reaches another rounding floor (about 5 nm here, either way): as narrow up to a
    # small factor, and far below the solver's accuracy.
    assert np.all(widths[1] <= 4.0 * widths[0]) and np.all(widths[0] <= 4.0 * widths[1])
    assert np.all(widths[1] < 1e-7)
    np.testing.assert_allclose(reused.position, fresh.position, rtol=0, atol=1e-9)


def test_result_of_is_the_dataclass_result():
    """Result.of (bundle.solve's fast constructor) builds what Result(...) builds, and refuses what
    Result(...) refuses: a misspelt field, a missing status."""
    from cdprkit.fk.results import Result

    values = dict(status="unique", method="certified", position=np.arange(3.0), boxes=1, time_s=1e-5, tolerance=0.0)
    fast, slow = Result.of(**values), Result(**values)
    assert repr(fast) == repr(slow) and fast.certified and fast.enclosure_width is not None
    with pytest.raises(TypeError):
        Result.of(status="unique", positon=np.arange(3.0))
    with pytest.raises(TypeError):
        Result.of(method="certified")
    with pytest.raises(AttributeError):  # still frozen
        fast.status = "none"


def test_compiled_result_is_the_dataclass_result(bundle):
    """The compiled one-pose call's Result (made in C++: every field in its __dict__, past the
    frozen __setattr__) is what Result(...) gives for the same fields, on both paths (exact
    lengths, a tolerance), and stays frozen; from_state refuses a dict without every field."""
    from cdprkit.fk.results import Result

    solver = bundle._pose_solver
    ws = bundle.geometry.workspace
    centre = 0.5 * (np.asarray(ws.position_min) + np.asarray(ws.position_max))
    lengths = bundle.geometry.inverse_kinematics(centre[None], np.eye(3)[None])[0]
    for tolerance in (None, 1e-3):
        fast = solver._compiled.solve(lengths, solver.params(tolerance))
        assert type(fast) is Result and list(vars(fast)) == [f for f in Result.__dataclass_fields__]
        slow = Result(**{name: getattr(fast, name) for name in fast.__dataclass_fields__})
        assert repr(fast) == repr(slow) and fast == slow and fast.status == "unique"
        assert (fast.residuals is None) == (tolerance is None) and isinstance(fast.boxes, int)
        with pytest.raises(AttributeError):  # still frozen
            fast.status = "none"
    with pytest.raises(TypeError):
        Result.from_state({"status": "unique"})


def test_solve_options_are_built_once_and_still_checked(ipanema3_bundle):
    """bundle.solve with options reuses their compiled form (the same object for the same options),
    and a bad option is refused every time, not remembered."""
    solver = ipanema3_bundle._pose_solver
    first = solver._cached_params(1e-3, 1e-6, {"widen": False})
    assert solver._cached_params(1e-3, 1e-6, {"widen": False}) is first
    assert solver._cached_params(2e-3, 1e-6, {"widen": False}) is not first
    assert first.tolerance == 1e-3 and first.widen is False
    for _ in range(2):
        with pytest.raises(ValueError, match="must be a bool"):
            solver._cached_params(1e-3, 1e-6, {"widen": "yes"})
        with pytest.raises(ValueError, match="unknown solver option"):
            solver._cached_params(1e-3, 1e-6, {"no_such_option": 1})
