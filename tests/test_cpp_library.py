"""The C++ library installed with the wheel: CMake package, the example controller, sha256, load errors.

The example (examples/cpp, its own CMakeLists.txt) and a small checker (tests/cpp) are configured
and built once per session against the installed package, found through `cdprkit.cmake_dir()`."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import cdprkit
from cdprkit.apps.simulate import Trajectory
from cdprkit.bundle import manifest_self_hash
from cdprkit.errors import BundleError

ROOT = Path(__file__).resolve().parent.parent
NIST = {  # FIPS 180-2 appendix B and the NIST example values
    b"": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
    b"abc": "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad",
    b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq":
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1",
    b"a" * 1_000_000: "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0",
}


@pytest.fixture(scope="session")
def programs(tmp_path_factory) -> dict[str, Path]:
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.fail("cmake is needed to build the C++ example (pip install cmake, or the system's)")
    build = tmp_path_factory.mktemp("cpp-build")
    configure = [cmake, "-S", str(ROOT / "tests" / "cpp"), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                 f"-DCMAKE_PREFIX_PATH={cdprkit.cmake_dir()}"]
    if shutil.which("ninja"):
        configure += ["-G", "Ninja"]
    for command in (configure, [cmake, "--build", str(build)]):
        done = subprocess.run(command, capture_output=True, text=True)
        assert done.returncode == 0, done.stdout + done.stderr
    return {"example": build / "example" / "cdprkit_example", "check": build / "cdprkit_check"}


def test_cmake_dir_holds_the_package_config():
    folder = Path(cdprkit.cmake_dir())
    assert (folder / "cdprkitConfig.cmake").is_file() and (folder / "cdprkitTargets.cmake").is_file()
    assert (folder.parent.parent.parent / "include" / "cdprkit" / "cdprkit.hpp").is_file()


def example_table(programs, bundle_path, lengths, times, *args) -> tuple[list[list[str]], str]:
    """The example's rows (split into fields) and its last line, for lengths at times."""
    csv = Path(bundle_path).parent / "trajectory.csv"
    rows = ["# t, lengths"] + [",".join(repr(float(v)) for v in (t, *row)) for t, row in zip(times, lengths)]
    csv.write_text("\n".join(rows) + "\n")
    done = subprocess.run([str(programs["example"]), str(bundle_path), str(csv), *map(str, args)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    table = [line.split() for line in lines if not line.startswith("#")]
    assert [int(t[0]) for t in table] == list(range(len(lengths)))
    return table, lines[-1]


def run_example(programs, bundle_path, lengths, times, *track) -> tuple[list[str], np.ndarray, list[bool], str, list[int]]:
    table, summary = example_table(programs, bundle_path, lengths, times, *track)
    statuses = [t[1] for t in table]
    numbers = np.array([[float(v) for v in t[2:20]] for t in table])  # position, rotation, enclosure
    tracked = [t[20] == "tracked" for t in table]
    boxes = [int(t[21]) for t in table]
    return statuses, numbers, tracked, summary, boxes


def expected(result) -> np.ndarray:
    if result.position is None:
        return np.full(18, np.nan)
    box = np.full((3, 2), np.nan) if result.position_box is None else result.position_box
    return np.concatenate([result.position, result.rotation.reshape(-1), box[:, 0], box[:, 1]])


def trajectory_lengths(bundle, n, seed=5):
    """1 kHz samples of a smooth trajectory: times, lengths, and speed limits twice what it reaches."""
    trajectory = Trajectory.random(bundle.geometry.workspace, seed=seed, max_frequency=0.5)
    t = np.arange(n) * 1e-3
    positions, angles = trajectory.at(t)
    speed = np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1)) / 1e-3
    turn = np.max(np.sum(np.abs(np.diff(angles, axis=0)), axis=1)) / 1e-3  # |omega| <= sum of the angle rates
    return t, bundle.geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles)), (2 * speed, 2 * turn)


def test_example_solves_like_python(programs, ipanema3_bundle):
    t, lengths, _ = trajectory_lengths(ipanema3_bundle, 60)
    lengths[7, 2], lengths[11, 0] = np.nan, -1.0  # invalid samples
    lengths[20, 0] += 0.05  # no pose fits near the guess: the widening runs
    statuses, numbers, _, summary, boxes = run_example(programs, ipanema3_bundle.path, lengths, t)
    python = [ipanema3_bundle.solve(row) for row in lengths]
    assert statuses == [r.status for r in python]
    assert statuses.count("unique") >= 57 and statuses[7] == statuses[11] == "invalid_input"
    np.testing.assert_allclose(numbers, np.array([expected(r) for r in python]), rtol=0, atol=1e-9)
    assert boxes == [r.boxes or 0 for r in python]
    assert summary.startswith("# allocations:")


def test_example_tracks_like_python(programs, ipanema3_bundle):
    t, lengths, limits = trajectory_lengths(ipanema3_bundle, 80, seed=6)
    t[50:] -= 0.02  # time goes back once: the tracker starts afresh
    statuses, numbers, tracked, _, boxes = run_example(programs, ipanema3_bundle.path, lengths, t, "--track", *limits)
    tracker = ipanema3_bundle.tracker(*limits)
    python = [tracker.solve(row, s) for row, s in zip(lengths, t)]
    assert statuses == [r.status for r in python] and set(statuses) == {"unique"}
    np.testing.assert_allclose(numbers, np.array([expected(r) for r in python]), rtol=0, atol=1e-9)
    assert tracked == [k not in (0, 50) for k in range(80)]  # the network only at the start and after t went back
    assert tracker.tracked > 70 and tracker.fallbacks == 2


def allocations_after_first(summary: str) -> tuple[int, int]:
    """(allocations, solves) after the first solve, from the example's '# allocations:' line."""
    words = summary.split()
    assert words[:2] == ["#", "allocations:"] and words[11:] == ["solves", "after", "it"], summary
    return int(words[7]), int(words[10])


@pytest.mark.parametrize("track", [False, True])
def test_solves_after_the_first_make_no_heap_allocation(programs, ipanema3_bundle, track):
    """Issue 13, point 3: Bundle::solve and Tracker::solve allocate nothing per call after load and
    a first solve. The example counts every global operator new inside its solve calls; the
    trajectory has samples the one-box proof decides, an outlier that the widening (branch and
    bound on wider boxes) resolves, and, for the tracker, its fallbacks to the network's box."""
    t, lengths, limits = trajectory_lengths(ipanema3_bundle, 200, seed=11)
    lengths[120, 0] += 0.05  # no pose near the guess: widening, and the tracker falls back
    statuses, _, tracked, summary, boxes = run_example(programs, ipanema3_bundle.path, lengths, t,
                                                       *(("--track", *limits) if track else ()))
    assert statuses.count("unique") >= 199 and max(boxes) > 1  # the branch and bound ran
    if track:
        assert sum(tracked) >= 190
    count, solves = allocations_after_first(summary)
    assert (count, solves) == (0, 199)


def noisy_trajectory(bundle, n, seed):
    """A 1 kHz trajectory with 0.2 mm noise (tolerance 0.8 mm, the true pose always fits) and a
    slipped cable (30 mm) on two samples."""
    t, lengths, limits = trajectory_lengths(bundle, n, seed=seed)
    rng = np.random.default_rng(seed)
    noisy = lengths + np.clip(rng.normal(0, 2e-4, lengths.shape), -7e-4, 7e-4)
    noisy[30, 4] += 0.03
    noisy[31, 4] += 0.03
    return t, noisy, limits, 8e-4


@pytest.mark.parametrize("track", [False, True])
def test_example_with_a_tolerance_solves_like_python(programs, ipanema3_bundle, track):
    """Bundle::load(path, {tolerance}) and the tracker take the enclose path, as Python's
    bundle.solve / bundle.tracker(tolerance=...): the same statuses, poses, enclosures, worst cable,
    injective flag and largest residual, sample by sample (an outlier cable included)."""
    t, noisy, limits, tol = noisy_trajectory(ipanema3_bundle, 60, seed=12)
    args = ("--track", *limits) if track else ()
    table, summary = example_table(programs, ipanema3_bundle.path, noisy, t, *args, "--tolerance", repr(tol))
    if track:
        tracker = ipanema3_bundle.tracker(*limits, tolerance=tol)
        python = [tracker.solve(row, s) for row, s in zip(noisy, t)]
    else:
        python = [ipanema3_bundle.solve(row, tolerance=tol) for row in noisy]
    statuses = [row[1] for row in table]
    assert statuses == [r.status for r in python]
    assert statuses[30] == statuses[31] == "inconsistent" and statuses.count("unique") == 58
    numbers = np.array([[float(v) for v in row[2:20]] for row in table])
    np.testing.assert_allclose(numbers, np.array([expected(r) for r in python]), rtol=0, atol=1e-9)
    assert [int(row[24]) for row in table] == [-1 if r.worst_cable is None else r.worst_cable for r in python]
    assert [int(row[24]) for row in table][30:32] == [4, 4]
    assert [row[25] == "1" for row in table] == [r.injective for r in python]
    np.testing.assert_allclose([float(row[26]) for row in table], [r.max_residual for r in python], rtol=0, atol=1e-9)
    assert [int(row[21]) for row in table] == [r.boxes for r in python]
    if track:  # the tracker's box, except the first sample and the outliers (then the network's)
        assert [row[20] == "tracked" for row in table] == [k not in (0, 30, 31) for k in range(60)]
    assert summary.startswith("# allocations:")


@pytest.mark.parametrize("track", [False, True])
def test_solves_with_a_tolerance_after_the_first_make_no_heap_allocation(programs, ipanema3_bundle, track):
    """Issue 13, point 3, with the noisy logs: Bundle::solve and Tracker::solve on the enclose path
    (0.2 mm noise at 0.8 mm) allocate nothing per call after the first, the samples with a slipped
    cable (inconsistent; the tracker falls back to the network's box) included."""
    t, noisy, limits, tol = noisy_trajectory(ipanema3_bundle, 200, seed=13)
    table, summary = example_table(programs, ipanema3_bundle.path, noisy, t,
                                   *(("--track", *limits) if track else ()), "--tolerance", repr(tol))
    statuses = [row[1] for row in table]
    assert statuses[30] == statuses[31] == "inconsistent" and statuses.count("unique") == 198
    if track:
        assert sum(row[20] == "tracked" for row in table) >= 190
    count, solves = allocations_after_first(summary)
    assert (count, solves) == (0, 199)


def test_example_refuses_a_bad_tolerance(programs, ipanema3_bundle, tmp_path):
    csv = tmp_path / "one.csv"
    csv.write_text("0," + ",".join(["1.0"] * ipanema3_bundle.geometry.num_cables) + "\n")
    done = subprocess.run([str(programs["example"]), str(ipanema3_bundle.path), str(csv), "--tolerance", "-0.5"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and done.stderr.strip() == "error: tolerance must be a finite number >= 0, got -0.5"


def test_sha256_matches_hashlib_and_nist(programs, tmp_path):
    files = []
    for k, data in enumerate(NIST):
        files.append(tmp_path / f"nist{k}")
        files[-1].write_bytes(data)
    rng = np.random.default_rng(0)
    for size in (55, 56, 63, 64, 65, 119, 120, 128, 65535, 65536, 65537, 200_003):  # padding and block edges
        files.append(tmp_path / f"random{size}")
        files[-1].write_bytes(rng.bytes(size))
    done = subprocess.run([str(programs["check"]), "sha256", *map(str, files)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout
    digests = done.stdout.split()
    assert digests[: len(NIST)] == list(NIST.values())
    assert digests == [hashlib.sha256(f.read_bytes()).hexdigest() for f in files]


def check_load(programs, folder) -> tuple[int, str]:
    done = subprocess.run([str(programs["check"]), "load", str(folder)], capture_output=True, text=True)
    return done.returncode, done.stdout.strip()


def python_error(folder) -> str:
    with pytest.raises(BundleError) as info:
        cdprkit.load_bundle(folder)
    return str(info.value)


def rewrite_manifest(folder: Path, change) -> None:
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    change(manifest)
    manifest["manifest_sha256"] = manifest_self_hash({k: v for k, v in manifest.items() if k != "manifest_sha256"})
    path.write_text(json.dumps(manifest, indent=1))


TAMPERING = {
    "flipped byte in the network": lambda b: b.joinpath("network.safetensors").write_bytes(
        b.joinpath("network.safetensors").read_bytes()[:-1] + b"\0"),
    "truncated core.json": lambda b: b.joinpath("core.json").write_text(b.joinpath("core.json").read_text()[:50]),
    "deleted reference points": lambda b: b.joinpath("reference_points.json").unlink(),
    "extra file": lambda b: b.joinpath("report", "notes.txt").write_text("hello"),
    "edited manifest": lambda b: b.joinpath("manifest.json").write_text(
        b.joinpath("manifest.json").read_text().replace('"max":', '"max": 1e-9, "was":', 1)),
    "no manifest": lambda b: b.joinpath("manifest.json").unlink(),
    "older format": lambda b: rewrite_manifest(b, lambda m: m.update(format_version=1)),
    "format as text": lambda b: rewrite_manifest(b, lambda m: m.update(format_version="2")),
    "missing manifest keys": lambda b: rewrite_manifest(b, lambda m: (m.pop("bounds"), m.pop("errors"))),
    "unlisted required file": lambda b: (rewrite_manifest(b, lambda m: m["files"].pop("core.json")),
                                         b.joinpath("core.json").unlink()),
    "not a folder": lambda b: shutil.rmtree(b),
    "core.json of another robot": lambda b: edit_core(b, lambda c: c["geometry"]["cables"][0]["anchor"].__setitem__(0, 9.0)),
}


def edit_core(folder: Path, change) -> None:
    """Change core.json and re-checksum it in the manifest: only the geometry check can catch it."""
    path = folder / "core.json"
    core = json.loads(path.read_text())
    change(core)
    path.write_text(json.dumps(core, indent=1))
    rewrite_manifest(folder, lambda m: m["files"].update({"core.json": hashlib.sha256(path.read_bytes()).hexdigest()}))


@pytest.mark.parametrize("case", sorted(TAMPERING))
def test_tampered_bundles_give_the_python_message(programs, ipanema3_bundle, tmp_path, case):
    folder = tmp_path / "bundle"
    shutil.copytree(ipanema3_bundle.path, folder)
    TAMPERING[case](folder)
    code, message = check_load(programs, folder)
    assert code == 1
    assert message == python_error(folder)


def test_pristine_bundle_loads_in_cpp(programs, ipanema3_bundle):
    code, message = check_load(programs, ipanema3_bundle.path)
    assert (code, message) == (0, f"ok {ipanema3_bundle.name} 8 4")
    code, message = check_load(programs, str(ipanema3_bundle.path) + "/./")  # printed as pathlib prints it
    assert code == 0


def test_example_uses_the_per_cell_bound_like_python(programs, ipanema3_bundle, tmp_path):
    """The manifest's per-cell bound (fk/cell_bound.py) reaches the C++ library: cells far narrower
    than the network's error make some first boxes empty, so both sides widen the same samples."""
    from cdprkit.fk.cell_bound import CellBound

    folder = tmp_path / "bundle"
    shutil.copytree(ipanema3_bundle.path, folder)
    t, lengths, _ = trajectory_lengths(ipanema3_bundle, 40, seed=9)
    centroids = ipanema3_bundle.predict_points(lengths).mean(axis=1)
    top = float(np.max(ipanema3_bundle.bound))
    cells = CellBound(centroids.min(axis=0), centroids.max(axis=0), (2, 1, 1), np.array([1e-3 * top, np.nan]))
    rewrite_manifest(folder, lambda m: m["bounds"].update(cells=cells.to_dict()))
    narrowed = cdprkit.load_bundle(folder)
    assert narrowed.cells is not None
    statuses, numbers, _, _, boxes = run_example(programs, folder, lengths, t)
    python = [narrowed.solve(row) for row in lengths]
    assert statuses == [r.status for r in python] and set(statuses) == {"unique"}
    np.testing.assert_allclose(numbers, np.array([expected(r) for r in python]), rtol=0, atol=1e-9)
    assert boxes == [r.boxes for r in python]
    uniform = [ipanema3_bundle.solve(row).boxes for row in lengths]
    assert uniform != boxes  # the cells did change the first boxes
