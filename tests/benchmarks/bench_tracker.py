"""Streaming tracker (issue 13, point 2): per-call latency of `tracker.solve(lengths, t)` at 1 kHz.

    python tests/benchmarks/bench_tracker.py [BUNDLE] [--seconds 10] [--noise 0] [--tolerance T]

A simulated trajectory (cdprkit.apps.simulate.Trajectory, seed 0) sampled at 1 kHz; the speed
limits are 1.2 x the trajectory's largest speeds between samples (--limits measured, default) or
1.2 x the bounds of its sinusoids (--limits analytic, about twice as loose). Each sample is solved by the tracker and, in the
same loop, by `bundle.solve` (the certified method from the network's guess), so both latency
columns come from one run. Latency = perf_counter around the Python call; compiled = the
result's time_s. Goals (issue 13): p99 <= 50 µs, max <= 250 µs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdprkit
from cdprkit.apps.bench import machine
from cdprkit.apps.simulate import Trajectory

DEFAULT_BUNDLE = "/work/bundles-shared/ipanema3-default"


def speed_limits(trajectory: Trajectory) -> tuple[float, float]:
    ws = trajectory.workspace
    half = 0.5 * trajectory.margin * np.concatenate([ws.position_max - ws.position_min, ws.rotation_max - ws.rotation_min])
    rate = half * np.sum(trajectory.amplitudes * 2 * np.pi * trajectory.frequencies, axis=1)
    return float(np.linalg.norm(rate[:3])), float(np.sum(rate[3:]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", nargs="?", default=DEFAULT_BUNDLE)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--noise", type=float, default=0.0, help="Gaussian length noise sigma (m)")
    parser.add_argument("--tolerance", type=float, default=None, help="default: 4 sigma (geometry's when noise 0)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--limits", choices=("measured", "analytic"), default="measured")
    args = parser.parse_args()
    bundle = cdprkit.load_bundle(args.bundle)
    geometry = bundle.geometry
    trajectory = Trajectory.random(geometry.workspace, seed=args.seed)
    t = np.arange(int(args.seconds * args.rate)) / args.rate
    positions, angles = trajectory.at(t)
    lengths = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    if args.noise:
        lengths = lengths + np.random.default_rng(args.seed).normal(0.0, args.noise, lengths.shape)
    tolerance = args.tolerance if args.tolerance is not None else (4 * args.noise if args.noise else None)
    options = {} if tolerance is None else {"tolerance": tolerance}
    if args.limits == "analytic":
        v, w = speed_limits(trajectory)
    else:
        rotations = cdprkit.rotation_xyz(angles)
        step = np.diff(t)
        v = float(np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1) / step))
        relative = np.einsum("nji,njk->nik", rotations[:-1], rotations[1:])  # R_k^T R_k+1
        turn = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1))
        w = float(np.max(turn / step))
    tracker = bundle.tracker(max_speed=1.2 * v, max_angular_speed=1.2 * w, **options)
    bundle.solve(lengths[0], **options)  # warm
    n = len(t)
    figures = {key: np.empty(n) for key in ("tracker latency", "tracker compiled", "solve latency", "solve compiled")}
    statuses: dict[str, dict[str, int]] = {"tracker": {}, "solve": {}}
    enclosed = 0
    for k in range(n):
        row = lengths[k]
        start = time.perf_counter()
        r = tracker.solve(row, t[k])
        figures["tracker latency"][k] = time.perf_counter() - start
        figures["tracker compiled"][k] = r.time_s
        start = time.perf_counter()
        s = bundle.solve(row, **options)
        figures["solve latency"][k] = time.perf_counter() - start
        figures["solve compiled"][k] = s.time_s
        for name, res in (("tracker", r), ("solve", s)):
            statuses[name][res.status] = statuses[name].get(res.status, 0) + 1
        if r.position_box is not None:
            enclosed += bool(np.all((r.position_box[:, 0] <= positions[k]) & (positions[k] <= r.position_box[:, 1])))
    print(f"{machine()}\nbundle {bundle.path}; {n} samples at {args.rate:g} Hz, noise {args.noise:g} m, "
          f"tolerance {tolerance if tolerance is not None else 'geometry default'}; limits {1.2 * v:.3f} m/s, "
          f"{1.2 * w:.3f} rad/s ({args.limits})")
    print(f"tracker: {statuses['tracker']}, {tracker.tracked} tracked, {tracker.fallbacks} fell back to the network; "
          f"true position enclosed in {enclosed}/{n}")
    print(f"bundle.solve: {statuses['solve']}")
    print(f"{'':20}{'p50':>10}{'p99':>10}{'max':>10}{'mean':>10}")
    for label, values in figures.items():
        print(f"{label:20}" + "".join(f"{1e6 * x:8.1f}µs" for x in
                                      (np.median(values), np.quantile(values, 0.99), values.max(), values.mean())))


if __name__ == "__main__":
    main()
