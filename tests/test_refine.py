"""The second training pass (cdprkit/train/refine.py): it retrains where the first fit is poor and the
budget affords it, says what it chose and why, improves the held-out maximum, and leaves good fits alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit.train import parse_pipeline, stage_keys, train_bundle
from cdprkit.train import refine as rf
from cdprkit.train import stages as st

ROOT = Path(__file__).resolve().parent.parent
# A first model that is too small on purpose (a quadratic on 6,000 poses: ~3 cm on IPAnema 3) with
# a 20 s budget it uses a fraction of.
SMALL = ("name: small\nsample: {{train: 6000, test: 4000}}\n"
         "train: {{skip_degree: {degree}, hidden: [16], epochs: 2, features: squared}}\n"
         "refine: {{enabled: {enabled}, poses: 4000}}\nsizing: {{training_seconds: 20}}\nbundle: {{generate_c: false}}\n")


def small(degree: int = 2, enabled: bool = True):
    return parse_pipeline(SMALL.format(degree=degree, enabled=str(enabled).lower()))


@pytest.fixture(scope="module")
def too_small(tmp_path_factory, ipanema3):
    """The too-small first model, trained with the second pass and without it (one cache)."""
    root = tmp_path_factory.mktemp("refine")
    first = train_bundle(ipanema3, small(enabled=False), root / "first", progress=False, threads=1)
    refined = train_bundle(ipanema3, small(), root / "refined", progress=False, threads=1)
    return root, first, refined


def test_a_too_small_first_model_triggers_the_second_pass_and_it_improves_the_held_out_max(too_small):
    root, first, refined = too_small
    # Enabling the pass reran it and what reads it, not the first fit (the cache is keyed on what each reads).
    assert refined.ran == ["refine", "calibrate", "bundle"]
    assert "polynomial degree 2 -> 3" in refined.refine and "kept" in refined.refine
    assert "refine: second pass: held-out maximum" in refined.summary()
    record = refined.manifest["refine"]
    assert record["choice"] == "degree" and record["kept"] == "refined"
    assert record["refined_max"] < record["first_max"]
    # Judged on the calibration test split, which the pass never saw: the bundle's test max dropped.
    assert refined.manifest["errors"]["max"] < 0.5 * first.manifest["errors"]["max"]
    bundle = cdprkit.load_bundle(root / "refined")
    assert bundle.network.spec.skip_degree == 3
    assert first.manifest["refine"]["reason"] == "no second pass: refine.enabled is false"
    # The retrain's time counts in the training time.
    assert refined.manifest["training"]["seconds"] > first.manifest["training"]["seconds"]


def test_a_good_first_fit_does_not_trigger_it(tmp_path, ipanema3):
    result = train_bundle(ipanema3, small(degree=3), tmp_path / "b", progress=False, threads=1)
    assert result.refine.startswith("no second pass: held-out maximum") and "<=" in result.refine
    assert result.manifest["refine"]["choice"] == "none" and result.manifest["refine"]["refined_max"] is None
    cache = tmp_path / ".cache"
    keys = {s.name: s.key for s in result.stages}
    same = [(cache / stage / keys[stage] / st.NETWORK_FILE).read_bytes() for stage in ("train", "refine")]
    assert same[0] == same[1]  # the first network, unchanged


def test_the_pass_key_reads_its_section_and_the_budget(ipanema3):
    text = (ROOT / "geometries" / "ipanema3.yaml").read_text()
    base, payloads = stage_keys(ipanema3, small(), text)
    assert set(payloads["refine"]["params"]) == {"refine", "sizing", "train", "sample"}
    for changed in (SMALL.replace("poses: 4000", "poses: 3000"), SMALL.replace("training_seconds: 20", "training_seconds: 30")):
        keys, _ = stage_keys(ipanema3, parse_pipeline(changed.format(degree=2, enabled="true")), text)
        assert [s for s in base if keys[s] != base[s]] == ["refine", "calibrate", "bundle"]


def _first(cell_max, maximum=0.05):
    return {"max": maximum, "mean": maximum / 10, "cell_max": cell_max, "cell_poses": [100] * len(cell_max)}


TRAIN = {"skip_degree": 2, "skip_reweightings": 0, "hidden": [16], "validation_fraction": 0.05, "epochs": 4}


def test_the_plan_spends_the_budget_where_the_error_is():
    spread = [0.04] * 26 + [0.05]
    hot = [0.01] * 25 + [0.05, 0.04]
    history = {"epochs_run": 2, "best_epoch": 0, "stopped_early": True}
    budget = {"training_seconds": 60.0, "memory_gb": 3.0}
    refine = {"target": 0.01, "concentration": 2.0}
    degree = rf.plan(_first(spread), history, 6000, 8, 12, TRAIN, refine, budget, scale=0.8)
    assert degree.choice == "degree" and degree.train["skip_degree"] == 3 and "spread over the workspace" in degree.reason
    samples = rf.plan(_first(hot), history, 6000, 8, 12, TRAIN, refine, budget, scale=0.8)
    assert samples.choice == "samples" and samples.cells == (25, 26) and samples.extra == 6000
    assert samples.estimated_s <= 60.0 and "concentrated (worst cell 5.0 x the median cell)" in samples.reason
    # A good fit, or no budget left: no pass, and the reason says which.
    good = rf.plan(_first(spread, maximum=0.005), history, 6000, 8, 12, TRAIN, refine, budget, scale=0.8)
    assert good.choice == "none" and good.reason.startswith("no second pass: held-out maximum 5 mm <= 8 mm")
    broke = rf.plan(_first(spread), history, 6000, 8, 12, TRAIN, refine, {**budget, "training_seconds": 0.01}, scale=0.8)
    assert broke.choice == "none" and "no budget left" in broke.reason
    # Degree 3 needs 30 poses a monomial (165): with 3000 poses, and an MLP still improving, a longer MLP.
    improving = {"epochs_run": 2, "best_epoch": 2, "stopped_early": False}
    longer = rf.plan(_first(spread), improving, 3000, 8, 12, TRAIN, refine, budget, scale=0.8)
    assert longer.choice == "epochs" and longer.train["epochs"] == 8 and "3000 poses are fewer" not in longer.reason
    stuck = rf.plan(_first(spread), history, 3000, 8, 12, TRAIN, refine, budget, scale=0.8)
    assert stuck.choice == "none" and "degree 3: 3000 poses are fewer than 30 per monomial (165)" in stuck.reason
    top = rf.plan(_first(spread), history, 200_000, 6, 12, dict(TRAIN, skip_degree=6), refine, budget, scale=0.8)
    assert top.choice == "none" and "degree 7: above the highest degree, 6" in top.reason
    assert "samples: the errors are spread (worst cell 1.2 x the median cell)" in top.reason


def test_extra_samples_lie_in_the_chosen_cells_of_the_training_box(ipanema3):
    params = small().section("sample")
    more = rf.extra_samples(ipanema3, params, (0, 26), 101, 3, seed=4)
    box = st.regions(ipanema3, params)[0]
    assert len(more["positions"]) == 101
    cell = rf._cell_index(more["positions"], box, 3)
    assert set(cell.tolist()) == {0, 26} and (cell == 0).sum() == 51
    np.testing.assert_allclose(more["lengths"], ipanema3.inverse_kinematics_xyz(more["positions"], more["angles"]))
