"""One pose from Python (issue 13, point 1): `bundle.solve(lengths)` latency beside the compiled time.

    python tests/benchmarks/bench_latency.py [BUNDLE] [--poses 2000] [--seed 0]

Poses in the paper's test region; warm bundle (one solve first). For each pose, the compiled time
is the result's own time_s (network pass + certified solve, measured in C++), the call latency is
perf_counter around `bundle.solve`; both are measured on the same calls, so their ratio holds on a
busy machine. Then runs the batch path (`solve_many`, one thread) on the same poses, in a loop of
its own, for comparison.
Goal: median latency <= 1.5 x median compiled time.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdprkit
from cdprkit.apps.bench import bench_region, machine
from cdprkit.model.rotations import rotation_xyz
from cdprkit.model.sampling import sample_poses

DEFAULT_BUNDLE = "/work/bundles-shared/ipanema3-default"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", nargs="?", default=DEFAULT_BUNDLE)
    parser.add_argument("--poses", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    bundle = cdprkit.load_bundle(args.bundle)
    geometry = bundle.geometry
    positions, angles = sample_poses(bench_region(geometry.workspace), args.poses, args.seed)
    lengths = geometry.inverse_kinematics(positions, rotation_xyz(angles))
    rows = [np.ascontiguousarray(row) for row in lengths]
    bundle.solve(rows[0])  # warm: compiled network, model, caches
    figures = {key: np.empty(len(rows)) for key in
               ("bundle.solve compiled", "bundle.solve latency", "solve_many(1 row) time_s", "solve_many(1 row) latency")}
    statuses: dict[str, int] = {}
    statuses_many: dict[str, int] = {}
    # Two loops, not one interleaved: a controller calls bundle.solve back to back, and solve_many's
    # ~300 µs of numpy between two calls would leave each one with cold caches.
    for k, row in enumerate(rows):
        start = time.perf_counter()
        result = bundle.solve(row)
        figures["bundle.solve latency"][k] = time.perf_counter() - start
        figures["bundle.solve compiled"][k] = result.time_s
        statuses[result.status] = statuses.get(result.status, 0) + 1
    for k, row in enumerate(rows):
        start = time.perf_counter()
        before = bundle.solve_many(row[None], threads=1)[0]
        figures["solve_many(1 row) latency"][k] = time.perf_counter() - start
        figures["solve_many(1 row) time_s"][k] = before.time_s
        statuses_many[before.status] = statuses_many.get(before.status, 0) + 1
    assert statuses_many == statuses, (statuses_many, statuses)
    print(f"{machine()}\nbundle {bundle.path}, {args.poses} poses (seed {args.seed}), statuses {statuses}")
    print(f"{'':28}{'median':>10}{'mean':>10}{'p99':>10}")
    for label, values in figures.items():
        print(f"{label:28}" + "".join(f"{1e6 * v:8.1f}µs" for v in
                                      (np.median(values), values.mean(), np.quantile(values, 0.99))))
    for label in ("bundle.solve", "solve_many(1 row)"):
        latency = figures[f"{label} latency"]
        compiled = figures["bundle.solve compiled"]
        print(f"{label} latency / compiled (bundle.solve's time_s): median {np.median(latency) / np.median(compiled):.2f}, "
              f"mean {latency.mean() / compiled.mean():.2f}  (goal <= 1.5)")

if __name__ == "__main__":
    main()
