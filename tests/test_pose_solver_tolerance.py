"""The compiled one-pose path and the tracker with a length tolerance (the enclose path, issue 11
with issue 13): bundle.solve(lengths, tolerance=...) in one C++ call gives solve_many's row."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import cdprkit
from cdprkit.apps.simulate import Trajectory


def poses(bundle, n, seed):
    ws = bundle.geometry.workspace
    region = ws.centred_box(0.6 * (ws.position_max - ws.position_min), 8)
    positions, angles = cdprkit.sample_poses(region, n, seed)
    return positions, angles, bundle.geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))


def noisy_samples(bundle, seed):
    """Gaussian noise at 0.1 and 1 mm (tolerance 4 sigma) with outliers: a slipped cable (30 mm)
    every fifth sample, and one at the tolerance's edge."""
    _, _, lengths = poses(bundle, 30, seed)
    rng = np.random.default_rng(seed)
    m = bundle.geometry.num_cables
    cases = []
    for sigma in (1e-4, 1e-3):
        noisy = lengths + rng.normal(0, sigma, lengths.shape)
        rows = np.arange(0, len(noisy), 5)
        noisy[rows, rows % m] += 0.03
        noisy[1] = lengths[1] + 4 * sigma * rng.choice([-0.999, 0.999], m)
        cases.append((noisy, 4 * sigma))
    return cases


def assert_same_row(one, row):
    """The compiled one-pose result against solve_many's row: the same statuses and figures; the
    pose comes from a rigid fit of the same reference points (quaternion vs SVD): rounding only."""
    assert (one.method, one.status, one.boxes, one.reason) == (row.method, row.status, row.boxes, row.reason)
    assert (one.worst_cable, one.injective, one.tolerance) == (row.worst_cable, row.injective, row.tolerance)
    for name in ("position_box", "angle_box"):
        a, b = getattr(one, name), getattr(row, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(a, b)
    for name in ("position", "rotation", "residuals"):
        a, b = getattr(one, name), getattr(row, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert one.max_residual == pytest.approx(row.max_residual, abs=1e-12, nan_ok=True)


def test_compiled_enclose_path_agrees_with_solve_many_row_by_row(ipanema3_bundle):
    seen = set()
    for noisy, tol in noisy_samples(ipanema3_bundle, seed=31):
        batch = ipanema3_bundle.solve_many(noisy, tolerance=tol, threads=1)
        for k in range(len(noisy)):
            one = ipanema3_bundle.solve(noisy[k], tolerance=tol)
            assert_same_row(one, batch[k])
            seen.add(one.status)
        outliers = np.arange(0, len(noisy), 5)
        assert (batch.status[outliers] == "inconsistent").all(), batch.counts()
        if tol < 1e-3:  # at 1 mm noise the fit of this robot sometimes names another cable (both paths)
            assert (batch.worst_cable[outliers] == outliers % ipanema3_bundle.geometry.num_cables).all()
    assert {"unique", "inconsistent"} <= seen


def test_compiled_enclose_result_fields(ipanema3_bundle):
    geometry = ipanema3_bundle.geometry
    positions, angles, lengths = poses(ipanema3_bundle, 3, seed=32)
    tol = 1e-3
    noisy = lengths + np.random.default_rng(32).uniform(-0.9 * tol, 0.9 * tol, lengths.shape)  # the true pose fits
    for k in range(3):
        r = ipanema3_bundle.solve(noisy[k], tolerance=tol)
        assert r.status == "unique" and r.certified and r.boxes == 1 and r.tolerance == tol
        # the witness's lengths fit (numpy, independent of the solver), and they are its residuals
        fitted = geometry.inverse_kinematics(r.position[None], r.rotation[None])[0]
        assert np.all(np.abs(fitted - noisy[k]) <= tol)
        np.testing.assert_allclose(r.residuals, fitted - noisy[k], rtol=0, atol=1e-12)
        assert r.max_residual == pytest.approx(np.max(np.abs(fitted - noisy[k])), abs=1e-12)
        assert np.all((r.position_box[:, 0] <= positions[k]) & (positions[k] <= r.position_box[:, 1]))
        assert np.all((r.angle_box[:, 0] <= angles[k]) & (angles[k] <= r.angle_box[:, 1]))
    slipped = noisy[0].copy()
    slipped[5] += 0.03
    r = ipanema3_bundle.solve(slipped, tolerance=tol)
    assert r.status == "inconsistent" and r.worst_cable == 5 and r.certified
    assert r.position is not None and np.isnan(r.position_box).all() and r.angle_box is None  # the unproven fit
    bad = noisy[0].copy()
    bad[2] = np.nan
    assert ipanema3_bundle.solve(bad, tolerance=tol).status == "invalid_input"


def test_a_geometry_tolerance_takes_the_compiled_enclose_path(ipanema3_bundle):
    geometry = dataclasses.replace(ipanema3_bundle.geometry, cable_length_tolerance=1e-3)
    bundle = dataclasses.replace(ipanema3_bundle, geometry=geometry)
    _, _, lengths = poses(bundle, 2, seed=33)
    noisy = lengths + 4e-4
    batch = bundle.solve_many(noisy, threads=1)
    for k in range(2):
        one = bundle.solve(noisy[k])
        assert one.tolerance == 1e-3 and one.residuals is not None
        assert_same_row(one, batch[k])


def test_tracker_with_a_tolerance_certifies_a_noisy_trajectory(ipanema3_bundle):
    geometry = ipanema3_bundle.geometry
    trajectory = Trajectory.random(geometry.workspace, seed=7, max_frequency=0.5)
    t = np.arange(200) * 1e-3
    positions, angles = trajectory.at(t)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    rng = np.random.default_rng(7)
    sigma, tol = 2e-4, 8e-4
    noisy = lengths + np.clip(rng.normal(0, sigma, lengths.shape), -0.9 * tol, 0.9 * tol)  # the true pose fits
    noisy[120, 3] += 0.03  # a slipped cable for one sample
    v = np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1)) / 1e-3
    w = np.max(np.sum(np.abs(np.diff(angles, axis=0)), axis=1)) / 1e-3
    tracker = ipanema3_bundle.tracker(max_speed=2 * v, max_angular_speed=2 * w, tolerance=tol)
    for k in range(len(t)):
        r = tracker.solve(noisy[k], t[k])
        if k == 120:
            assert r.status == "inconsistent" and r.worst_cable == 3, r.status
            continue
        assert r.status == "unique", (k, r.status, r.reason)
        assert r.tolerance == tol and r.residuals is not None
        assert np.all((r.position_box[:, 0] <= positions[k]) & (positions[k] <= r.position_box[:, 1]))
        assert np.all((r.angle_box[:, 0] <= angles[k]) & (angles[k] <= r.angle_box[:, 1]))
        fitted = geometry.inverse_kinematics(r.position[None], r.rotation[None])[0]
        assert np.all(np.abs(fitted - noisy[k]) <= tol)  # the witness
    # the first sample and the outlier (tracked box, then the network's) used the network
    assert tracker.fallbacks == 2 and tracker.tracked == len(t) - 2


def test_prove_inconsistent_off_stops_at_no_witness_and_changes_nothing_else(ipanema3_bundle):
    """prove_inconsistent=False (what a tracker's own box uses) gives undecided where the
    least-squares pose misses the tolerance, instead of proving that no pose fits; samples with a
    witness come out the same, bit for bit."""
    geometry = ipanema3_bundle.geometry
    positions, angles = cdprkit.sample_poses(geometry.workspace, 6, seed=1)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    lengths += np.random.default_rng(1).uniform(-4e-4, 4e-4, lengths.shape)
    lengths[::2, 2] += 0.02  # an outlier on every other sample
    full = ipanema3_bundle.solve_many(lengths, tolerance=1e-3)
    quick = ipanema3_bundle.solve_many(lengths, tolerance=1e-3, prove_inconsistent=False)
    assert list(full.status) == ["inconsistent", "unique"] * 3
    assert list(quick.status) == ["undecided", "unique"] * 3
    assert all("no witness" in reason for reason in quick.reason[::2])
    np.testing.assert_array_equal(full.position_box[1::2], quick.position_box[1::2])
    np.testing.assert_array_equal(full.position[1::2], quick.position[1::2])
