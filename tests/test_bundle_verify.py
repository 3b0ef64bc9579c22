"""`load_bundle` refuses tampered, truncated, incomplete or incompatible bundles, naming the file."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

import cdprkit
from cdprkit.bundle import FORMAT_VERSION, manifest_self_hash
from cdprkit.cli import cli
from cdprkit.errors import BundleError
from cdprkit.train import train_bundle

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    out = tmp_path_factory.mktemp("bundle") / "ipanema3"
    train_bundle(ROOT / "geometries" / "ipanema3.yaml", ROOT / "pipelines" / "quick.yaml", out, progress=False, threads=1)
    return out


@pytest.fixture
def bundle(pristine, tmp_path):
    copy = tmp_path / "bundle"
    shutil.copytree(pristine, copy)
    return copy


def files_of(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def test_pristine_bundle_loads(pristine):
    loaded = cdprkit.load_bundle(pristine)
    assert loaded.manifest["format_version"] == FORMAT_VERSION
    assert set(loaded.manifest["files"]) | {"manifest.json"} == set(files_of(pristine))
    assert loaded.geometry.sha256 == cdprkit.Geometry.from_yaml(ROOT / "geometries" / "ipanema3.yaml").sha256
    assert loaded.bound.shape == (4, 3)


@pytest.mark.parametrize(
    "name",
    ["manifest.json", "geometry.yaml", "core.json", "reference_points.json", "network.safetensors", "lm/lm_solve.casadi", "report/report.png"],
)
@pytest.mark.parametrize("where", [0.1, 0.5, 0.9])
def test_one_flipped_byte_is_refused(bundle, name, where):
    path = bundle / name
    data = bytearray(path.read_bytes())
    data[int(where * (len(data) - 1))] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(BundleError) as info:
        cdprkit.load_bundle(bundle)
    assert name in str(info.value)


def test_every_file_is_covered_by_a_checksum(bundle):
    for name in files_of(bundle):
        if name == "manifest.json":
            continue
        path = bundle / name
        original = path.read_bytes()
        path.write_bytes(original[:-1] + bytes([original[-1] ^ 0x80]))
        with pytest.raises(BundleError, match="checksum mismatch"):
            cdprkit.load_bundle(bundle)
        path.write_bytes(original)
    cdprkit.load_bundle(bundle)


@pytest.mark.parametrize("name", ["network.safetensors", "geometry.yaml", "lm/cdprkit_lm.c", "report/report.json"])
def test_a_missing_file_is_refused(bundle, name):
    (bundle / name).unlink()
    with pytest.raises(BundleError, match="missing") as info:
        cdprkit.load_bundle(bundle)
    assert name in str(info.value)


def test_missing_manifest_truncation_and_extra_files_are_refused(bundle):
    extra = bundle / "lm" / "notes.txt"
    extra.write_text("hello")
    with pytest.raises(BundleError, match="unexpected file") as info:
        cdprkit.load_bundle(bundle)
    assert "notes.txt" in str(info.value)
    extra.unlink()

    network = bundle / "network.safetensors"
    whole = network.read_bytes()
    network.write_bytes(whole[: len(whole) // 2])
    with pytest.raises(BundleError, match="network.safetensors: checksum mismatch"):
        cdprkit.load_bundle(bundle)
    network.write_bytes(whole)

    manifest = bundle / "manifest.json"
    text = manifest.read_text()
    manifest.write_text(text[: len(text) // 2])
    with pytest.raises(BundleError, match="malformed manifest"):
        cdprkit.load_bundle(bundle)
    manifest.unlink()
    with pytest.raises(BundleError, match="manifest.json: missing"):
        cdprkit.load_bundle(bundle)
    with pytest.raises(BundleError, match="no such directory"):
        cdprkit.load_bundle(bundle / "nowhere")


def _rewrite_manifest(bundle: Path, change) -> None:
    path = bundle / "manifest.json"
    manifest = json.loads(path.read_text())
    change(manifest)
    manifest["manifest_sha256"] = manifest_self_hash(manifest)  # a consistent, deliberate edit
    path.write_text(json.dumps(manifest))


def test_other_format_versions_are_refused(bundle):
    _rewrite_manifest(bundle, lambda m: m.update(format_version=FORMAT_VERSION + 1))
    with pytest.raises(BundleError, match=f"bundle format {FORMAT_VERSION + 1}.*reads format {FORMAT_VERSION}"):
        cdprkit.load_bundle(bundle)


def test_an_edited_manifest_value_is_refused(bundle):
    path = bundle / "manifest.json"
    manifest = json.loads(path.read_text())
    manifest["bounds"]["max"] *= 0.5  # e.g. someone "tightens" the certified bound by hand
    path.write_text(json.dumps(manifest, indent=1))
    with pytest.raises(BundleError, match="manifest checksum mismatch"):
        cdprkit.load_bundle(bundle)


def test_geometry_not_matching_the_manifest_is_refused(bundle):
    from cdprkit.util.hashing import sha256_file

    geometry = bundle / "geometry.yaml"
    geometry.write_text(geometry.read_text().replace("8.1846559", "8.1846560"))
    _rewrite_manifest(bundle, lambda m: m["files"].update({"geometry.yaml": sha256_file(geometry)}))
    with pytest.raises(BundleError, match="geometry.yaml: its canonical numbers do not match"):
        cdprkit.load_bundle(bundle)


def test_cli_info_refuses_a_tampered_bundle_with_one_message(bundle):
    path = bundle / "reference_points.json"
    path.write_text(path.read_text().replace("1", "2", 1))
    result = CliRunner().invoke(cli, ["info", str(bundle)])
    assert result.exit_code == 1
    assert "reference_points.json: checksum mismatch" in result.output
    assert "Traceback" not in result.output


def test_training_replaces_a_damaged_bundle(bundle, pristine):
    (bundle / "report" / "report.json").write_text("{}")
    result = train_bundle(
        ROOT / "geometries" / "ipanema3.yaml", ROOT / "pipelines" / "quick.yaml", bundle, cache=pristine.parent / ".cache", progress=False
    )
    assert "invalid and will be replaced" in result.summary()
    assert result.ran == ["bundle"]  # every stage before it came from the cache
    cdprkit.load_bundle(bundle)


@pytest.mark.parametrize("mode_name", ["upward", "downward", "toward_zero"])
def test_a_bundle_loads_the_same_numbers_in_any_rounding_mode(ipanema3_bundle, mode_name):
    """CPython parses "0.3" one ulp high under upward rounding (which importing codac sets for the
    whole process); the bundle's checksums and numbers must not depend on the caller's mode."""
    import ctypes
    import ctypes.util

    import numpy as np

    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    modes = {"upward": 0x800, "downward": 0x400, "toward_zero": 0xC00}  # x86-64 glibc
    if libm.fesetround(modes[mode_name]) != 0 or libm.fegetround() != modes[mode_name]:
        libm.fesetround(0)
        pytest.skip("x86-64 glibc rounding-mode constants only")
    try:
        parses_wrong = float("0.3") != 3 / 10 or float("0.1") != 1 / 10
        loaded = cdprkit.load_bundle(ipanema3_bundle.path)
        mode_after = libm.fegetround()
    finally:
        libm.fesetround(0)
    assert mode_after == modes[mode_name]  # the caller's mode is given back
    if mode_name == "upward":
        assert parses_wrong  # what the guard is for (this CPython's dtoa needs round-to-nearest)
    nearest = cdprkit.load_bundle(ipanema3_bundle.path)
    assert np.array_equal(loaded.geometry.anchors, nearest.geometry.anchors)
    assert np.array_equal(loaded.geometry.platform_points, nearest.geometry.platform_points)
    assert loaded.geometry.sha256 == nearest.geometry.sha256
    assert np.array_equal(loaded.bound, nearest.bound)
