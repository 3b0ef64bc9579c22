"""Any design, no code changes: the default pipeline sizes itself to the design, and every shipped design
trains (CI-sized) and certifies poses."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml

import cdprkit
from cdprkit.apps.bench import bench_region
from cdprkit.model.sampling import sample_poses
from cdprkit.train import train_bundle
from cdprkit.train.params import AUTO, default_pipeline, parse_pipeline
from cdprkit.train import sizing
from cdprkit.train.sizing import MAX_MONOMIALS, monomials, polynomial_bytes, polynomial_seconds, size_pipeline

ROOT = Path(__file__).resolve().parent.parent
GEOMETRIES = ROOT / "geometries"
# CI-sized: the default pipeline's rules, a tiny budget; no C source for the LM functions.
SMALL = "name: ci\nsizing:\n  training_seconds: {seconds}\nbundle:\n  generate_c: false\ntrain:\n  skip_reweightings: 0\n"


def design(cables: int, flat: bool = False, name: str | None = None) -> cdprkit.Geometry:
    """A fully constrained design with `cables` cables: anchors on an 8 x 6 x 4 m frame, a 1.8 x 1.2 x 0.8 m
    platform (flat: 1.8 x 1.2 m), points spread so that no two cables repeat each other; 7 or more cables."""
    corners = np.array(list(itertools.product([-4, 4], [-3, 3], [0, 4])), dtype=float)
    extra = np.array([[0, -3, 4], [0, 3, 4], [-4, 0, 0], [4, 0, 0], [0, -3, 0], [0, 3, 0], [-4, 0, 4], [4, 0, 4]], float)
    anchors = np.vstack([corners, extra])[:cables]
    half = np.array([0.9, 0.6, 0.0 if flat else 0.4])
    box = np.array(list(itertools.product([-1, 1], [-1, 1], [-1, 1])), dtype=float) * half
    mids = np.array([[0, -1, 1], [0, 1, 1], [-1, 0, -1], [1, 0, -1], [0, -1, -1], [0, 1, -1], [-1, 0, 1], [1, 0, 1]], float) * half
    box[:, 2] *= -1  # crossed, as IPAnema 3: upper anchors to lower platform points (the parallel layout is
    mids[:, 2] *= -1  # ill-conditioned: smallest singular value median 0.08 on 12 cables, 0.28 crossed)
    platform = np.vstack([box, mids])[:cables]
    workspace = cdprkit.Workspace.from_degrees([-1.5, -1.0, 1.2], [1.5, 1.0, 2.8], [-10] * 3, [10] * 3)
    return cdprkit.Geometry(name or f"design-{cables}{'-flat' if flat else ''}", anchors, platform, workspace)


@pytest.mark.parametrize("cables", range(6, 17))
@pytest.mark.parametrize("flat", [False, True])
def test_default_sizing_fits_every_design_within_the_budget(cables, flat):
    geometry = design(cables, flat)
    squared = parse_pipeline("name: s\ntrain: {features: squared}\n")  # the features pilot is tested below
    pipeline, reasons = size_pipeline(geometry, squared, outputs=9 if flat else 12)
    train, sample, budget = pipeline.params["train"], pipeline.params["sample"], pipeline.params["sizing"]
    assert AUTO not in (train["skip_degree"], train["hidden"], train["epochs"], sample["train"], sample["test"])
    count = monomials(cables, train["skip_degree"])
    assert 2 <= train["skip_degree"] <= 6 and count <= MAX_MONOMIALS
    assert polynomial_seconds(sample["train"], count, train["skip_reweightings"]) <= 0.6 * budget["training_seconds"] * 1.01
    assert polynomial_bytes(count) <= budget["memory_gb"] * 1e9
    assert sample["train"] >= 30 * count
    assert any(r.startswith("train.skip_degree") for r in reasons) and any(r.startswith("sample.train") for r in reasons)


def test_sizing_follows_the_design_and_the_budget(ipanema3):
    pipeline, _ = size_pipeline(ipanema3, default_pipeline(), outputs=12)
    # 8 cables: degree 6 (3003 monomials) on what 60 % of the budget affords, as docs/pipeline.md says.
    assert pipeline.params["train"]["skip_degree"] == 6 and pipeline.params["sample"]["train"] == 136_000
    assert pipeline.params["train"]["hidden"] == [64, 64] and pipeline.params["train"]["epochs"] == 30
    # The design the old fixed degree 5 refused (6188 monomials > 6000): degree 4 now.
    twelve, _ = size_pipeline(design(12), default_pipeline(), outputs=12)
    assert twelve.params["train"]["skip_degree"] == 4 and twelve.params["sample"]["train"] == 200_000
    sixteen, _ = size_pipeline(design(16), default_pipeline(), outputs=12)
    assert sixteen.params["train"]["skip_degree"] == 3
    # A smaller budget buys less, never more.
    small = parse_pipeline(SMALL.format(seconds=5))
    tiny, _ = size_pipeline(ipanema3, small, outputs=12)
    assert tiny.params["train"]["skip_degree"] < 5 and tiny.params["sample"]["train"] < 200_000
    # Explicit values are kept as they are, and a pipeline without `auto` is returned unchanged.
    fixed = parse_pipeline("name: fixed\nsample: {train: 1234}\ntrain: {skip_degree: 1}\n")
    resolved, _ = size_pipeline(ipanema3, fixed, outputs=12)
    assert resolved.params["sample"]["train"] == 1234 and resolved.params["train"]["skip_degree"] == 1
    quick = cdprkit.train.params.load_pipeline(ROOT / "pipelines" / "quick.yaml")
    assert size_pipeline(ipanema3, quick, outputs=12) == (quick, [])


def test_cost_model_errs_long_but_close_to_what_was_measured():
    # The rates are calibrated on bench_sizing.py's measurements: never below them times the margin (the
    # budget is a promise), never more than twice them (or the budget buys needlessly small fits).
    for cables, degree, samples, cpu, peak in sizing.MEASURED_FITS:
        count = monomials(cables, degree)
        assert sizing.TIME_MARGIN <= polynomial_seconds(samples, count, 2) / cpu <= 2.0, (cables, degree)
        assert 1.0 <= polynomial_bytes(count) / peak <= 1.2, (cables, degree)
    for cables, degree, rows, peak in sizing.MEASURED_EVALUATIONS:
        assert 1.0 <= sizing.evaluation_bytes(rows, monomials(cables, degree)) / peak <= 1.2, (cables, degree)
    train = default_pipeline().params["train"]
    for inputs, width, samples, seconds in sizing.MEASURED_EPOCHS:
        estimate = sizing.mlp_epoch_seconds(samples, inputs, dict(train, hidden=[width, width]), 12)
        assert sizing.TIME_MARGIN <= estimate / seconds <= 5.0, (inputs, width)


def test_memory_budget_decides_the_degree(ipanema3):
    # 8 cables at degree 6 needs about 1.3 GB for the fit (measured 1.26 GB): within the default 3 GB,
    # not within 1 GB, where the same time budget gets degree 5 (0.57 GB) on as many samples as it affords.
    default, _ = size_pipeline(ipanema3, default_pipeline(), outputs=12)
    assert polynomial_bytes(monomials(8, 6)) <= default.params["sizing"]["memory_gb"] * 1e9
    lean, reasons = size_pipeline(ipanema3, parse_pipeline("name: lean\nsizing: {memory_gb: 1.0}\n"), outputs=12)
    assert lean.params["train"]["skip_degree"] == 5 and lean.params["sample"]["train"] == 200_000
    assert any("GB peak" in line for line in reasons)
    # The calibrate stage evaluates the test split in row chunks, so it no longer caps the split: 30 % of
    # 136,000 poses (a CaRoCa run with them peaked at 2.05 GB in all, docs/pipeline.md "Peak memory").
    assert default.params["sample"]["test"] == 41_000 and lean.params["sample"]["test"] == 60_000
    for cables in range(6, 17):
        for degree in range(1, 7):
            count = monomials(cables, degree)
            assert sizing.evaluation_bytes(10**6, count) == sizing.evaluation_bytes(10**4, count) < polynomial_bytes(count)


def test_features_pilot_picks_plain_lengths_for_a_suspended_design(ipanema3):
    caroca = cdprkit.Geometry.from_yaml(GEOMETRIES / "caroca.yaml")
    pipeline, reasons = size_pipeline(caroca, default_pipeline(), outputs=12)
    assert pipeline.params["train"]["features"] == "lengths"
    assert reasons[0].startswith("train.features = lengths: pilot degree-2 fit, held-out maximum squared")
    pipeline, _ = size_pipeline(ipanema3, default_pipeline(), outputs=12)
    assert pipeline.params["train"]["features"] == "squared"


def test_auto_is_refused_where_it_means_nothing():
    with pytest.raises(cdprkit.PipelineError, match="train.learning_rate: expected a finite number"):
        parse_pipeline("name: x\ntrain: {learning_rate: auto}\n")
    with pytest.raises(cdprkit.PipelineError, match=r"sample.train: expected an integer, got 'many', or auto"):
        parse_pipeline("name: x\nsample: {train: many}\n")


def _certify_a_few(bundle, poses: int = 4, seed: int = 5):
    """Poses from the central region (the bench's), their lengths, and the certified solve of each."""
    region = bench_region(bundle.geometry.workspace)
    positions, angles = sample_poses(region, poses, seed)
    lengths = bundle.geometry.inverse_kinematics_xyz(positions, angles)
    result = bundle.solve_many(lengths, method="certified", threads=1)
    return positions, result


def _train_small(tmp_path, geometry_or_path, seconds: float = 1.0):
    result = train_bundle(geometry_or_path, parse_pipeline(SMALL.format(seconds=seconds)), tmp_path / "bundle",
                          progress=False, threads=1)
    return result, cdprkit.load_bundle(tmp_path / "bundle")


@pytest.mark.parametrize("name", sorted(p.name for p in GEOMETRIES.glob("*.yaml")))
def test_every_shipped_design_trains_small_and_certifies(tmp_path, name):
    result, bundle = _train_small(tmp_path, GEOMETRIES / name)
    assert any(line.startswith("train.skip_degree") for line in result.sizing)
    positions, solved = _certify_a_few(bundle)
    assert list(solved.status) == ["unique"] * len(positions), (solved.status, solved.reason)
    scale = np.max(np.abs(bundle.geometry.anchors))  # FAST is 300 m across: 1e-5 m accuracy is relative to that
    assert np.max(np.linalg.norm(solved.position - positions, axis=1)) < 1e-6 * max(scale, 10)


@pytest.mark.parametrize("cables, flat", [(12, False), (16, False), (7, True)])
def test_designs_outside_geometries_train_with_the_default_rules(tmp_path, cables, flat):
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(design(cables, flat).to_dict(), sort_keys=False))
    result, bundle = _train_small(tmp_path, path)
    assert bundle.network.spec.skip_degree >= 1
    assert "sized to the design" in result.summary() and "conditioning:" in result.summary()
    positions, solved = _certify_a_few(bundle)
    assert list(solved.status) == ["unique"] * len(positions), (solved.status, solved.reason)
    assert np.max(np.linalg.norm(solved.position - positions, axis=1)) < 1e-5
