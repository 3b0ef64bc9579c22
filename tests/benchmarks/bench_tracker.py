"""Streaming tracker (issue 13, point 2): per-call latency of `tracker.solve(lengths, t)` at 1 kHz,
for exact lengths and for the noisy logs of issue 11, next to `bundle.solve`, in one run.

    python tests/benchmarks/bench_tracker.py [BUNDLE] [--seconds 10] [--logs exact,gauss0.1,gauss1,offset]
        [--noise SIGMA --tolerance T] [--repeat K] [--compare] [--alone]

A simulated trajectory (cdprkit.apps.simulate.Trajectory, seed 0) sampled at 1 kHz; the speed
limits are 1.2 x the trajectory's largest speeds between samples (--limits measured, default) or
1.2 x the bounds of its sinusoids (--limits analytic, about twice as loose). The logs (issue 11's
kinds): exact lengths; Gaussian noise sigma = 0.1 mm and 1 mm at tolerance 4 sigma; a constant
per-cable offset (uniform +-1 mm) plus sigma = 0.2 mm at tolerance 2 mm; an outlier log (sigma =
0.2 mm, tolerance 1 mm, one cable 20 mm off on every hundredth sample). --noise / --tolerance
replace them by one log. Each sample is solved by the tracker and, in the same loop, by
`bundle.solve` (the certified method from the network's guess; with a tolerance both take the
compiled enclose path), so the columns of one log come from one run. Latency = perf_counter around
the Python call; CPU = thread_time around it (the time this thread ran: no preemption, but the
cache effects of sharing the core stay); compiled = the result's time_s; with --repeat K, "best of
K" = the smallest compiled time of K trackers fed the same samples (the same work: their statuses
and boxes are checked equal) and of K bundle.solve calls, an estimate of a quiet core's per-sample
cost on a shared machine. --alone first runs one tracker over each log in a loop of its own, as a
controller would (the "tracker alone" rows; in the main loop each call follows the other trackers'
and bundle.solve's, which leave the caches cold). --compare adds, in the same loop, trackers with predict=False (the box
centred on the last pose, as before the predicted box): the "before" rows. Goals (issue 13): p99 <=
50 us, max <= 250 us. The load average is printed before and after: on a shared machine the
latency tails are other processes' time slices.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import cdprkit
from cdprkit.apps.bench import machine
from cdprkit.apps.simulate import Trajectory

DEFAULT_BUNDLE = "/work/bundles-shared/ipanema3-default"
LOGS = ("exact", "gauss0.1", "gauss1", "offset", "outlier")


def speed_limits(trajectory: Trajectory) -> tuple[float, float]:
    ws = trajectory.workspace
    half = 0.5 * trajectory.margin * np.concatenate([ws.position_max - ws.position_min, ws.rotation_max - ws.rotation_min])
    rate = half * np.sum(trajectory.amplitudes * 2 * np.pi * trajectory.frequencies, axis=1)
    return float(np.linalg.norm(rate[:3])), float(np.sum(rate[3:]))


def make_logs(names, exact: np.ndarray, rng) -> list[tuple[str, np.ndarray, float | None]]:
    """(label, lengths, tolerance) per log; tolerance None: the geometry's."""
    logs = []
    for name in names:
        if name == "exact":
            logs.append(("exact", exact, None))
        elif name.startswith("gauss"):
            sigma = float(name[5:]) * 1e-3
            logs.append((f"σ = {sigma * 1e3:g} mm, tol {4 * sigma * 1e3:g} mm", exact + rng.normal(0, sigma, exact.shape),
                         4 * sigma))
        elif name == "offset":
            offsets = rng.uniform(-1e-3, 1e-3, exact.shape[1])
            logs.append(("offset ±1 mm + σ 0.2 mm, tol 2 mm", exact + offsets + rng.normal(0, 2e-4, exact.shape), 2e-3))
        elif name == "outlier":
            lengths = exact + rng.normal(0, 2e-4, exact.shape)
            bad = np.arange(50, len(lengths), 100)
            lengths[bad, rng.integers(0, exact.shape[1], len(bad))] += 0.02
            logs.append(("outlier 20 mm every 100th, σ 0.2 mm, tol 1 mm", lengths, 1e-3))
        else:
            raise SystemExit(f"unknown log {name!r} (known: {', '.join(LOGS)}, gaussSIGMA_MM)")
    return logs


def run_alone(bundle, t, lengths, tolerance, limits):
    """One tracker over the log in a loop of its own, as a controller runs it: latency and CPU per call
    (the main loop also calls bundle.solve and the other trackers between two calls of one tracker,
    so each call starts with caches the others filled)."""
    options = {} if tolerance is None else {"tolerance": tolerance}
    tracker = bundle.tracker(max_speed=limits[0], max_angular_speed=limits[1], **options)
    latency, cpu, compiled = np.empty(len(t)), np.empty(len(t)), np.empty(len(t))
    for k in range(len(t)):
        row = lengths[k]
        c, start = time.thread_time(), time.perf_counter()
        r = tracker.solve(row, t[k])
        latency[k] = time.perf_counter() - start
        cpu[k] = time.thread_time() - c
        compiled[k] = r.time_s
    return {"tracker alone: latency": latency, "tracker alone: CPU": cpu, "tracker alone: compiled": compiled}


def run_log(bundle, t, lengths, positions, tolerance, limits, repeat=1, compare=False):
    options = {} if tolerance is None else {"tolerance": tolerance}
    # `repeat` trackers fed the same samples do the same work; the fastest of them (and of as many
    # bundle.solve calls) is what a sample costs without the other jobs' interruptions.
    trackers = [bundle.tracker(max_speed=limits[0], max_angular_speed=limits[1], **options) for _ in range(repeat)]
    before = [bundle.tracker(max_speed=limits[0], max_angular_speed=limits[1], predict=False, **options)
              for _ in range(repeat if compare else 0)]
    bundle.solve(lengths[0], **options)  # warm
    n = len(t)
    keys = ("tracker latency", "tracker CPU", "tracker compiled", "solve latency", "solve CPU", "solve compiled")
    if compare:
        keys += ("before: tracker latency", "before: tracker CPU", "before: tracker compiled")
    if repeat > 1:
        keys += (f"tracker best of {repeat}", f"solve best of {repeat}")
        keys += (f"before: tracker best of {repeat}",) if compare else ()
    figures = {key: np.empty(n) for key in keys}
    statuses: dict[str, dict[str, int]] = {"tracker": {}, "solve": {}}
    enclosed = with_box = 0
    boxes = {"tracker": 0, "solve": 0}  # samples that took more than one box
    for k in range(n):
        row = lengths[k]
        cpu, start = time.thread_time(), time.perf_counter()
        r = trackers[0].solve(row, t[k])
        figures["tracker latency"][k] = time.perf_counter() - start
        figures["tracker CPU"][k] = time.thread_time() - cpu
        figures["tracker compiled"][k] = r.time_s
        cpu, start = time.thread_time(), time.perf_counter()
        s = bundle.solve(row, **options)
        figures["solve latency"][k] = time.perf_counter() - start
        figures["solve CPU"][k] = time.thread_time() - cpu
        figures["solve compiled"][k] = s.time_s
        if compare:
            cpu, start = time.thread_time(), time.perf_counter()
            b = before[0].solve(row, t[k])
            figures["before: tracker latency"][k] = time.perf_counter() - start
            figures["before: tracker CPU"][k] = time.thread_time() - cpu
            figures["before: tracker compiled"][k] = b.time_s
            assert b.status == r.status
            if repeat > 1:
                again = [tr.solve(row, t[k]) for tr in before[1:]]
                assert all(a.status == b.status and a.boxes == b.boxes for a in again)
                figures[f"before: tracker best of {repeat}"][k] = min([b.time_s] + [a.time_s for a in again])
        if repeat > 1:
            again = [tr.solve(row, t[k]) for tr in trackers[1:]]
            assert all(a.status == r.status and a.boxes == r.boxes for a in again)  # the same work
            figures[f"tracker best of {repeat}"][k] = min([r.time_s] + [a.time_s for a in again])
            figures[f"solve best of {repeat}"][k] = min([s.time_s] + [bundle.solve(row, **options).time_s
                                                                     for _ in range(repeat - 1)])
        for name, res in (("tracker", r), ("solve", s)):
            statuses[name][res.status] = statuses[name].get(res.status, 0) + 1
            boxes[name] += (res.boxes or 0) > 1
        if r.position_box is not None and np.all(np.isfinite(r.position_box)):
            with_box += 1
            enclosed += bool(np.all((r.position_box[:, 0] <= positions[k]) & (positions[k] <= r.position_box[:, 1])))
    return figures, statuses, trackers[0], enclosed, with_box, boxes, before[0] if compare else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", nargs="?", default=DEFAULT_BUNDLE)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--logs", default=",".join(LOGS), help=f"comma-separated, from {', '.join(LOGS)}")
    parser.add_argument("--noise", type=float, default=None, help="one Gaussian log of this sigma (m) instead")
    parser.add_argument("--tolerance", type=float, default=None, help="with --noise; default 4 sigma")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--limits", choices=("measured", "analytic"), default="measured")
    parser.add_argument("--repeat", type=int, default=1,
                        help="K > 1: also the fastest compiled time of K identical trackers / solves per sample")
    parser.add_argument("--compare", action="store_true",
                        help="also trackers with predict=False (the box around the last pose), in the same loop")
    parser.add_argument("--alone", action="store_true",
                        help="first one tracker in a loop of its own (the 'tracker alone' rows), then the rest")
    args = parser.parse_args()
    bundle = cdprkit.load_bundle(args.bundle)
    geometry = bundle.geometry
    trajectory = Trajectory.random(geometry.workspace, seed=args.seed)
    t = np.arange(int(args.seconds * args.rate)) / args.rate
    positions, angles = trajectory.at(t)
    exact = geometry.inverse_kinematics(positions, cdprkit.rotation_xyz(angles))
    rng = np.random.default_rng(args.seed)
    if args.noise is not None:
        tol = args.tolerance if args.tolerance is not None else (4 * args.noise if args.noise else None)
        logs = [(f"σ = {args.noise * 1e3:g} mm, tol {tol if tol is None else f'{tol * 1e3:g} mm'}",
                 exact + rng.normal(0, args.noise, exact.shape) if args.noise else exact, tol)]
    else:
        logs = make_logs([s.strip() for s in args.logs.split(",") if s.strip()], exact, rng)
    if args.limits == "analytic":
        v, w = speed_limits(trajectory)
    else:
        rotations = cdprkit.rotation_xyz(angles)
        step = np.diff(t)
        v = float(np.max(np.linalg.norm(np.diff(positions, axis=0), axis=1) / step))
        relative = np.einsum("nji,njk->nik", rotations[:-1], rotations[1:])  # R_k^T R_k+1
        turn = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1))
        w = float(np.max(turn / step))
    limits = (1.2 * v, 1.2 * w)
    print(f"{machine()}\nload average {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) at the start")
    print(f"bundle {bundle.path}; {len(t)} samples a log at {args.rate:g} Hz; limits {limits[0]:.3f} m/s, "
          f"{limits[1]:.3f} rad/s ({args.limits})")
    for label, lengths, tolerance in logs:
        alone = run_alone(bundle, t, lengths, tolerance, limits) if args.alone else {}
        figures, statuses, tracker, enclosed, with_box, boxes, before = run_log(
            bundle, t, lengths, positions, tolerance, limits, args.repeat, args.compare)
        figures = {**alone, **figures}
        print(f"\n{label}")
        print(f"  tracker: {statuses['tracker']}, {tracker.tracked} tracked ({tracker.at_once} by the one-box test), "
              f"{tracker.fallbacks} fell back to the network; true position enclosed in {enclosed}/{with_box} "
              f"enclosures; {boxes['tracker']} took > 1 box")
        if before is not None:
            print(f"  before (predict=False): {before.tracked} tracked ({before.at_once} by the one-box test), "
                  f"{before.fallbacks} fell back")
        print(f"  bundle.solve: {statuses['solve']}; {boxes['solve']} took > 1 box")
        print(f"  {'':28}{'p50':>10}{'p99':>10}{'max':>10}{'mean':>10}")
        for name, values in figures.items():
            print(f"  {name:28}" + "".join(f"{1e6 * x:8.1f}µs" for x in
                                           (np.median(values), np.quantile(values, 0.99), values.max(), values.mean())))
    print(f"\nload average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end")


if __name__ == "__main__":
    main()
