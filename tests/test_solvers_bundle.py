"""Solvers on a bundle (nn, nn-interval, interval, lm, certified) and `cdprkit bench`."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

import cdprkit
from cdprkit.apps.bench import format_table, run_bench
from cdprkit.cli import cli
from cdprkit.fk.certified import METHODS

CERTIFYING = ("certified", "nn-interval", "interval")


def region_poses(bundle, n, seed):
    geometry = bundle.geometry
    ws = geometry.workspace
    region = ws.centred_box(0.6 * (ws.position_max - ws.position_min), 8)
    positions, angles = cdprkit.sample_poses(region, n, seed)
    rotations = cdprkit.rotation_xyz(angles)
    return positions, rotations, geometry.inverse_kinematics(positions, rotations)


@pytest.fixture(params=["ipanema3_bundle", "other_robot_bundle"])
def bundle(request):
    return request.getfixturevalue(request.param)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_recovers_sampled_poses(bundle, method):
    n = 3 if method == "interval" else 40
    positions, rotations, lengths = region_poses(bundle, n, seed=11)
    result = bundle.solve_many(lengths, method=method)
    assert len(result) == n and result.method == method
    error = np.linalg.norm(result.position - positions, axis=1)
    if method == "nn":
        assert (result.status == "uncertified").all()
        # The calibrated bound holds for the network's guess (with its margin).
        assert error.max() < 4 * np.max(bundle.bound)
    elif method == "lm":
        assert (result.status == "converged").all()
        assert error.max() < 1e-7 and result.iterations.max() <= 10
    else:
        assert (result.status == "unique").all(), result.counts()
        assert error.max() < 1e-6
        lo, hi = result.position_box[..., 0], result.position_box[..., 1]
        assert np.all((lo <= positions) & (positions <= hi)), "the enclosure must contain the true pose"
        assert (result.enclosure_width <= 1e-5).all()
        assert (result.boxes >= 1).all()
    assert (result.time_s > 0).all()
    assert np.nanmax(result.max_residual) < (10 * np.max(bundle.bound) if method == "nn" else 1e-7)


def test_single_call_matches_the_batch(ipanema3_bundle):
    positions, rotations, lengths = region_poses(ipanema3_bundle, 3, seed=2)
    one = ipanema3_bundle.solve(lengths[1])
    assert one.method == "certified" and one.status == "unique" and one.certified
    np.testing.assert_allclose(one.position, positions[1], atol=1e-8)
    np.testing.assert_allclose(one.rotation, rotations[1], atol=1e-8)
    with pytest.raises(ValueError, match="expected 8 cable lengths"):
        ipanema3_bundle.solve(lengths[1][:7])


@pytest.mark.parametrize("method", ["certified", "nn-interval", "interval"])
def test_lengths_from_no_pose_are_proven_none(other_robot_bundle, method):
    _, _, lengths = region_poses(other_robot_bundle, 2, seed=3)
    lengths[:, 0] += 0.05  # 5 cm too long on one cable: no pose fits
    result = other_robot_bundle.solve_many(lengths, method=method)
    assert (result.status == "none").all(), result.counts()
    assert np.isnan(result.position).all()


def test_lm_says_it_did_not_converge(other_robot_bundle):
    _, _, lengths = region_poses(other_robot_bundle, 2, seed=3)
    lengths[:, 0] += 0.05
    result = other_robot_bundle.solve_many(lengths, method="lm")
    assert (result.status == "not_converged").all()
    assert (result.max_residual > 1e-3).all()


def test_a_start_beyond_the_bound_is_still_found_by_widening(ipanema3_bundle):
    positions, rotations, lengths = region_poses(ipanema3_bundle, 4, seed=5)
    points = cdprkit.pose_to_points(ipanema3_bundle.reference, positions, rotations)
    off = points + 6 * np.max(ipanema3_bundle.bound)  # every point outside its calibrated box
    for method in ("certified", "nn-interval"):
        result = ipanema3_bundle.solve_many(lengths, method=method, start_points=off)
        assert (result.status == "unique").all(), result.counts()
        np.testing.assert_allclose(result.position, positions, atol=1e-7)
        assert (result.boxes > 1).all()  # the first box was searched and found empty


def test_invalid_rows_do_not_stop_the_others(ipanema3_bundle):
    _, _, lengths = region_poses(ipanema3_bundle, 3, seed=6)
    lengths[0, 3] = np.nan
    lengths[2, 0] = -1.0
    for method in METHODS:
        result = ipanema3_bundle.solve_many(lengths, method=method)
        assert result.status[0] == "invalid_input" and "finite" in result.reason[0]
        assert result.status[2] == "invalid_input" and ">= 0" in result.reason[2]
        assert result.status[1] != "invalid_input"
        assert result[0].position is None
    with pytest.raises(ValueError, match="unknown method"):
        ipanema3_bundle.solve_many(lengths, method="magic")


def test_bench_rounds_keep_each_methods_fastest_round(ipanema3_bundle):
    report = run_bench(ipanema3_bundle, poses=4, seed=1, methods=("certified", "lm"), latency_poses=1, rounds=3)
    assert report["rounds"] == 3
    for entry in report["methods"].values():
        assert len(entry["round_avg_time_s"]) == 3
        assert entry["avg_time_s"] == min(entry["round_avg_time_s"])
        assert entry["solved"] == 4
    assert "fastest of 3 rounds" in format_table(report)


def test_bench_report_has_the_documented_fields(ipanema3_bundle):
    report = run_bench(ipanema3_bundle, poses=4, seed=1, methods=("certified", "lm", "nn"), latency_poses=2)
    assert set(report) >= {"machine", "poses", "seed", "methods"}
    fields = {"avg_time_s", "max_time_s", "avg_boxes", "max_boxes", "avg_iterations", "max_iterations",
              "solved", "unique", "max_position_error_m", "max_angle_error_deg"}
    for method, entry in report["methods"].items():
        assert fields <= set(entry)
        assert entry["solved"] == 4
    assert report["methods"]["lm"]["avg_boxes"] is None and report["methods"]["certified"]["avg_iterations"] is None
    assert report["methods"]["certified"]["unique"] == 4
    assert report["methods"]["certified"]["max_position_error_m"] < 1e-6
    assert "certified / lm time" in format_table(report)
    region = report["region"]
    np.testing.assert_allclose(np.subtract(region["position_max"], region["position_min"]), [4, 4, 3])
    np.testing.assert_allclose(region["rotation_max_deg"], [10, 10, 10])
    assert "region: 4 x 4 x 3 m at" in format_table(report)


def test_bench_cli_writes_json_and_refuses_to_overwrite(ipanema3_bundle, tmp_path):
    out = tmp_path / "bench.json"
    args = ["bench", str(ipanema3_bundle.path), "--poses", "3", "--methods", "certified,nn", "--json", str(out)]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["methods"]["certified"]["solved"] == 3
    again = CliRunner().invoke(cli, args)
    assert again.exit_code == 1 and "already exists" in again.output
    bad = CliRunner().invoke(cli, ["bench", str(ipanema3_bundle.path), "--methods", "fast"])
    assert bad.exit_code == 2 and "unknown method" in bad.output


def test_noisy_lengths_with_a_tolerance_are_certified_in_one_box(ipanema3_bundle):
    """Lengths with 0.1 mm noise and a 0.5 mm tolerance: the poses that fit spread over millimetres,
    wider than the calibrated box, so the square subsystem's parametric test cannot hold. certified
    proves uniqueness by injectivity of all the equations on a box around the fit (one box, no
    branching), and the enclosure holds every pose that fits: the true one and perturbed ones."""
    import dataclasses

    from cdprkit.model.reference_points import pose_to_points

    tight = dataclasses.replace(ipanema3_bundle, bound=np.full_like(ipanema3_bundle.bound, 7e-4))
    positions, rotations, lengths = region_poses(tight, 10, seed=5)
    rng = np.random.default_rng(5)
    noisy = lengths + rng.normal(0, 1e-4, lengths.shape)
    tol = 5e-4
    start = pose_to_points(tight.reference, positions, rotations) + 3e-4  # a guess inside the bound
    result = tight.solve_many(noisy, start_points=start, tolerance=tol, max_time_s=5.0)
    assert (result.status == "unique").all(), result.counts()
    assert (result.boxes == 1).all()
    box = result.position_box
    for k in range(len(noisy)):
        # poses near the true one whose exact lengths are within the tolerance of the noisy ones
        p = positions[k] + rng.uniform(-6e-4, 6e-4, (4000, 3))
        r = cdprkit.rotation_xyz(rng.uniform(-6e-4, 6e-4, (4000, 3))) @ rotations[k]
        fits = np.all(np.abs(tight.geometry.inverse_kinematics(p, r) - noisy[k]) <= tol, axis=1)
        inside = np.all((box[k, :, 0] <= p) & (p <= box[k, :, 1]), axis=1)
        assert fits.sum() > 10 and inside[fits].all()
        assert np.all((box[k, :, 0] <= positions[k]) & (positions[k] <= box[k, :, 1]))
