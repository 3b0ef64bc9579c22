"""Pipeline pieces on their own: pipeline files, stage keys, networks, training determinism, LM functions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit.errors import PipelineError
from cdprkit.fk.network import NetworkSpec, NumpyNetwork, load_network, save_network
from cdprkit.train.torch_network import torch_model, torch_state_arrays
from cdprkit.train import stages as st
from cdprkit.train.params import defaults, load_pipeline, parse_pipeline
from cdprkit.train.run import stage_keys

ROOT = Path(__file__).resolve().parent.parent
PIPELINES = ROOT / "pipelines"


# --- pipeline files ---------------------------------------------------------------------------

def test_shipped_pipelines_load_and_default_yaml_is_the_builtin_default():
    for name in ("quick", "default", "paper"):
        assert load_pipeline(PIPELINES / f"{name}.yaml").name == name
    assert load_pipeline(PIPELINES / "default.yaml").params == defaults()


def test_paper_pipeline_has_the_papers_architecture_and_data():
    paper = load_pipeline(PIPELINES / "paper.yaml").params
    assert paper["sample"]["train"] == 40_000 and paper["sample"]["test"] == 60_000
    assert paper["train"]["networks"] == "per_point"
    assert paper["train"]["hidden"] == [70, 70, 70, 70]
    assert paper["train"]["epochs"] == 800


def test_pipeline_errors_name_file_line_and_field():
    text = "name: bad\ntrain:\n  epochs: -3\n  optimiser: adam\nsample:\n  train: 1.5\n"
    with pytest.raises(PipelineError) as info:
        parse_pipeline(text, "p.yaml")
    problems = info.value.problems
    assert any(p.startswith("p.yaml:3: train.epochs: must be >= 1") for p in problems), problems
    assert any(p.startswith("p.yaml:4: train.optimiser: unknown parameter") for p in problems), problems
    assert any(p.startswith("p.yaml:6: sample.train: expected an integer") for p in problems), problems


def test_pipeline_file_lists_only_what_it_changes():
    pipeline = parse_pipeline("name: small\ntrain:\n  epochs: 3\n")
    expected = defaults()
    expected["train"]["epochs"] = 3
    assert pipeline.params == expected


# --- stage keys -------------------------------------------------------------------------------

def _moved_anchor(geometry):
    anchors = np.array(geometry.anchors)
    anchors[0, 0] += 0.01
    data = geometry.to_dict()
    data["cables"][0]["anchor"] = anchors[0].tolist()
    import yaml

    return cdprkit.Geometry.from_yaml_text(yaml.safe_dump(data))


def test_keys_change_exactly_where_the_input_is_read(ipanema3):
    quick = load_pipeline(PIPELINES / "quick.yaml")
    text = (ROOT / "geometries" / "ipanema3.yaml").read_text()
    base, _ = stage_keys(ipanema3, quick, text)
    assert base == stage_keys(ipanema3, quick, text)[0]  # a pure function of the inputs

    moved, _ = stage_keys(_moved_anchor(ipanema3), quick, text + "# moved\n")
    assert moved["conversion"] == base["conversion"]  # reference points read only the platform
    assert all(moved[s] != base[s] for s in ("sample", "train", "refine", "calibrate", "bundle"))

    lm = parse_pipeline((PIPELINES / "quick.yaml").read_text().replace("lm_iterations: 20", "lm_iterations: 7"))
    changed, _ = stage_keys(ipanema3, lm, text)
    assert [s for s in base if changed[s] != base[s]] == ["bundle"]

    margin = parse_pipeline((PIPELINES / "quick.yaml").read_text().replace("margin: 0.25", "margin: 0.5"))
    changed, _ = stage_keys(ipanema3, margin, text)
    assert [s for s in base if changed[s] != base[s]] == ["calibrate", "bundle"]


def test_comments_and_names_reach_only_the_bundle_stage():
    quick = load_pipeline(PIPELINES / "quick.yaml")
    text = (ROOT / "geometries" / "ipanema3.yaml").read_text()
    geometry = cdprkit.Geometry.from_yaml_text(text)
    base, _ = stage_keys(geometry, quick, text)
    commented, _ = stage_keys(cdprkit.Geometry.from_yaml_text(text + "# new\n"), quick, text + "# a new comment\n")
    renamed_text = text.replace("name: ipanema3-wek", "name: renamed")
    renamed, _ = stage_keys(cdprkit.Geometry.from_yaml_text(renamed_text), quick, renamed_text)
    for changed in (commented, renamed):
        assert [s for s in base if changed[s] != base[s]] == ["bundle"]


def test_sampling_is_seeded_and_the_test_box_is_the_workspace(ipanema3):
    params = load_pipeline(PIPELINES / "quick.yaml").section("sample")
    params.update(train=200, test=300)
    a, b = st.sample(ipanema3, params), st.sample(ipanema3, params)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert ipanema3.workspace.contains(a["test_positions"], a["test_angles"]).all()
    np.testing.assert_allclose(a["train_lengths"], ipanema3.inverse_kinematics_xyz(a["train_positions"], a["train_angles"]))
    region = dict(params, region={"size": [1.0, 1.0, 1.0], "max_angle_deg": 5.0}, train_expand=0.0)
    small = st.sample(ipanema3, region)
    assert np.all(np.abs(small["test_positions"] - ipanema3.workspace.centre) <= 0.5)
    assert np.all(np.abs(small["train_angles"]) <= np.radians(5.0) + 1e-12)


# --- networks ---------------------------------------------------------------------------------

@pytest.mark.parametrize(
    "spec",
    [
        NetworkSpec(8, 4, 4, (9, 7), "logistic", "lengths", 0),
        NetworkSpec(8, 4, 1, (6,), "tanh", "squared", 2),
        NetworkSpec(6, 3, 1, (5, 5), "silu", "lengths", 1),
        NetworkSpec(6, 3, 3, (4,), "gelu", "squared", 0),
        NetworkSpec(8, 4, 1, (4,), "relu", "lengths", 3),
    ],
    ids=lambda s: s.describe(),
)
def test_numpy_inference_matches_torch_and_survives_safetensors(spec, tmp_path):
    import torch

    torch.manual_seed(0)
    model = torch_model(spec)
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0.0, 0.5)
    rng = np.random.default_rng(1)
    lengths = rng.uniform(1.0, 5.0, size=(64, spec.inputs))
    arrays = torch_state_arrays(model)
    feats = lengths**2 if spec.features == "squared" else lengths
    arrays.update({
        "input.low": feats.min(axis=0), "input.high": feats.max(axis=0),
        "output.mean": rng.normal(size=spec.outputs), "output.std": rng.uniform(0.5, 2.0, size=spec.outputs),
    })
    net = NumpyNetwork(spec, arrays)
    # Compare the maths in float64 (torch trains in float32; its rounding is not what is tested here).
    x = torch.from_numpy(net.normalised_features(lengths))
    with torch.no_grad():
        expected = model.double()(x).numpy() * arrays["output.std"] + arrays["output.mean"]
    np.testing.assert_allclose(net(lengths).reshape(64, -1), expected, rtol=1e-6, atol=1e-6)
    assert net(lengths[0]).shape == (spec.points, 3)

    save_network(tmp_path / "n.safetensors", spec, arrays)
    loaded = load_network(tmp_path / "n.safetensors")
    assert loaded.spec == spec
    np.testing.assert_allclose(loaded(lengths), net(lengths), rtol=1e-6, atol=1e-6)


def _tiny_training(ipanema3):
    params = load_pipeline(PIPELINES / "quick.yaml").section("train")
    params.update(hidden=[8], epochs=2, batch_size=128)
    sample = load_pipeline(PIPELINES / "quick.yaml").section("sample")
    sample.update(train=600, test=10)
    samples = st.sample(ipanema3, sample)
    reference = st.conversion(ipanema3)
    return st.train(samples, reference, params, progress=False)


def test_training_is_deterministic(ipanema3):
    a, b = _tiny_training(ipanema3), _tiny_training(ipanema3)
    assert a.arrays.keys() == b.arrays.keys()
    for name in a.arrays:
        np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    assert a.history["train_loss"] == b.history["train_loss"]


# --- Levenberg-Marquardt ----------------------------------------------------------------------

def test_lm_functions_solve_from_a_nearby_guess_and_reload(ipanema3, tmp_path):
    from cdprkit.fk.lm_casadi import build_lm_functions, generate_c, load_lm_functions, save_lm_functions

    functions = build_lm_functions(ipanema3, iterations=15)
    positions, angles = cdprkit.sample_poses(ipanema3.workspace, 5, seed=4)
    lengths = ipanema3.inverse_kinematics_xyz(positions, angles)
    save_lm_functions(functions, tmp_path)
    loaded = load_lm_functions(tmp_path)
    for i in range(5):
        truth = np.concatenate([positions[i], angles[i]])
        psi = np.array(loaded["residual"](truth, lengths[i])).ravel()
        assert np.abs(psi).max() < 1e-9
        x, norm, _ = loaded["lm_solve"](lengths[i], truth + 0.03)
        np.testing.assert_allclose(np.array(x).ravel(), truth, atol=1e-9)
        assert float(norm) < 1e-9
    from cdprkit.fk.lm_casadi import build_lm_function, load_lm_function

    assert build_lm_function(ipanema3, iterations=3).name() == "lm_solve"
    assert load_lm_function(tmp_path, "jacobian").size_out(0) == (8, 6)
    c_file, h_file = generate_c(functions, tmp_path / "c")
    assert "lm_solve" in c_file.read_text() and h_file.is_file()
    import shutil
    import subprocess

    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler:  # the generated C compiles stand-alone (what a controller build does)
        subprocess.run([compiler, "-c", "-O1", str(c_file), "-o", str(tmp_path / "lm.o")], check=True)


def test_bound_shapes_and_margins(ipanema3):
    sample = load_pipeline(PIPELINES / "quick.yaml").section("sample")
    sample.update(train=10, test=500)
    samples = st.sample(ipanema3, sample)
    reference = st.conversion(ipanema3)
    truth = st.targets(reference, samples, "test")
    rng = np.random.default_rng(0)
    offsets = rng.normal(scale=[[0.001, 0.002, 0.003]] * 4, size=truth.shape)

    def network(lengths):  # a stand-in "network": the truth plus known errors
        return truth + offsets

    history = {"training_seconds": 0.0, "network": "test", "parameters": 0, "best_epoch": 0, "epochs_run": 0,
               "stopped_early": False, "threads": 1, "epoch": [0], "train_loss": [1.0], "val_rms": [0.0],
               "val_max": [0.0], "learning_rate": [0.0], "seconds": [0.0]}
    base = {"margin": 0.5, "margin_mode": "relative", "histogram_bins": 10, "cells": 0, "cell_min_poses": 200}
    per_max = np.abs(offsets).max(axis=0)
    coordinate = st.calibrate(samples, reference, network, history, dict(base, bound="per_coordinate"))
    np.testing.assert_allclose(coordinate["bound"], per_max * 1.5)
    point = st.calibrate(samples, reference, network, history, dict(base, bound="per_point"))
    np.testing.assert_allclose(point["bound"], np.repeat(per_max.max(axis=1, keepdims=True), 3, axis=1) * 1.5)
    uniform = st.calibrate(samples, reference, network, history, dict(base, bound="uniform", margin=0.001, margin_mode="absolute"))
    np.testing.assert_allclose(uniform["bound"], np.full((4, 3), per_max.max() + 0.001))
    assert uniform["error"]["max"] == pytest.approx(per_max.max(), rel=1e-12) and sum(uniform["histogram"]["counts"]) == offsets.size
