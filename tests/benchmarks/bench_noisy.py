"""Benchmark (not a test): certified poses from noisy lengths (issue 11), every figure measured in one run.

    python tests/benchmarks/bench_noisy.py [--bundle /work/bundles-shared/ipanema3-default]
        [--samples 20000] [--threads 2] [--tight 20] [--seed 0]

Logs along a smooth simulated trajectory (`Trajectory.random`, 1 kHz) of the bundle's robot:
exact lengths (the reference throughput), Gaussian noise sigma = 0.1, 0.5, 1 and 2 mm at tolerance
4 sigma, a constant per-cable offset (uniform +-1 mm, an uncalibrated robot) plus sigma = 0.2 mm at
tolerance 2 mm, and an outlier log (sigma = 0.2 mm, tolerance 1 mm, one cable 20 mm off on every
tenth sample) for the `inconsistent` status. Per log: statuses, samples hitting a time limit,
throughput of `Bundle.solve_many` (chunks of 2000, wall time, network included) and its ratio to the
exact-length throughput (each chunk timed right after the same chunk of exact lengths, so that both
see the same load; the exact row compares exact with exact), the per-sample time (the solver's own, steady_clock, plus the network's
share; on a loaded machine the maximum is mostly preemption), the widest position enclosure (median, max), how often injectivity was
proven too, and the enclosure's tightness: for `--tight` unique samples, the enclosure width on each
position coordinate divided by the extent of S, estimated two ways: "sampled", the spread of the poses
drawn uniformly in the enclosure's pose box (position x XYZ angles, which holds every consistent pose)
that are within the tolerance (it underestimates the extent, so that ratio is too high), and
"optimised", the spread of those and of the poses that maximise and minimise each position
coordinate subject to every length within the tolerance (casadi's ipopt from the witness and two
sampled poses), each kept only when its lengths (numpy) are within the tolerance, so that it is a
pose of S: a closer estimate of the extent, still at most the true one.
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


def solve(bundle, lengths, tolerance, threads, exact):
    """The log in chunks, each right after the same chunk of the exact-length log: the two rates
    see the same machine load (it changes by 2x within minutes on a shared machine)."""
    parts, wall, wall_exact = [], 0.0, 0.0
    for k in range(0, len(lengths), CHUNK):
        t0 = time.perf_counter()
        bundle.solve_many(exact[k:k + CHUNK], threads=threads, max_time_s=1.0)
        t1 = time.perf_counter()
        parts.append(bundle.solve_many(lengths[k:k + CHUNK], tolerance=tolerance, threads=threads, max_time_s=1.0))
        wall_exact += t1 - t0
        wall += time.perf_counter() - t1
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    return {name: cat(name) for name in ("status", "position_box", "angle_box", "time_s", "injective", "worst_cable",
                                         "position", "rotation")} | {
        "reason": sum((list(p.reason) for p in parts), []), "rate": len(lengths) / wall,
        "exact_rate": len(lengths) / wall_exact}


def times(t) -> str:
    return f"{np.median(t) * 1e6:.0f} us, {np.percentile(t, 99) * 1e6:.0f} us, {t.max() * 1e3:.1f} ms"


class Extremes:
    """Poses of S at the extremes of each position coordinate: maximise / minimise it subject to
    |l_i(u) - target_i| <= tolerance (casadi's ipopt, bounds not relaxed), kept only when numpy's
    inverse kinematics confirms every length within the tolerance."""

    def __init__(self, geometry):
        import casadi as ca

        u, target = ca.SX.sym("u", 6), ca.SX.sym("target", geometry.num_cables)
        a, b, c = u[3], u[4], u[5]
        rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca.cos(a), -ca.sin(a)), ca.horzcat(0, ca.sin(a), ca.cos(a)))
        ry = ca.vertcat(ca.horzcat(ca.cos(b), 0, ca.sin(b)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(b), 0, ca.cos(b)))
        rz = ca.vertcat(ca.horzcat(ca.cos(c), -ca.sin(c), 0), ca.horzcat(ca.sin(c), ca.cos(c), 0), ca.horzcat(0, 0, 1))
        R = rx @ ry @ rz
        g = ca.vertcat(*[ca.norm_2(ca.DM(an) - u[:3] - R @ ca.DM(bp)) - target[i]
                         for i, (an, bp) in enumerate(zip(geometry.anchors, geometry.platform_points))])
        opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12, "ipopt.max_iter": 200,
                "ipopt.bound_relax_factor": 0.0, "ipopt.constr_viol_tol": 1e-12}
        self.solvers = [ca.nlpsol(f"extreme{j}{side}", "ipopt", {"x": u, "p": target, "f": (1 - 2 * side) * u[j], "g": g}, opts)
                        for j in range(3) for side in (0, 1)]
        self.geometry = geometry

    def poses(self, lengths, tolerance, starts) -> np.ndarray:
        found = []
        for solver in self.solvers:
            for u0 in starts:
                try:
                    u = np.array(solver(x0=u0, p=lengths, lbg=-tolerance, ubg=tolerance)["x"]).ravel()
                except RuntimeError:
                    continue
                found.append(u)
        found = np.array(found).reshape(-1, 6)
        fit = self.geometry.inverse_kinematics(found[:, :3], cdprkit.rotation_xyz(found[:, 3:]))
        return found[np.all(np.abs(fit - lengths) <= tolerance, axis=1)]


def tightness(geometry, extremes, lengths, tolerance, out, picks, rng, draws=400_000):
    """Per picked sample, the enclosure's position widths over the sampled and the optimised extent
    of S (rows; NaN where fewer than two sampled poses fit)."""
    sampled, optimised = [], []
    for k in picks:
        box = np.concatenate([out["position_box"][k], out["angle_box"][k]])
        width = box[:3, 1] - box[:3, 0]
        u = rng.uniform(box[:, 0], box[:, 1], (draws, 6))
        fits = u[np.all(np.abs(geometry.inverse_kinematics(u[:, :3], cdprkit.rotation_xyz(u[:, 3:])) - lengths[k]) <= tolerance, axis=1)]
        spread = lambda p: p[:, :3].max(axis=0) - p[:, :3].min(axis=0)  # noqa: E731
        sampled.append(width / spread(fits) if len(fits) > 1 else np.full(3, np.nan))
        starts = [np.concatenate([out["position"][k], cdprkit.angles_xyz(out["rotation"][k])])]
        starts += list(fits[rng.choice(len(fits), min(2, len(fits)), replace=False)])
        both = np.vstack([fits, extremes.poses(lengths[k], tolerance, starts)])
        # every pose of S lies in the enclosure: a check of the enclosure as well
        assert np.all((box[:3, 0] <= both[:, :3]) & (both[:, :3] <= box[:3, 1])), "a pose of S outside the enclosure"
        optimised.append(width / spread(both))
    return np.array(sampled), np.array(optimised)


def ratios(r) -> str:
    return " / ".join(f"{np.nanmedian(r[:, d]):.2f}, {np.nanmax(r[:, d]):.2f}" for d in range(3)) if np.isfinite(r).any() else "-"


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
    extremes = Extremes(geometry)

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
              "width med/max", "injective", "tightness sampled x/y/z (median, max)",
              "tightness optimised x/y/z (median, max)")
    print(" | ".join(header))
    for name, lengths, tol in logs:
        out = solve(bundle, lengths, tol, args.threads, exact)
        names, counts = np.unique(out["status"], return_counts=True)
        statuses = ", ".join(f"{c} {n}" for n, c in zip(names, counts))
        limited = sum("time limit" in r for r in out["reason"])
        width = np.max(out["position_box"][:, :, 1] - out["position_box"][:, :, 0], axis=1)
        unique = np.flatnonzero(out["status"] == "unique")
        tight = ("-", "-")
        if tol and len(unique):
            picks = rng.choice(unique, size=min(args.tight, len(unique)), replace=False)
            sampled, optimised = tightness(geometry, extremes, lengths, tol, out, picks, rng)
            tight = (ratios(sampled), ratios(optimised))
        row = (name, "-" if tol is None else f"{tol * 1e3:g} mm", statuses, str(limited), f"{out['rate']:.0f}",
               f"{out['rate'] / out['exact_rate']:.2f}", times(out["time_s"]),
               f"{np.nanmedian(width[unique]) * 1e3:.3g} / {np.nanmax(width[unique]) * 1e3:.3g} mm" if len(unique) else "-",
               f"{out['injective'][unique].mean():.3f}" if len(unique) else "-", *tight)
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
