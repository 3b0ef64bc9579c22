"""The certified one-box proof step by step (issue 13, point 4), this checkout next to a baseline
source tree, in one run.

    python tests/benchmarks/bench_proof_steps.py BUNDLE [--baseline SRC ...] [--poses 1000] [--passes 10]
        [--rounds 2]

The poses are `cdprkit bench`'s (the paper's test region scaled to the robot, seed 0), each with the
network's guess and the calibrated box around it, as `solve_many` builds them. proof_steps.cpp is
compiled once against this checkout's src/solver.cpp and once against SRC's (for example a copy of
main: `git archive main | tar -x -C /tmp/main-src`; --baseline again for more trees, such as main
with one change after another), with the library's IEEE flags, and the programs run in turn,
`--rounds` times each. Each figure is thread CPU time in microseconds a
pose, the best of `--passes` passes over the poses (other jobs' time slices drop out, their cache
effects stay). The last lines say whether the two builds gave the same statuses and position
enclosures, bit for bit, and where not: statuses, enclosure widths, and whether the sampled pose
lies in each enclosure. Needs g++ (or $CXX).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

import cdprkit
from cdprkit.apps.bench import bench_region, machine
from cdprkit.fk.interval import interval_model
from cdprkit.model.rotations import rotation_xyz
from cdprkit.model.sampling import sample_poses

ROOT = Path(__file__).resolve().parents[2]
FLAGS = ["-O3", "-DNDEBUG", "-std=c++17", "-fno-fast-math", "-ffp-contract=off", "-fno-math-errno"]


def write_poses(bundle, poses: int, path: Path) -> np.ndarray:
    geometry = bundle.geometry
    reference, _ = interval_model(geometry)
    positions, angles = sample_poses(bench_region(geometry.workspace), poses, 0)
    lengths = geometry.inverse_kinematics(positions, rotation_xyz(angles))
    points = bundle.predict_points(lengths)
    centre = points.reshape(len(lengths), -1)
    half = bundle.bound_for(points).reshape(centre.shape)
    lines = [f"{geometry.num_cables} {reference.points.shape[0]} {reference.handedness} "
             f"{float(geometry.cable_length_tolerance)!r} {len(lengths)}"]
    for values in (geometry.anchors, geometry.platform_points, reference.conversion, reference.points):
        lines.append(" ".join(repr(float(v)) for v in np.ravel(values)))
    for k in range(len(lengths)):
        lines.append(" ".join(repr(float(v)) for v in np.concatenate([lengths[k], centre[k] - half[k], centre[k] + half[k]])))
    path.write_text("\n".join(lines) + "\n")
    return positions


def read_results(path: Path) -> tuple[list[str], list[np.ndarray]]:
    """Each pose's status and position enclosures (k x 3 x 2)."""
    statuses, boxes = [], []
    for line in path.read_text().splitlines():
        words = line.split()
        statuses.append(words[0])
        boxes.append(np.array([float(v) for v in words[1:]]).reshape(-1, 3, 2))
    return statuses, boxes


def compare(positions: np.ndarray, baseline: Path, this: Path) -> None:
    """Where two builds differ: statuses, enclosure widths (this / baseline), and how far the
    sampled pose (the lengths are its inverse kinematics, rounded) lies outside each enclosure."""
    (s0, b0), (s1, b1) = read_results(baseline), read_results(this)
    print(f"statuses the same: {sum(a == b for a, b in zip(s0, s1))} / {len(s0)}")
    ratios, outside, disjoint = [], {"baseline": -np.inf, "this checkout": -np.inf}, 0
    for k, (x, y) in enumerate(zip(b0, b1)):
        if len(x) != 1 or len(y) != 1:
            continue
        w0, w1 = x[0, :, 1] - x[0, :, 0], y[0, :, 1] - y[0, :, 0]
        ratios.extend(w1 / np.maximum(w0, 1e-300))
        disjoint += bool(np.any((y[0, :, 0] > x[0, :, 1]) | (x[0, :, 0] > y[0, :, 1])))
        for name, box in (("baseline", x), ("this checkout", y)):
            gap = np.maximum(box[0, :, 0] - positions[k], positions[k] - box[0, :, 1]).max()
            outside[name] = max(outside[name], float(gap))
    r = np.array(ratios)
    print(f"position enclosure widths, this checkout / baseline: min 1 {r.min() - 1:+.2g}, median 1 {np.median(r) - 1:+.2g}, "
          f"max 1 {r.max() - 1:+.2g}; disjoint enclosures: {disjoint}")
    print("largest distance (m) of the sampled pose outside the enclosure (<= 0: inside): " +
          ", ".join(f"{name} {gap:.3g}" for name, gap in outside.items()))


def build(source: Path, out: Path) -> Path:
    compiler = os.environ.get("CXX") or shutil.which("g++") or "c++"
    solver = source / "cdprkit" / "cpp" / "src" / "solver.cpp"
    command = [compiler, *FLAGS, f"-I{source / 'cdprkit' / 'cpp' / 'include'}", f'-DSOLVER_CPP="{solver}"',
               str(ROOT / "tests" / "benchmarks" / "proof_steps.cpp"), "-o", str(out), "-lpthread"]
    subprocess.run(command, check=True, capture_output=True)
    return out


def run(program: Path, data: Path, passes: int, out: Path) -> dict[str, float]:
    text = subprocess.run([str(program), str(data), str(passes), str(out)], check=True, capture_output=True,
                          text=True).stdout
    return {line[:34].strip(): float(line[34:]) for line in text.splitlines() if line.strip()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bundle")
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="another source tree (its cdprkit/cpp) to compare with (repeatable)")
    parser.add_argument("--poses", type=int, default=1000)
    parser.add_argument("--passes", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    bundle = cdprkit.load_bundle(args.bundle)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        positions = write_poses(bundle, args.poses, tmp / "poses.txt")
        names = ["baseline"] if len(args.baseline) == 1 else [f"baseline {k + 1}" for k in range(len(args.baseline))]
        builds = {name: build(source.resolve(), tmp / name.replace(" ", "")) for name, source in zip(names, args.baseline)}
        builds["this checkout"] = build(ROOT, tmp / "this")
        times: dict[str, list[dict[str, float]]] = {name: [] for name in builds}
        for _ in range(args.rounds):
            for name, program in builds.items():
                times[name].append(run(program, tmp / "poses.txt", args.passes, tmp / f"{name}.txt"))
        print(f"{args.poses} poses of `cdprkit bench` on {bundle.name}; {machine()}; load average "
              f"{os.getloadavg()[0]:.1f}")
        print(f"thread CPU µs a pose, best of {args.passes} passes; the builds run in turn, round by round "
              f"({' / '.join(builds)})")
        steps = list(next(iter(times.values()))[0])
        print(f"{'step':34} " + " ".join(f"{name + ' ' + str(r + 1):>16}" for name in builds for r in range(args.rounds)))
        for step in steps:
            print(f"{step:34} " + " ".join(f"{t[step]:16.2f}" for name in builds for t in times[name]))
        for name, source in zip(names, args.baseline):
            print(f"== {name}: {source}")
            whole = "solve_interval (whole)"
            ratio = min(t[whole] for t in times["this checkout"]) / min(t[whole] for t in times[name])
            print(f"whole solve, this checkout / {name} (best rounds): {ratio:.2f}")
            same = (tmp / f"{name}.txt").read_text() == (tmp / "this checkout.txt").read_text()
            print("statuses and position enclosures bit for bit the same:", "yes" if same else "NO")
            if not same:
                compare(positions, tmp / f"{name}.txt", tmp / "this checkout.txt")


if __name__ == "__main__":
    main()
