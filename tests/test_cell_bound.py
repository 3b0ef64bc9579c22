"""The per-cell bound: each cell's held-out maximum with the margin, the uniform bound elsewhere."""

import numpy as np
import pytest

import cdprkit
from cdprkit.fk.cell_bound import CellBound, calibrate_cells
from cdprkit.train import train_bundle
from cdprkit.train.params import parse_pipeline


def test_cells_hold_their_own_maximum_and_fall_back_to_uniform():
    rng = np.random.default_rng(0)
    n, f = 4000, 4
    centre = rng.uniform(0, 1, (n, 3))
    points = centre[:, None, :] + rng.normal(0, 1e-3, (n, f, 3))
    # Errors grow towards x = 1: the uniform bound pays for that corner everywhere.
    error = np.abs(rng.normal(0, 1, (n, f, 3))) * (1e-4 + 1e-3 * centre[:, None, :1] ** 4)
    uniform = np.full((f, 3), error.max() * 1.25)
    cells, counts = calibrate_cells(points, error, per_axis=3, min_poses=100, widen=lambda v: v * 1.25)
    assert counts.sum() == n and cells.shape == (3, 3, 3)
    half = cells.half_widths(points, uniform)
    assert np.all(error <= half)                           # every held-out pose inside its own box
    assert np.all(half <= uniform)                         # never wider than the uniform bound
    assert np.median(half) < 0.5 * uniform.max()           # and much narrower where the error is small
    cell = cells.cell_of(points)
    for k in np.flatnonzero(counts >= 100)[:5]:
        assert np.isclose(cells.bound[k], 1.25 * error[cell == k].max())
    # Too few poses: the uniform bound.
    sparse, counts = calibrate_cells(points[:300], error[:300], 3, 100, lambda v: v * 1.25)
    assert np.all(~np.isfinite(sparse.bound[counts < 100]))
    assert np.allclose(sparse.half_widths(points[:300], uniform)[np.isin(sparse.cell_of(points[:300]), np.flatnonzero(counts < 100))], uniform.max())
    # Outside the grid (and NaN guesses): the uniform bound.
    far = points[:2] + 10.0
    assert np.all(cells.cell_of(far) == -1) and np.allclose(cells.half_widths(far, uniform), uniform)
    assert cells.cell_of(np.full((1, f, 3), np.nan))[0] == -1
    again = CellBound.from_dict(cells.to_dict())
    assert np.array_equal(again.half_widths(points, uniform), half)


def test_a_bundle_with_cells_certifies_and_old_style_bundles_still_load(tmp_path, ipanema3):
    text = ("name: cells\nsample: {train: 6000, test: 8000}\ntrain: {skip_degree: 2, hidden: [16], epochs: 1}\n"
            "calibrate: {cells: 2, cell_min_poses: 500}\nbundle: {generate_c: false}\n")
    train_bundle(ipanema3, parse_pipeline(text), tmp_path / "b", progress=False, threads=1)
    bundle = cdprkit.load_bundle(tmp_path / "b")
    assert bundle.cells is not None and bundle.cells.shape == (2, 2, 2)
    cells = bundle.manifest["bounds"]["cells"]
    assert cells["exceeded"] == 0 and cells["applied_max"] <= bundle.bound.max() + 1e-15
    assert "per cell: 2x2x2 cells" in bundle.summary()
    positions, angles = cdprkit.model.sampling.sample_poses(ipanema3.workspace.centred_box([4, 4, 3], 10), 5, 2)
    lengths = ipanema3.inverse_kinematics_xyz(positions, angles)
    guess = bundle.predict(lengths)
    assert np.allclose(guess.upper - guess.points, bundle.bound_for(guess.points))
    solved = bundle.solve_many(lengths, threads=1)
    assert list(solved.status) == ["unique"] * 5
    assert np.max(np.linalg.norm(solved.position - positions, axis=1)) < 1e-5
    # calibrate.cells: 0 writes no cells: the uniform bound, as bundles made before cells existed.
    train_bundle(ipanema3, parse_pipeline(text.replace("cells: 2,", "cells: 0,")), tmp_path / "u", progress=False, threads=1)
    uniform = cdprkit.load_bundle(tmp_path / "u")
    assert uniform.cells is None
    assert np.array_equal(uniform.bound_for(guess.points), np.broadcast_to(uniform.bound, guess.points.shape))
