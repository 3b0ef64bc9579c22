"""`cdprkit cache list|prune`: the stage cache's entries, which bundles use them, removing the rest."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

import cdprkit
from cdprkit.cli import cli
from cdprkit.errors import CdprkitError
from cdprkit.train import train_bundle
from cdprkit.train.cache import Cache, CacheBusy, prune, survey

ROOT = Path(__file__).resolve().parent.parent
QUICK = ROOT / "pipelines" / "quick.yaml"


def _pipeline(path: Path, margin: float) -> Path:
    data = yaml.safe_load(QUICK.read_text())
    data["calibrate"]["margin"] = margin
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A quick bundle, retrained with another calibrate margin: the first calibrate entry is left over."""
    root = tmp_path_factory.mktemp("cache")
    geometry = ROOT / "geometries" / "ipanema3.yaml"
    first = train_bundle(geometry, _pipeline(root / "a.yaml", 0.25), root / "bundles" / "robot", progress=False, threads=1)
    second = train_bundle(geometry, _pipeline(root / "b.yaml", 0.5), root / "bundles" / "robot", progress=False, threads=1)
    assert second.ran == ["calibrate", "bundle"]
    old = {s.name: s.key for s in first.stages}["calibrate"]
    return root, geometry, old


def _copy(trained, tmp_path) -> tuple[Path, Path, str]:
    root, geometry, old = trained
    shutil.copytree(root / "bundles", tmp_path / "bundles", symlinks=True)
    return tmp_path / "bundles", geometry, old


def test_list_names_every_entry_and_the_bundles_using_it(trained, tmp_path, monkeypatch):
    bundles, _, old = _copy(trained, tmp_path)
    monkeypatch.chdir(tmp_path)
    entries, found, problems = survey(Cache(bundles / ".cache"), [bundles])
    assert found == [bundles / "robot"] and problems == []
    unused = [(e.stage, e.key) for e in entries if not e.bundles]
    assert unused == [("calibrate", old)]
    assert {e.stage for e in entries} == {"sample", "conversion", "train", "refine", "calibrate"}
    assert all(e.complete and e.size > 0 for e in entries)

    shown = CliRunner().invoke(cli, ["cache", "list"])  # default: bundles/ and bundles/.cache
    assert shown.exit_code == 0, shown.output
    lines = shown.output.splitlines()
    assert lines[0].startswith("bundles/.cache: 6 entries") and "1 bundle(s) under bundles" in lines[0]
    assert any(old[:16] in line and line.endswith("unreferenced") for line in lines)
    assert sum("used by bundles/robot" in line for line in lines) == 5
    assert "1 not referenced" in shown.output


def test_prune_is_a_dry_run_until_yes_and_keeps_what_bundles_use(trained, tmp_path, monkeypatch):
    bundles, geometry, old = _copy(trained, tmp_path)
    cache = bundles / ".cache"
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    dry = runner.invoke(cli, ["cache", "prune"])
    assert dry.exit_code == 0, dry.output
    assert "would remove 1 entry" in dry.output and old[:16] in dry.output and "--yes" in dry.output
    assert (cache / "calibrate" / old).is_dir()

    done = runner.invoke(cli, ["cache", "prune", "bundles", "--yes"])
    assert done.exit_code == 0, done.output
    assert "removed 1 entry" in done.output and "kept 5" in done.output
    assert not (cache / "calibrate" / old).exists()
    assert [p.name for p in (cache / "calibrate").iterdir()] == [json.loads(
        (bundles / "robot" / "manifest.json").read_text())["stages"]["calibrate"]["key"]]
    cdprkit.load_bundle(bundles / "robot")
    # What the bundle uses is still there: going back to the first margin reruns only calibrate.
    again = train_bundle(geometry, _pipeline(tmp_path / "a.yaml", 0.25), bundles / "robot", progress=False, threads=1)
    assert again.ran == ["calibrate", "bundle"]
    assert runner.invoke(cli, ["cache", "prune", "--yes"]).output.startswith("bundles/.cache: removed 1 entry")


def test_older_than_keeps_recently_used_entries(trained, tmp_path):
    bundles, _, old = _copy(trained, tmp_path)
    cache = Cache(bundles / ".cache")
    now = time.time()
    assert prune(cache, [bundles], older_than=3600, now=now).removed == []  # it was used within the hour
    os.utime(cache.path("calibrate", old), (now - 40 * 86400, now - 40 * 86400))
    for entry in cache.entries():  # referenced ones as old: still kept
        if entry.key != old:
            os.utime(entry.path, (now - 400 * 86400, now - 400 * 86400))
    result = prune(cache, [bundles], older_than=30 * 86400, dry_run=False, now=now)
    assert [e.key for e in result.removed] == [old] and len(result.kept) == 5
    runner = CliRunner()
    out = runner.invoke(cli, ["cache", "prune", str(bundles), "--older-than", "1w"])
    assert out.exit_code == 0 and "would remove 0 entries" in out.output
    bad = runner.invoke(cli, ["cache", "prune", str(bundles), "--older-than", "soon"])
    assert bad.exit_code == 2 and "'soon': expected a number and a unit" in bad.output


def test_nothing_is_pruned_while_a_train_holds_the_cache(trained, tmp_path):
    bundles, _, old = _copy(trained, tmp_path)
    cache = Cache(bundles / ".cache")
    with cache.in_use():  # what train_bundle holds from its first lookup to its bundle
        with pytest.raises(CacheBusy, match="in use by a running"):
            prune(cache, [bundles], dry_run=False)
        out = CliRunner().invoke(cli, ["cache", "prune", str(bundles), "--yes"])
        assert out.exit_code == 1 and "in use by a running" in out.output and "Traceback" not in out.output
    assert cache.path("calibrate", old).is_dir()
    assert [e.key for e in prune(cache, [bundles], dry_run=False).removed] == [old]  # released: it goes


def test_train_holds_the_shared_lock(trained, tmp_path, monkeypatch):
    bundles, geometry, _ = _copy(trained, tmp_path)
    seen = []

    def calibrate(*args, **kwargs):
        try:
            prune(Cache(bundles / ".cache"), [bundles])
        except CacheBusy:
            seen.append("busy")
        raise KeyboardInterrupt

    monkeypatch.setattr("cdprkit.train.stages.calibrate", calibrate)
    with pytest.raises(KeyboardInterrupt):
        train_bundle(geometry, _pipeline(tmp_path / "c.yaml", 0.75), bundles / "robot", progress=False, threads=1)
    assert seen == ["busy"]


def test_leftovers_and_refusals(trained, tmp_path):
    bundles, _, _ = _copy(trained, tmp_path)
    cache = Cache(bundles / ".cache")
    now = time.time()
    stale, fresh = cache.root / "train" / ".tmp-0123456789abcdef-x", cache.root / "train" / ".tmp-fedcba9876543210-y"
    for folder, age in ((stale, 2 * 86400), (fresh, 60)):
        folder.mkdir()
        (folder / "network.safetensors").write_bytes(b"partial")
        os.utime(folder, (now - age, now - age))
    removed = {e.path for e in prune(cache, [bundles], dry_run=False, now=now).removed}
    assert stale in removed and not stale.exists() and fresh.is_dir()  # a live run's folder stays

    with pytest.raises(CdprkitError, match="no bundle under"):  # wrong folder: all would look unused
        prune(cache, [tmp_path / "elsewhere"])
    (bundles / "broken").mkdir()
    (bundles / "broken" / "manifest.json").write_text("{not json")
    with pytest.raises(CdprkitError, match="broken/manifest.json: unreadable"):
        prune(cache, [bundles], dry_run=False)
    assert len(cache.entries()) == 6  # nothing removed
    out = CliRunner().invoke(cli, ["cache", "prune", str(bundles), "--cache", str(tmp_path / "none")])
    assert out.exit_code == 1 and "no such cache folder" in out.output
