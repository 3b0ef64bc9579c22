"""Benchmark (not a test): `solve_log` on a simulated log, samples/s, where the time goes, peak memory.

The issue's goal is >= 20,000 samples/s for 100,000 samples at 1 kHz with `certified` on 2 cores.

    python tests/benchmarks/bench_solve_log.py [--samples 100000] [--rate 1000] [--method certified]
        [--bundle bundles/ipanema3-wek] [--format ros2|json] [--noise 0] [--threads 2] [--chunk 2000]
        [--no-tracking] [--keep DIR]

Prints the summary of `solve_log` (read / solve / write seconds), the network's share of the solve
(`predict_points` on the same lengths, timed separately), and the process's peak resident memory
(run it with --samples 10000 and 100000: the peak should not grow, the log is streamed).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--noise", type=float, default=0.0)
    parser.add_argument("--method", default="certified")
    parser.add_argument("--bundle", default=str(ROOT / "bundles" / "ipanema3-wek"))
    parser.add_argument("--format", default="ros2", choices=["ros2", "json"], help="input format (output: ros2 / foxglove)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--chunk", type=int, default=2000)
    parser.add_argument("--no-tracking", action="store_true")
    parser.add_argument("--keep", default=None, help="folder for the logs (default: a temporary one, removed)")
    args = parser.parse_args()

    from cdprkit.bundle import load_bundle
    from cdprkit.io import read_cable_lengths
    from cdprkit.apps import simulate_log, solve_log

    bundle = load_bundle(args.bundle)
    folder = Path(args.keep or tempfile.mkdtemp(prefix="bench-solve-"))
    folder.mkdir(parents=True, exist_ok=True)
    log, out = folder / f"sim-{args.format}.mcap", folder / "poses.mcap"
    t = time.perf_counter()
    simulate_log(bundle.geometry, log, args.samples, args.rate, args.noise, args.format, seed=0, force=True)
    print(f"simulated {args.samples} samples at {args.rate:g} Hz ({args.format}) in {time.perf_counter() - t:.1f} s, "
          f"{log.stat().st_size / 1e6:.1f} MB")  # fmt: skip
    bundle.solve_many(np.array([s.lengths for s, _ in zip(read_cable_lengths(log, bundle.geometry), range(10))]),
                      method=args.method)  # warm-up: compiled model, caches  # fmt: skip
    before = peak_mb()
    summary = solve_log(bundle, log, out, method=args.method, force=True, threads=args.threads, chunk=args.chunk,
                        tracking=not args.no_tracking)  # fmt: skip
    print(summary.describe())
    print(f"counts: {summary.counts}; output {out.stat().st_size / 1e6:.1f} MB")
    print(f"peak resident memory: {peak_mb():.0f} MB (after loading and warm-up: {before:.0f} MB)")

    # Where the solve time goes: the network alone on one chunk's lengths.
    lengths = np.array([s.lengths for s, _ in zip(read_cable_lengths(log, bundle.geometry), range(args.chunk))])
    t = time.perf_counter()
    bundle.predict_points(lengths)
    network_us = (time.perf_counter() - t) / len(lengths) * 1e6
    solve_us = summary.solve_seconds / max(summary.samples, 1) * 1e6
    print(f"per sample: solve {solve_us:.0f} us wall ({args.threads} threads), of which the network "
          f"{network_us:.0f} us (x {1 - summary.tracked / max(summary.samples, 1):.2f} of the samples); "
          f"per-pose solve times sum to {summary.pose_seconds / max(summary.samples, 1) * 1e6:.0f} us a sample "
          f"(network share + compiled solver, CPU time over all threads); "
          f"read {summary.read_seconds / summary.samples * 1e6:.0f} us, write {summary.write_seconds / summary.samples * 1e6:.0f} us")  # fmt: skip
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    if args.keep is None:
        for path in (log, out):
            path.unlink(missing_ok=True)
        folder.rmdir()


if __name__ == "__main__":
    main()
