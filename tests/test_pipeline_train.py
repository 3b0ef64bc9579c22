"""`cdprkit train` / `retrain` end to end with pipelines/quick.yaml, on a robot that is not in geometries/."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

import cdprkit
from cdprkit.cli import cli
from cdprkit.train import stages as st
from cdprkit.train import train_bundle
from cdprkit.train.params import load_pipeline

ROOT = Path(__file__).resolve().parent.parent
QUICK = ROOT / "pipelines" / "quick.yaml"
ANCHORS = [
    [2.0, 1.5, 3.0], [2.0, -1.5, 3.0], [-2.0, -1.5, 3.0], [-2.0, 1.5, 3.0],
    [2.0, 1.5, 0.0], [2.0, -1.5, 0.0], [-2.0, -1.5, 0.0], [-2.0, 1.5, 0.0],
]
PLATFORM = [
    [0.15, 0.1, 0.1], [0.15, -0.1, 0.1], [-0.15, -0.1, 0.1], [-0.15, 0.1, 0.1],
    [0.15, 0.1, -0.1], [0.15, -0.1, -0.1], [-0.15, -0.1, -0.1], [-0.15, 0.1, -0.1],
]


def write_robot(path: Path, anchors=ANCHORS, name="test-box-robot") -> Path:
    data = {
        "name": name,
        "description": "synthetic 8-cable box robot for the tests (not a shipped geometry)",
        "cables": [{"name": f"c{i + 1}", "anchor": a, "platform": b} for i, (a, b) in enumerate(zip(anchors, PLATFORM))],
        "workspace": {
            "position_min": [-0.6, -0.5, 1.0], "position_max": [0.6, 0.5, 2.0],
            "rotation_min_deg": [-10.0, -10.0, -10.0], "rotation_max_deg": [10.0, 10.0, 10.0],
        },
    }
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def write_pipeline(path: Path, **changes) -> Path:
    data = yaml.safe_load(QUICK.read_text())
    for dotted, value in changes.items():
        stage, field = dotted.split(".")
        data[stage][field] = value
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """One quick bundle for the synthetic robot, and the folders it was built in."""
    root = tmp_path_factory.mktemp("train")
    robot = write_robot(root / "robot.yaml")
    pipeline = write_pipeline(root / "quick.yaml")
    result = train_bundle(robot, pipeline, root / "bundles" / "box", progress=False, threads=1)
    return root, robot, pipeline, result


def test_bundle_for_a_new_robot_is_built_and_loads(built):
    root, _, _, result = built
    assert result.ran == ["sample", "conversion", "train", "refine", "calibrate", "bundle"]
    bundle = cdprkit.load_bundle(root / "bundles" / "box")
    assert bundle.name == "test-box-robot"
    assert (root / "bundles" / ".cache" / "train").is_dir()  # stage cache beside the bundles
    # The reported errors are the shipped network's on the calibration poses: regenerate those poses
    # from the pipeline's seed, predict with the compiled forward pass (calibration used the numpy
    # one) and compare; the bound must cover what is recomputed here.
    errors = bundle.manifest["errors"]
    samples = st.sample(bundle.geometry, load_pipeline(root / "quick.yaml").section("sample"))
    truth = cdprkit.pose_to_points(bundle.reference, samples["test_positions"], cdprkit.rotation_xyz(samples["test_angles"]))
    recomputed = np.abs(bundle.predict_points(samples["test_lengths"]) - truth)
    assert errors["max"] == pytest.approx(recomputed.max(), rel=1e-6)
    assert errors["mean"] == pytest.approx(recomputed.mean(), rel=1e-6)
    assert recomputed.max() < bundle.manifest["bounds"]["max"]
    assert bundle.bound.min() == bundle.bound.max() == bundle.manifest["bounds"]["max"]  # bound: uniform
    # Predict on fresh poses: shapes, and the box around the guess holds the true points.
    geometry = bundle.geometry
    positions, angles = cdprkit.sample_poses(geometry.workspace, 200, seed=99)
    lengths = geometry.inverse_kinematics_xyz(positions, angles)
    guess = bundle.predict(lengths)
    truth = cdprkit.pose_to_points(bundle.reference, positions, cdprkit.rotation_xyz(angles))
    assert guess.points.shape == (200, 4, 3) and guess.position.shape == (200, 3) and guess.angles.shape == (200, 3)
    inside = np.all((truth >= guess.lower) & (truth <= guess.upper), axis=(1, 2))
    assert inside.mean() >= 0.98
    # The LM function shipped in the bundle polishes the guess to the exact pose.
    solve = bundle.lm_function("lm_solve")
    x, norm, _ = solve(lengths[0], np.concatenate([guess.position[0], guess.angles[0]]))
    np.testing.assert_allclose(np.array(x).ravel()[:3], positions[0], atol=1e-8)
    assert (root / "bundles" / "box" / "lm" / "cdprkit_lm.c").is_file()
    assert (root / "bundles" / "box" / "report" / "report.png").stat().st_size > 10_000


def test_second_run_does_no_work(built):
    root, robot, pipeline, _ = built
    again = train_bundle(robot, pipeline, root / "bundles" / "box", progress=False)
    assert not again.did_work
    assert {s.status for s in again.stages} == {"up to date"}
    assert "no work done" in again.summary()


def test_changed_anchor_retrains_and_reuses_the_conversion(built, tmp_path):
    root, robot, pipeline, first = built
    out = tmp_path / "box"
    shutil.copytree(root / "bundles" / "box", out)
    moved = [list(a) for a in ANCHORS]
    moved[2][0] -= 0.05
    changed = write_robot(tmp_path / "robot.yaml", anchors=moved)
    result = train_bundle(changed, pipeline, out, cache=root / "bundles" / ".cache", progress=False, threads=1)
    status = {s.name: s.status for s in result.stages}
    assert status == {"sample": "ran", "conversion": "cached", "train": "ran", "refine": "ran", "calibrate": "ran", "bundle": "ran"}
    assert cdprkit.load_bundle(out).manifest["geometry"]["sha256"] != first.manifest["geometry"]["sha256"]


def test_a_param_only_the_last_stage_reads_reruns_only_that_stage(built, tmp_path):
    root, robot, _, _ = built
    out = tmp_path / "box"
    shutil.copytree(root / "bundles" / "box", out)
    pipeline = write_pipeline(tmp_path / "quick-lm.yaml", **{"bundle.lm_iterations": 9, "bundle.generate_c": False})
    result = train_bundle(robot, pipeline, out, cache=root / "bundles" / ".cache", progress=False)
    assert result.ran == ["bundle"]
    bundle = cdprkit.load_bundle(out)
    assert bundle.manifest["pipeline"]["params"]["bundle"]["lm_iterations"] == 9
    assert not (out / "lm" / "cdprkit_lm.c").exists()


def test_an_interrupted_bundle_write_leaves_the_old_bundle(built, tmp_path, monkeypatch):
    root, robot, _, _ = built
    out = tmp_path / "box"
    shutil.copytree(root / "bundles" / "box", out)
    before = (out / "manifest.json").read_bytes()
    pipeline = write_pipeline(tmp_path / "quick-lm.yaml", **{"bundle.lm_iterations": 5})

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("cdprkit.train.run.generate_c", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train_bundle(robot, pipeline, out, cache=root / "bundles" / ".cache", progress=False)
    assert (out / "manifest.json").read_bytes() == before
    cdprkit.load_bundle(out)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary folder left


def test_cli_train_info_and_retrain(built, tmp_path, monkeypatch):
    root, robot, _, _ = built
    monkeypatch.chdir(tmp_path)
    (tmp_path / "geometries").mkdir()
    (tmp_path / "pipelines").mkdir()
    shutil.copy(QUICK, tmp_path / "pipelines" / "default.yaml")  # retrain's default pipeline for new robots
    shutil.copytree(root / "bundles" / ".cache", tmp_path / "bundles" / ".cache")
    write_robot(tmp_path / "geometries" / "box.yaml")
    runner = CliRunner()

    done = runner.invoke(cli, ["train", "geometries/box.yaml", "--pipeline", "pipelines/default.yaml", "--no-progress"])
    assert done.exit_code == 0, done.output
    assert (tmp_path / "bundles" / "test-box-robot" / "manifest.json").is_file()
    assert "calibrated bound" in done.output

    again = runner.invoke(cli, ["train", "geometries/box.yaml", "--pipeline", "pipelines/default.yaml"])
    assert again.exit_code == 0 and "no work done" in again.output

    shown = runner.invoke(cli, ["info", "bundles/test-box-robot"])
    assert shown.exit_code == 0, shown.output
    for words in ("verified", "test-box-robot", "bound", "network.safetensors", "99th percentile"):
        assert words in shown.output

    # Dropping a new robot into geometries/ and running retrain builds it; the existing one is current.
    moved = [list(a) for a in ANCHORS]
    moved[0][2] += 0.1
    write_robot(tmp_path / "geometries" / "box2.yaml", anchors=moved, name="second-box")
    out = runner.invoke(cli, ["retrain", "--no-progress"])
    assert out.exit_code == 0, out.output
    assert "2 bundle(s) under bundles: 1 rebuilt, 1 already up to date" in out.output
    cdprkit.load_bundle(tmp_path / "bundles" / "second-box")

    # Editing a geometry makes retrain rebuild exactly that bundle.
    edited = [list(a) for a in ANCHORS]
    edited[0][2] = 3.1
    write_robot(tmp_path / "geometries" / "box.yaml", anchors=edited)
    out = runner.invoke(cli, ["retrain", "bundles", "--no-progress"])
    assert out.exit_code == 0, out.output
    assert "1 rebuilt, 1 already up to date" in out.output

    # Domain errors are one readable line, not a traceback.
    bad = runner.invoke(cli, ["train", "geometries/box.yaml", "--pipeline", str(tmp_path / "missing.yaml")])
    assert bad.exit_code == 1 and "cannot read pipeline file" in bad.output
    refused = runner.invoke(cli, ["train", "geometries/box.yaml", "-o", "geometries"])
    assert refused.exit_code == 1 and "is not a cdprkit bundle" in refused.output
