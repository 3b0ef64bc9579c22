"""Benchmark (not a test): how the certified path's time grows with the width of the box it proves.

    python tests/benchmarks/bench_box_width.py BUNDLE... [--poses 200] [--widths 1 3 10 30]
        [--offset 0.6] [--compare-widen]

For poses from the central 90 % of each bundle's workspace it builds boxes of half-width h (mm) around
the *true* reference points (so every box holds the pose, whatever the network's error) and runs the
certified solve on them: the median and mean time and boxes per h. It shows where the one-shot proof
(Newton, one Krawczyk test on the whole box) gives way to branch and bound, which is the scale the
second training pass (`refine.target`, docs/pipeline.md) aims the fit below.

--offset F moves each box's middle off the pose by up to F x h per coordinate (seeded), as a
network guess is; --compare-widen solves every box with and without the wide-domain proof
(`widen`, docs/interval.md) in the same run and prints both and their ratio.
"""

from __future__ import annotations

import argparse

import numpy as np

import cdprkit
from cdprkit.fk import certified
from cdprkit.fk.interval import _options
from cdprkit.model.reference_points import pose_to_points
from cdprkit.model.rotations import rotation_xyz
from cdprkit.model.sampling import sample_poses
from cdprkit.train.refine import platform_scale


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bundles", nargs="+")
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--widths", type=float, nargs="+", default=[1.0, 3.0, 10.0, 30.0], help="half-widths, mm")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--offset", type=float, default=0.0, help="box middle off the pose by up to this x h")
    parser.add_argument("--compare-widen", action="store_true", help="also without widen, side by side")
    args = parser.parse_args()
    for path in args.bundles:
        bundle = cdprkit.load_bundle(path)
        geometry = bundle.geometry
        positions, angles = sample_poses(geometry.workspace.scaled(0.9, 0.9), args.poses, args.seed)
        rotations = rotation_xyz(angles)
        lengths = geometry.inverse_kinematics(positions, rotations)
        truth = pose_to_points(bundle.reference, positions, rotations).reshape(args.poses, -1)
        params = dict(_options(geometry, certified.DEFAULT_ACCURACY, None, {}), fast_proof=True)
        shift = np.random.default_rng(args.seed + 1).uniform(-1.0, 1.0, truth.shape) * args.offset
        print(f"{bundle.name} (platform radius {platform_scale(geometry):.3g} m)")
        for h in args.widths:
            centre = truth + shift * h * 1e-3
            regions = np.stack([centre - h * 1e-3, centre + h * 1e-3], axis=-1)
            runs = [("", dict(params, widen=True))] + ([("no widen", dict(params, widen=False))] if args.compare_widen else [])
            means = []
            for label, options in runs:
                solved = certified._compiled(geometry, lengths, regions, options, 1)
                means.append(solved.time_s.mean())
                print(f"  half-width {h:6.1f} mm{' ' + label if label else ''}: certified median "
                      f"{np.median(solved.time_s) * 1e6:7.0f} µs, mean {solved.time_s.mean() * 1e6:7.0f} µs, "
                      f"boxes median {np.median(solved.boxes):.0f} max {solved.boxes.max()}, "
                      f"unique {(solved.status == 'unique').sum()}/{args.poses}")
            if len(means) == 2:
                print(f"  half-width {h:6.1f} mm: mean time with / without widen {means[0] / means[1]:.2f}")


if __name__ == "__main__":
    main()
