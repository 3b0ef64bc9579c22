"""The C++ library from a controller (issue 13, point 3): per-call latency of Bundle::solve and
Tracker::solve in examples/cpp, next to Python's bundle.solve and tracker.solve, in one run.

    python tests/benchmarks/bench_cpp.py BUNDLE [--seconds 2] [--rate 1000] [--build DIR]
        [--noise SIGMA [--tolerance T]]

Builds examples/cpp against the installed package (cdprkit.cmake_dir()), writes a simulated
trajectory (cdprkit.apps.simulate.Trajectory, seed 0, speed limits 1.2 x its own bounds) as the
example's CSV, runs the example with and without --track, then solves the same samples from
Python. Latency = the whole call as the caller times it (steady_clock in C++, perf_counter in
Python); the statuses of the two sides are compared too. --noise adds Gaussian noise (seed 0) and
solves with a tolerance (default 4 sigma): the enclose path, Bundle::load(path, {tolerance}) in
C++ and tolerance= in Python.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import cdprkit
from cdprkit.apps.bench import machine
from cdprkit.apps.simulate import Trajectory

ROOT = Path(__file__).resolve().parents[2]


def speed_limits(trajectory: Trajectory) -> tuple[float, float]:
    ws = trajectory.workspace
    half = 0.5 * trajectory.margin * np.concatenate([ws.position_max - ws.position_min, ws.rotation_max - ws.rotation_min])
    rate = half * np.sum(trajectory.amplitudes * 2 * np.pi * trajectory.frequencies, axis=1)
    return float(np.linalg.norm(rate[:3])), float(np.sum(rate[3:]))


def build_example(build: Path) -> Path:
    cmake = shutil.which("cmake") or "cmake"
    configure = [cmake, "-S", str(ROOT / "examples" / "cpp"), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                 f"-DCMAKE_PREFIX_PATH={cdprkit.cmake_dir()}"]
    for command in (configure, [cmake, "--build", str(build)]):
        subprocess.run(command, check=True, capture_output=True)
    return build / "cdprkit_example"


def run_example(program: Path, bundle: str, csv: Path, *track) -> tuple[list[str], np.ndarray, np.ndarray, str]:
    out = subprocess.run([str(program), bundle, str(csv), *map(str, track)], check=True, capture_output=True, text=True)
    rows = [line.split() for line in out.stdout.splitlines() if not line.startswith("#")]
    tracked = np.array([r[20] == "tracked" for r in rows])
    return [r[1] for r in rows], np.array([float(r[22]) for r in rows]), tracked, out.stdout.splitlines()[-1]


def stats(us: np.ndarray) -> str:
    return f"{np.percentile(us, 50):8.1f} {np.percentile(us, 99):8.1f} {us.max():8.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle")
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--build", type=Path, default=None, help="build folder (default: a temporary one)")
    parser.add_argument("--noise", type=float, default=0.0, help="Gaussian length noise sigma (m)")
    parser.add_argument("--tolerance", type=float, default=None, help="default: 4 sigma (the geometry's without noise)")
    args = parser.parse_args()
    bundle = cdprkit.load_bundle(args.bundle)
    trajectory = Trajectory.random(bundle.geometry.workspace, seed=0)
    t = np.arange(int(args.seconds * args.rate)) / args.rate
    positions, angles = trajectory.at(t)
    lengths = bundle.geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    v, w = (1.2 * s for s in speed_limits(trajectory))
    if args.noise:
        lengths = lengths + np.random.default_rng(0).normal(0.0, args.noise, lengths.shape)
    tolerance = args.tolerance if args.tolerance is not None else (4 * args.noise if args.noise else None)
    options = {} if tolerance is None else {"tolerance": tolerance}
    flags = () if tolerance is None else ("--tolerance", repr(tolerance))

    with tempfile.TemporaryDirectory() as tmp:
        program = build_example(args.build or Path(tmp) / "build")
        csv = Path(tmp) / "trajectory.csv"
        csv.write_text("\n".join(",".join(repr(float(x)) for x in (s, *row)) for s, row in zip(t, lengths)) + "\n")
        cpp_status, cpp_solve, _, allocations = run_example(program, args.bundle, csv, *flags)
        trk_status, cpp_track, tracked, _ = run_example(program, args.bundle, csv, "--track", v, w, *flags)

    py_solve, py_track, py_status, py_trk_status = [], [], [], []
    for row in lengths:  # warm: the compiled solver is built on the first call
        bundle.solve(row, **options)
        break
    for row in lengths:
        start = time.perf_counter()
        py_status.append(bundle.solve(row, **options).status)
        py_solve.append(time.perf_counter() - start)
    tracker = bundle.tracker(v, w, **options)
    for s, row in zip(t, lengths):
        start = time.perf_counter()
        py_trk_status.append(tracker.solve(row, s).status)
        py_track.append(time.perf_counter() - start)
    py_solve, py_track = 1e6 * np.array(py_solve), 1e6 * np.array(py_track)

    print(f"{bundle.name}: {len(t)} samples at {args.rate:g} Hz, noise {args.noise:g} m, tolerance "
          f"{'geometry default' if tolerance is None else tolerance}, speed limits {v:.3f} m/s, {w:.3f} rad/s; {machine()}")
    print(f"{'per call, us':<28} {'p50':>8} {'p99':>8} {'max':>8}")
    print(f"{'C++ Bundle::solve':<28} {stats(cpp_solve[1:])}")
    print(f"{'Python bundle.solve':<28} {stats(py_solve)}")
    print(f"{'C++ Tracker::solve':<28} {stats(cpp_track[1:])}")
    print(f"{'Python tracker.solve':<28} {stats(py_track)}")
    print(f"ratio Python / C++ (p50): solve {np.median(py_solve) / np.median(cpp_solve[1:]):.2f}, "
          f"tracker {np.median(py_track) / np.median(cpp_track[1:]):.2f}")
    print(f"statuses equal: solve {cpp_status == py_status}, tracker {trk_status == py_trk_status}; "
          f"unique {cpp_status.count('unique')}/{len(t)}; tracked {int(tracked.sum())}")
    print(f"C++ {allocations.lstrip('# ')}")


if __name__ == "__main__":
    main()
