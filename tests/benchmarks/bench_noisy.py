"""Benchmark (not a test): certified poses from noisy lengths (issue 11), every figure measured in one run.

    python tests/benchmarks/bench_noisy.py [--bundle /work/bundles-shared/ipanema3-default]
        [--samples 20000] [--threads 2] [--tight 20] [--seed 0]

Logs along a smooth simulated trajectory (`Trajectory.random`, 1 kHz) of the bundle's robot:
exact lengths (the reference throughput), Gaussian noise sigma = 0.1, 0.5, 1 and 2 mm at tolerance
4 sigma, a constant per-cable offset (uniform +-1 mm, an uncalibrated robot) plus sigma = 0.2 mm at
tolerance 2 mm, and an outlier log (sigma = 0.2 mm, tolerance 1 mm, one cable 20 mm off on every
tenth sample) for the `inconsistent` status. Per log: statuses, samples hitting a time limit,
throughput of `Bundle.solve_many` (chunks of 2000, wall time, network included) and its ratio to the
exact-length throughput, the per-sample time (the solver's own, steady_clock, plus the network's
share; on a loaded machine the maximum is mostly preemption), the widest position enclosure (median, max), how often injectivity was
proven too, and the enclosure's tightness: for `--tight` unique samples, poses drawn uniformly in
the enclosure's pose box (position x XYZ angles, which holds every consistent pose), those within the
tolerance kept, and the enclosure width on each position coordinate divided by their spread (a
sampled spread is at most the true extent of S, so the ratio is an upper estimate).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import cdprkit
from cdprkit.apps.simulate import Trajectory

ROOT = Path(__file__).resolve().parents[2]
CHUNK = 2000


def solve(bundle, lengths, tolerance, threads):
    parts, wall = [], time.perf_counter()
    for k in range(0, len(lengths), CHUNK):
        parts.append(bundle.solve_many(lengths[k:k + CHUNK], tolerance=tolerance, threads=threads, max_time_s=1.0))
    wall = time.perf_counter() - wall
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    return {name: cat(name) for name in ("status", "position_box", "angle_box", "time_s", "injective", "worst_cable")} | {
        "reason": sum((list(p.reason) for p in parts), []), "rate": len(lengths) / wall}


def times(t) -> str:
    return f"{np.median(t) * 1e6:.0f} us, {np.percentile(t, 99) * 1e6:.0f} us, {t.max() * 1e3:.1f} ms"


def tightness(geometry, lengths, tolerance, out, picks, rng, draws=400_000):
    ratios = []
    for k in picks:
        box = np.concatenate([out["position_box"][k], out["angle_box"][k]])
        u = rng.uniform(box[:, 0], box[:, 1], (draws, 6))
        fits = np.all(np.abs(geometry.inverse_kinematics(u[:, :3], cdprkit.rotation_xyz(u[:, 3:])) - lengths[k]) <= tolerance, axis=1)
        if fits.sum() < 50:
            continue
        spread = u[fits, :3].max(axis=0) - u[fits, :3].min(axis=0)
        ratios.append((box[:3, 1] - box[:3, 0]) / spread)
    return np.array(ratios)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bundle", default="/work/bundles-shared/ipanema3-default")
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--tight", type=int, default=20, help="unique samples per log for the tightness ratio")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    bundle = cdprkit.load_bundle(args.bundle)
    geometry = bundle.geometry
    rng = np.random.default_rng(args.seed)
    t = np.arange(args.samples) / 1000.0
    positions, angles = Trajectory.random(geometry.workspace, seed=args.seed).at(t)
    exact = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    m = geometry.num_cables
    bundle.solve_many(exact[:100], threads=args.threads)  # warm-up

    offsets = rng.uniform(-1e-3, 1e-3, m)
    outlier = exact + rng.normal(0, 2e-4, exact.shape)
    bad = np.arange(0, args.samples, 10)
    bad_cable = rng.integers(0, m, len(bad))
    outlier[bad, bad_cable] += 0.02
    logs = [("exact", exact, None)]
    logs += [(f"gauss {s * 1e3:g} mm", exact + rng.normal(0, s, exact.shape), 4 * s) for s in (1e-4, 5e-4, 1e-3, 2e-3)]
    logs += [("offset +-1 mm + 0.2 mm", exact + offsets + rng.normal(0, 2e-4, exact.shape), 2e-3)]
    logs += [("outlier 20 mm, 0.2 mm", outlier, 1e-3)]

    print(f"bundle    {args.bundle} ({geometry.name}), {args.samples} samples a log, {args.threads} threads")
    print(f"machine   {platform.processor() or platform.machine()}, {platform.python_implementation()} {platform.python_version()}")
    header = ("log", "tolerance", "statuses", "time limit", "samples/s", "vs exact", "time/sample median, p99, max",
              "width med/max", "injective", "tightness x/y/z (median, max)")
    print(" | ".join(header))
    base = None
    for name, lengths, tol in logs:
        out = solve(bundle, lengths, tol, args.threads)
        base = base or out["rate"]
        names, counts = np.unique(out["status"], return_counts=True)
        statuses = ", ".join(f"{c} {n}" for n, c in zip(names, counts))
        limited = sum("time limit" in r for r in out["reason"])
        width = np.max(out["position_box"][:, :, 1] - out["position_box"][:, :, 0], axis=1)
        unique = np.flatnonzero(out["status"] == "unique")
        tight = "-"
        if tol:
            picks = rng.choice(unique, size=min(args.tight, len(unique)), replace=False)
            r = tightness(geometry, lengths, tol, out, picks, rng)
            if len(r):
                tight = " / ".join(f"{np.median(r[:, d]):.2f}, {r[:, d].max():.2f}" for d in range(3))
        row = (name, "-" if tol is None else f"{tol * 1e3:g} mm", statuses, str(limited), f"{out['rate']:.0f}",
               f"{out['rate'] / base:.2f}", times(out["time_s"]),
               f"{np.nanmedian(width[unique]) * 1e3:.3g} / {np.nanmax(width[unique]) * 1e3:.3g} mm" if len(unique) else "-",
               f"{out['injective'][unique].mean():.3f}" if len(unique) else "-", tight)
        print(" | ".join(row))
        if name.startswith("outlier"):
            inc = out["status"] == "inconsistent"
            flagged = inc[bad]
            named = out["worst_cable"][bad][flagged] == bad_cable[flagged]
            clean = np.setdiff1d(np.arange(len(lengths)), bad)
            # CPU time of one compiled solve (thread_time around the call, Python call included):
            # wall times on a loaded machine include preemption
            from cdprkit.fk.interval import interval_model, solver_params

            _, model = interval_model(geometry)
            rows = np.flatnonzero(inc)[:300]
            guess = bundle.predict_points(lengths[rows]).reshape(len(rows), -1)
            half = np.asarray(bundle.bound, dtype=float).reshape(-1)
            cpu, params = [], solver_params({"tolerance": tol, "enclose": True})
            for k, row in enumerate(rows):
                region = np.stack([guess[k] - half, guess[k] + half], axis=1)
                c0 = time.thread_time()
                model.solve(lengths[row], region, params)
                cpu.append(time.thread_time() - c0)
            cpu = np.array(cpu)
            print(f"          inconsistent samples, CPU time a solve: median {np.median(cpu) * 1e6:.0f} us, "
                  f"max {cpu.max() * 1e3:.2f} ms ({len(rows)} samples)")
            print(f"          outlier samples: {flagged.sum()} of {len(bad)} inconsistent, worst cable named right in "
                  f"{named.sum()} of them; inconsistent time max {out['time_s'][inc].max() * 1e3:.2f} ms; "
                  f"{inc[clean].sum()} of {len(clean)} clean samples inconsistent")


if __name__ == "__main__":
    main()
