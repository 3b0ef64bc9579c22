"""Benchmark (not a test): whole-region interval FK on IPAnema 3 over the paper's test region.

The paper (Table 1, "Interval Algorithm"): 4 x 4 x 3 m, +-10 deg about each XYZ axis, accuracy
1e-5 m; 60,690 boxes on average (173,356 max), 0.292 s average (0.764 s max) on an i7-2600K.

    python tests/benchmarks/bench_interval.py [--poses 20] [--seed 0] [--geometry geometries/ipanema3.yaml]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import cdprkit

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--geometry", default=str(ROOT / "geometries" / "ipanema3.yaml"))
    parser.add_argument("--size", type=float, nargs=3, default=[4.0, 4.0, 3.0], metavar=("X", "Y", "Z"))
    parser.add_argument("--angle", type=float, default=10.0, help="+- degrees about each axis")
    parser.add_argument("--accuracy", type=float, default=1e-5)
    parser.add_argument("--max-time", type=float, default=60.0)
    args = parser.parse_args()

    geometry = cdprkit.Geometry.from_yaml(args.geometry)
    region = geometry.workspace.centred_box(args.size, args.angle)
    positions, angles = cdprkit.sample_poses(region, args.poses, seed=args.seed)
    rotations = cdprkit.rotation_xyz(angles)
    lengths = geometry.inverse_kinematics(positions, rotations)
    cdprkit.solve(geometry, lengths[0], region=region, accuracy=args.accuracy)  # warm-up (model cache)

    boxes, times, statuses, errors = [], [], {}, []
    wall = time.perf_counter()
    for p, R, l in zip(positions, rotations, lengths):
        result = cdprkit.solve(geometry, l, region=region, accuracy=args.accuracy, max_time_s=args.max_time)
        boxes.append(result.boxes)
        times.append(result.time_s)
        statuses[result.status] = statuses.get(result.status, 0) + 1
        if result.position is not None:
            errors.append(float(np.linalg.norm(result.position - p)))
    wall = time.perf_counter() - wall

    print(f"geometry  {geometry.name}, region {args.size} m, +-{args.angle} deg, accuracy {args.accuracy} m")
    print(f"machine   {platform.processor() or platform.machine()}, {platform.python_implementation()} {platform.python_version()}")
    print(f"poses     {args.poses} (seed {args.seed}); statuses {statuses}")
    print(f"boxes     avg {np.mean(boxes):.0f}  max {np.max(boxes)}  min {np.min(boxes)}")
    print(f"time/pose avg {np.mean(times):.4f} s  max {np.max(times):.4f} s  (inside C++); wall {wall:.2f} s total")
    if errors:
        print(f"position  max error {max(errors):.2e} m")
    print("paper     boxes avg 60690 max 173356; time avg 0.292 s max 0.764 s (i7-2600K)")


if __name__ == "__main__":
    main()
