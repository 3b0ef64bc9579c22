"""Benchmark (not a test): box counts and times of the interval solver on IPAnema 3 for the figures
in docs/interval.md, in one run:

  local        exact lengths, a local region around the true pose (+-2 cm, +-1 deg: the network path);
  noisy        0.1 mm Gaussian noise, 0.5 mm tolerance: the certified fast path (a box of +-0.7 mm
               around the true points) and a whole-region search (2 x 2 x 1 m, +-5 deg);
  edge         the tolerance edge of tests/test_claims_tolerance.py: lengths at 50 digits (mpmath),
               every cable at +-eps (1 - 1e-9), eps 0.1 / 0.5 / 2 mm, four sign patterns, local and
               certified fast path, under --max-time (the all-plus and all-minus patterns make S a
               thin sliver: the worst case of noisy logs), and for those two a whole-region search
               (the paper's 4 x 4 x 3 m, +-10 deg) and the enclose path (a box of +-0.7 mm around
               the true points as the guess, as `certified` with a tolerance runs it).

    python tests/benchmarks/bench_tolerance.py [--poses 20] [--seed 0] [--max-time 60]
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import mpmath
import numpy as np

import cdprkit
from cdprkit import Workspace
from cdprkit.fk import interval_model

ROOT = Path(__file__).resolve().parents[2]


def mp_pose(geometry, reference, p, a):
    """Lengths and reference points of a pose at 50 digits."""
    with mpmath.workdps(50):
        x, y, z = (mpmath.mpf(float(v)) for v in a)
        Rx = mpmath.matrix([[1, 0, 0], [0, mpmath.cos(x), -mpmath.sin(x)], [0, mpmath.sin(x), mpmath.cos(x)]])
        Ry = mpmath.matrix([[mpmath.cos(y), 0, mpmath.sin(y)], [0, 1, 0], [-mpmath.sin(y), 0, mpmath.cos(y)]])
        Rz = mpmath.matrix([[mpmath.cos(z), -mpmath.sin(z), 0], [mpmath.sin(z), mpmath.cos(z), 0], [0, 0, 1]])
        R, r = Rx * Ry * Rz, mpmath.matrix([mpmath.mpf(float(v)) for v in p])
        vec = lambda v: mpmath.matrix([mpmath.mpf(float(c)) for c in v])  # noqa: E731
        lengths = [mpmath.norm(vec(an) - r - R * vec(b)) for an, b in zip(geometry.anchors, geometry.platform_points)]
        points = np.array([float(c) for b in reference.points for c in (r + R * vec(b))])
    return lengths, points


def row(name, results):
    boxes = np.array([r.boxes for r in results])
    times = np.array([r.time_s for r in results])
    counts = {}
    for r in results:
        counts[r.status] = counts.get(r.status, 0) + 1
    limited = sum("limit" in r.reason for r in results)
    return (f"| {name} | {len(results)} | {np.median(boxes):.0f} | {boxes.max()} | {1e3 * np.median(times):.2f} ms | "
            f"{1e3 * times.max():.2f} ms | {limited} | {', '.join(f'{v} {k}' for k, v in sorted(counts.items()))} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-time", type=float, default=60.0, help="max_time_s of each solve")
    parser.add_argument("--edge-poses", type=int, default=2, help="poses for the tolerance-edge rows")
    args = parser.parse_args()

    geometry = cdprkit.Geometry.from_yaml(ROOT / "geometries" / "ipanema3.yaml")
    reference, _ = interval_model(geometry)
    test_region = geometry.workspace.centred_box(np.array([4.0, 4.0, 3.0]), 10)
    noisy_region = geometry.workspace.centred_box(np.array([2.0, 2.0, 1.0]), 5)
    rng = np.random.default_rng(args.seed)
    lines = []

    positions, angles = cdprkit.sample_poses(test_region, args.poses, seed=args.seed)
    rotations = cdprkit.rotation_xyz(angles)
    exact = geometry.inverse_kinematics(positions, rotations)
    local = [Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1)) for p, a in zip(positions, angles)]
    cdprkit.solve(geometry, exact[0], region=local[0])  # warm-up (model cache)
    lines.append(row("local ±2 cm ±1°, exact lengths", [cdprkit.solve(geometry, l, region=w, max_time_s=args.max_time) for l, w in zip(exact, local)]))

    positions, angles = cdprkit.sample_poses(noisy_region, args.poses, seed=args.seed + 1)
    rotations = cdprkit.rotation_xyz(angles)
    noisy = geometry.inverse_kinematics(positions, rotations) + rng.normal(0, 1e-4, (args.poses, geometry.num_cables))
    points = cdprkit.pose_to_points(reference, positions, rotations).reshape(args.poses, -1)
    guesses = [np.stack([x - 7e-4, x + 7e-4], axis=1) for x in points]
    lines.append(row("noisy 0.1 mm, tol 0.5 mm, certified fast path", [
        cdprkit.solve(geometry, l, region=b, tolerance=5e-4, fast_proof=True, max_time_s=args.max_time) for l, b in zip(noisy, guesses)]))
    lines.append(row("noisy 0.1 mm, tol 0.5 mm, whole 2×2×1 m ±5°", [
        cdprkit.solve(geometry, l, region=noisy_region, tolerance=5e-4, max_time_s=args.max_time) for l in noisy]))

    positions, angles = cdprkit.sample_poses(test_region, args.edge_poses, seed=args.seed + 2)
    patterns = {"all +": np.ones(8), "all −": -np.ones(8), "alternating": np.resize([1.0, -1.0], 8),
                "random": rng.choice([-1.0, 1.0], 8)}
    for eps in (1e-4, 5e-4, 2e-3):
        for name, signs in patterns.items():
            local_results, fast_results, whole_results, enclose_results = [], [], [], []
            for p, a in zip(positions, angles):
                L, x = mp_pose(geometry, reference, p, a)
                with mpmath.workdps(50):
                    l = np.array([float(Li + int(s) * mpmath.mpf(eps) * (1 - mpmath.mpf("1e-9"))) for Li, s in zip(L, signs)])
                w = Workspace(p - 0.02, p + 0.02, a - np.radians(1), a + np.radians(1))
                local_results.append(cdprkit.solve(geometry, l, region=w, tolerance=eps, max_time_s=args.max_time))
                box = np.stack([x - 4e-4, x + 7e-4], axis=1)
                fast_results.append(cdprkit.solve(geometry, l, region=box, tolerance=eps, fast_proof=True, max_time_s=args.max_time))
                if name in ("all +", "all −"):
                    whole_results.append(cdprkit.solve(geometry, l, region=test_region, tolerance=eps, max_time_s=args.max_time))
                    enclose_results.append(cdprkit.solve(geometry, l, region=np.stack([x - 7e-4, x + 7e-4], axis=1),
                                                         tolerance=eps, enclose=True, max_time_s=args.max_time))
            lines.append(row(f"edge ε {eps * 1e3:g} mm, {name}, local", local_results))
            lines.append(row(f"edge ε {eps * 1e3:g} mm, {name}, certified fast path", fast_results))
            if whole_results:
                lines.append(row(f"edge ε {eps * 1e3:g} mm, {name}, whole 4×4×3 m ±10°", whole_results))
                lines.append(row(f"edge ε {eps * 1e3:g} mm, {name}, enclose path", enclose_results))

    print(f"IPAnema 3, seed {args.seed}, max_time_s {args.max_time}; machine {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}; times inside C++, one thread")
    print("\n| case | samples | boxes median | boxes max | time median | time max | stopped by a limit | statuses |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
