"""Noisy lengths with a tolerance (certified, enclose path): a proven witness, an enclosure of every
consistent pose, `inconsistent` for lengths that no nearby pose fits, and the automatic tolerance."""

from __future__ import annotations

import numpy as np
import pytest

import cdprkit
from cdprkit.apps.simulate import Trajectory
from cdprkit.fk.certified import estimate_tolerance


def poses(bundle, n, seed):
    ws = bundle.geometry.workspace
    region = ws.centred_box(0.6 * (ws.position_max - ws.position_min), 8)
    positions, angles = cdprkit.sample_poses(region, n, seed)
    return positions, angles, bundle.geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))


def test_noisy_lengths_get_a_witness_and_an_enclosure_of_every_consistent_pose(ipanema3_bundle):
    geometry = ipanema3_bundle.geometry
    positions, angles, lengths = poses(ipanema3_bundle, 8, seed=2)
    rng = np.random.default_rng(2)
    tol = 2e-3
    noisy = lengths + rng.uniform(-0.9 * tol, 0.9 * tol, lengths.shape)  # the true pose is in S
    result = ipanema3_bundle.solve_many(noisy, tolerance=tol)
    assert (result.status == "unique").all(), result.counts()
    assert (result.boxes == 1).all() and result.tolerance == tol
    # the witness: the reported pose's lengths (plain numpy, independent of the solver) fit
    fitted = geometry.inverse_kinematics(result.position, result.rotation)
    assert np.all(np.abs(fitted - noisy) <= tol)
    assert np.allclose(result.residuals, fitted - noisy, atol=1e-12)
    pbox, abox = result.position_box, result.angle_box
    for k in range(len(noisy)):
        assert np.all((pbox[k, :, 0] <= positions[k]) & (positions[k] <= pbox[k, :, 1]))
        assert np.all((abox[k, :, 0] <= angles[k]) & (angles[k] <= abox[k, :, 1]))
        # poses drawn in a box 1.6 times as wide as the enclosure: those whose lengths are within
        # the tolerance all lie in the enclosure
        box = np.concatenate([pbox[k], abox[k]])
        centre, half = box.mean(axis=1), 0.8 * (box[:, 1] - box[:, 0])
        u = rng.uniform(centre - half, centre + half, (300_000, 6))
        p, a = u[:, :3], u[:, 3:]
        fits = np.all(np.abs(geometry.inverse_kinematics(p, cdprkit.rotation_xyz(a)) - noisy[k]) <= tol, axis=1)
        assert fits.sum() > 10
        assert np.all((pbox[k, :, 0] <= p[fits]) & (p[fits] <= pbox[k, :, 1]))
        assert np.all((abox[k, :, 0] <= a[fits]) & (a[fits] <= abox[k, :, 1]))
        # the enclosure is about as wide as the consistent poses spread, not the whole search box
        spread = p[fits].max(axis=0) - p[fits].min(axis=0)
        assert np.all(pbox[k, :, 1] - pbox[k, :, 0] < 4 * spread)


def test_lengths_within_the_tolerance_are_never_called_inconsistent(ipanema3_bundle):
    positions, angles, lengths = poses(ipanema3_bundle, 40, seed=3)
    rng = np.random.default_rng(3)
    for tol in (2e-4, 3e-3):
        noisy = lengths + tol * rng.choice([-0.999, 0.999], lengths.shape)  # at the edge of the tolerance
        result = ipanema3_bundle.solve_many(noisy, tolerance=tol)
        assert not (result.status == "inconsistent").any(), result.counts()
        # the poses that fit are very few here (every length at the edge): the least-squares pose
        # misses them, the minimax fit finds one, and the enclosure holds the true pose
        assert (result.status == "unique").all(), result.counts()
        box = result.position_box
        assert np.all((box[:, :, 0] <= positions) & (positions <= box[:, :, 1]))


def test_an_outlier_cable_is_inconsistent_and_named(ipanema3_bundle):
    _, _, lengths = poses(ipanema3_bundle, 16, seed=4)
    rng = np.random.default_rng(4)
    m = ipanema3_bundle.geometry.num_cables
    noisy = lengths + rng.normal(0, 1e-4, lengths.shape)
    cable = np.arange(len(noisy)) % m
    noisy[np.arange(len(noisy)), cable] += 0.03  # a slipped cable: 30 mm
    result = ipanema3_bundle.solve_many(noisy, tolerance=1e-3)
    assert (result.status == "inconsistent").all(), result.counts()
    assert (result.worst_cable == cable).all()
    assert np.all(np.isfinite(result.residuals)) and np.all(np.isfinite(result.position))  # the unproven fit
    assert not result[0].certified or result[0].status == "inconsistent"
    assert result[0].worst_cable == 0 and result[0].residuals.shape == (m,)


def test_compiled_statuses_and_fields_of_the_enclose_path(ipanema3_bundle):
    from cdprkit import _core
    from cdprkit.fk.interval import interval_model, solver_params

    geometry = ipanema3_bundle.geometry
    reference, model = interval_model(geometry)
    assert "inconsistent" in _core.STATUS_NAMES
    _, _, lengths = poses(ipanema3_bundle, 1, seed=5)
    guess = ipanema3_bundle.predict_points(lengths).reshape(-1)
    region = np.stack([guess - 1e-3, guess + 1e-3], axis=1)
    raw = model.solve(lengths[0] + 5e-4, region, solver_params({"enclose": True, "tolerance": 1e-3}))
    assert raw["status"] == "unique" and raw["searched"].shape == (6, 2) and raw["pose_box"].shape == (6, 2)
    assert np.all(raw["searched"][:, 0] <= raw["pose_box"][:, 0]) and np.all(raw["pose_box"][:, 1] <= raw["searched"][:, 1])
    assert raw["fit"].shape == (12,) and raw["boxes"] == 1
    far = model.solve(lengths[0] + np.array([0.05] + [0.0] * 7), region, solver_params({"enclose": True, "tolerance": 1e-3}))
    assert far["status"] == "inconsistent" and far["solutions"] == []


@pytest.mark.parametrize("sigma", [2e-4, 1e-3])
def test_auto_tolerance_is_within_2x_of_4_sigma_on_a_simulated_log(ipanema3_bundle, sigma):
    geometry = ipanema3_bundle.geometry
    positions, angles = Trajectory.random(geometry.workspace, seed=1).at(np.arange(3000) / 1000.0)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    noisy = lengths + np.random.default_rng(1).normal(0, sigma, lengths.shape)
    estimate = estimate_tolerance(ipanema3_bundle, noisy)
    assert 2 * sigma <= estimate <= 8 * sigma
    result = ipanema3_bundle.solve_many(noisy[:200], tolerance="auto")
    assert result.tolerance == pytest.approx(estimate_tolerance(ipanema3_bundle, noisy[:200]))
    assert (result.status == "unique").mean() > 0.95


def test_solve_cli_with_auto_tolerance_prints_and_uses_it(ipanema3_bundle, tmp_path):
    from click.testing import CliRunner

    from cdprkit.apps import simulate_log, solve_log
    from cdprkit.cli import cli

    sigma = 5e-4
    log = tmp_path / "noisy.mcap"
    simulate_log(ipanema3_bundle.geometry, log, samples=600, noise=sigma, seed=7)
    summary = solve_log(ipanema3_bundle, log, tmp_path / "out.mcap", tolerance="auto")
    assert summary.auto_tolerance and 2 * sigma <= summary.tolerance <= 8 * sigma
    assert summary.counts.get("unique", 0) > 550 and 0 <= summary.over_tolerance < 30
    assert "tolerance" in summary.describe() and "needed more" in summary.describe()
    run = CliRunner().invoke(cli, ["solve", str(ipanema3_bundle.path), str(log), "-o", str(tmp_path / "cli.mcap"),
                                   "--tolerance", "auto", "--no-progress"])
    assert run.exit_code == 0, run.output
    assert "(auto:" in run.output and f"{summary.tolerance * 1e3:.3f} mm" in run.output
    bad = CliRunner().invoke(cli, ["solve", str(ipanema3_bundle.path), str(log), "-o", str(tmp_path / "x.mcap"),
                                   "--tolerance", "loose"])
    assert bad.exit_code == 2 and "neither a number" in bad.output


def test_bench_cli_with_noise_and_tolerance(ipanema3_bundle, tmp_path):
    import json

    from click.testing import CliRunner

    from cdprkit.cli import cli

    out = tmp_path / "bench.json"
    run = CliRunner().invoke(cli, ["bench", str(ipanema3_bundle.path), "--poses", "20", "--methods", "certified,nn",
                                   "--noise", "0.0005", "--tolerance", "0.002", "--json", str(out)])
    assert run.exit_code == 0, run.output
    report = json.loads(out.read_text())
    assert report["noise_m"] == 5e-4 and report["tolerance_m"] == 2e-3
    certified = report["methods"]["certified"]
    assert sum(certified["statuses"].values()) == 20 and certified["statuses"].get("unique", 0) >= 19
    assert "statuses certified" in run.output and "noise 0.5 mm" in run.output


def test_solve_cli_prove_none_searches_the_whole_workspace_for_inconsistent_samples(ipanema3_bundle, tmp_path):
    from click.testing import CliRunner

    from cdprkit.apps import simulate_log
    from cdprkit.cli import cli

    log = tmp_path / "noisy.mcap"
    simulate_log(ipanema3_bundle.geometry, log, samples=12, noise=2e-3, seed=3)  # 2 mm noise ...
    base = ["solve", str(ipanema3_bundle.path), str(log), "--tolerance", "0.0001", "--max-time", "0.02", "--no-progress"]
    near = CliRunner().invoke(cli, base + ["-o", str(tmp_path / "near.mcap")])
    assert near.exit_code == 0, near.output
    assert "inconsistent" in near.output  # ... against a 0.1 mm tolerance: no pose fits near the guess
    whole = CliRunner().invoke(cli, base + ["-o", str(tmp_path / "whole.mcap"), "--prove-none"])
    assert whole.exit_code == 0, whole.output
    # the whole workspace is searched instead: none, or undecided where the 20 ms limit stops it
    assert "inconsistent" not in whole.output and ("undecided" in whole.output or " none " in whole.output)
    assert "--prove-none" in CliRunner().invoke(cli, ["solve", "--help"]).output
    other = CliRunner().invoke(cli, base + ["-o", str(tmp_path / "lm.mcap"), "--prove-none", "--method", "lm"])
    assert other.exit_code != 0 and "certified method only" in other.output and "Traceback" not in other.output
    assert not (tmp_path / "lm.mcap").exists()


def test_a_large_tolerance_enclosure_is_split_when_it_touches_the_searched_box(ipanema3_bundle):
    """At 8 mm (noise 2 mm on IPAnema 3) the mean-value form over the whole pose box leaves the
    enclosure touching the searched box U, and growing U only made it worse (hundreds of mm): the
    hull of a few contracted parts of it is interior to U. The hull must still hold every pose of S."""
    geometry = ipanema3_bundle.geometry
    positions, angles = Trajectory.random(geometry.workspace, seed=0).at(np.arange(0, 2000, 100) / 1000.0)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    tol = 8e-3
    rng = np.random.default_rng(11)
    noisy = lengths + rng.uniform(-0.9 * tol, 0.9 * tol, lengths.shape)  # the true pose is in S
    split = ipanema3_bundle.solve_many(noisy, tolerance=tol)
    plain = ipanema3_bundle.solve_many(noisy, tolerance=tol, enclose_splits=0)
    assert (split.status == "unique").all() and (plain.status == "unique").all()
    width = lambda r: r.position_box[:, :, 1] - r.position_box[:, :, 0]  # noqa: E731
    assert np.all(width(split) <= width(plain) * (1 + 1e-9))
    assert np.any(width(split).max(axis=1) < 0.5 * width(plain).max(axis=1))  # the blown-up ones
    assert split.injective.all()
    pbox, abox = split.position_box, split.angle_box
    for k in range(len(noisy)):
        assert np.all((pbox[k, :, 0] <= positions[k]) & (positions[k] <= pbox[k, :, 1]))
        assert np.all((abox[k, :, 0] <= angles[k]) & (angles[k] <= abox[k, :, 1]))
        # poses scattered about the true one (S is too thin in six dimensions for uniform draws to
        # hit it), some reaching beyond the hull: those within the tolerance lie in it
        box = np.concatenate([pbox[k], abox[k]])
        u = np.concatenate([positions[k], angles[k]]) + rng.normal(0, 0.15 * (box[:, 1] - box[:, 0]), (200_000, 6))
        fits = np.all(np.abs(geometry.inverse_kinematics(u[:, :3], cdprkit.rotation_xyz(u[:, 3:])) - noisy[k]) <= tol, axis=1)
        assert fits.sum() > 10
        assert np.all((pbox[k, :, 0] <= u[fits, :3]) & (u[fits, :3] <= pbox[k, :, 1]))
        assert np.all((abox[k, :, 0] <= u[fits, 3:]) & (u[fits, 3:] <= abox[k, :, 1]))
