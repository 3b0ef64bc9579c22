"""Benchmark (not a test): the robot zoo. Every design in geometries/, trained, then certified and LM on
poses from the central 90 % of its own workspace, in one run.

    python tests/benchmarks/bench_designs.py [--bundles bundles/zoo] [--pipeline pipelines/zoo.yaml] [--poses 200] [--repeat 3]
    python tests/benchmarks/bench_designs.py --bundles bundles/zoo-default --no-retrain   # bundles as they are

The table it prints is the "Robot zoo" of docs/pipeline.md.

Bundles are built or refreshed first with `cdprkit.train.retrain` (the same as
`cdprkit retrain BUNDLES --pipeline PIPELINE`): only changed designs retrain. Per design it prints
cables, training time, test-set error, the bound over the test poses (median and max of the box half-width,
per cell where the bundle has cells), certified and LM times, how many poses certified proves `unique`
with the true pose in the enclosure, LM's wrong poses (converged more than 0.1 mm from the truth, or not
converged) and the conditioning (smallest singular value of the scaled IK Jacobian, over the poses).
Poses with conditioning below 0.05 are timed separately. Each pose's time is its fastest of --repeat runs. Goals, as ratios in this run: certified avg
<= 10 x LM avg and certified max <= 10 ms on the well-conditioned poses, and every pose `unique`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import cdprkit
from cdprkit.apps.bench import angle_error_deg, machine
from cdprkit.model.conditioning import ILL_CONDITIONED, smallest_singular_value
from cdprkit.model.rotations import rotation_xyz
from cdprkit.model.sampling import sample_poses
from cdprkit.train import retrain
from cdprkit.train.run import find_bundles

ROOT = Path(__file__).resolve().parents[2]
WRONG_M = 1e-4


def bench_design(bundle, poses: int, seed: int, repeat: int = 1, options: dict | None = None) -> dict:
    """One design's row; options: solver options for the certified solves (e.g. widen=False)."""
    options = options or {}
    geometry = bundle.geometry
    region = geometry.workspace.scaled(0.9, 0.9)  # the central 90 % of each range
    positions, angles = sample_poses(region, poses, seed)
    rotations = rotation_xyz(angles)
    lengths = geometry.inverse_kinematics(positions, rotations)
    sigma = smallest_singular_value(geometry, positions, angles)
    well = sigma >= ILL_CONDITIONED
    bundle.solve_many(lengths[:2], method="certified", threads=1, **options)   # warm-up (model cache)
    bundle.solve_many(lengths[:2], method="lm", threads=1)          # warm-up (compiles the LM C code)
    # Each pose's time is its fastest of `repeat` runs (certified and LM alternating): on a shared
    # machine a pose preempted by the scheduler in one run is rarely preempted in all of them.
    cert_times, lm_times, certified_wall = [], [], 0.0
    for _ in range(repeat):
        start = time.perf_counter()
        certified = bundle.solve_many(lengths, method="certified", threads=1, **options)
        certified_wall += (time.perf_counter() - start) / repeat
        lm = bundle.solve_many(lengths, method="lm", threads=1)
        cert_times.append(certified.time_s)
        lm_times.append(lm.time_s)
    certified.time_s[:], lm.time_s[:] = np.min(cert_times, axis=0), np.min(lm_times, axis=0)
    box = certified.position_box
    inside = np.all((box[:, :, 0] <= positions + 1e-9) & (positions - 1e-9 <= box[:, :, 1]), axis=1)
    unique = (certified.status == "unique") & inside
    lm_error = np.linalg.norm(lm.position - positions, axis=1)
    lm_wrong = ~((lm.status == "converged") & (lm_error <= WRONG_M))
    guess = bundle.predict(lengths)
    half = bundle.bound_for(guess.points).reshape(poses, -1).max(axis=1)
    manifest = bundle.manifest
    out = {
        "design": bundle.name + "".join(f" ({k}={v})" for k, v in options.items()), "cables": geometry.num_cables, "poses": poses, "repeat": repeat,
        "pipeline": manifest["pipeline"]["name"], "refine": (manifest.get("refine") or {}).get("reason"),
        "certified_boxes_median": float(np.median(certified.boxes)), "certified_boxes_max": int(certified.boxes.max()),
        "training_s": manifest["training"]["seconds"],
        "network": manifest["network"]["description"],
        "test_max_m": manifest["errors"]["max"], "test_mean_m": manifest["errors"]["mean"],
        "bound_median_m": float(np.median(half)), "bound_max_m": float(half.max()),
        "uniform_bound_m": float(bundle.bound.max()),
        "certified_avg_s": float(certified.time_s.mean()), "certified_max_s": float(certified.time_s.max()),
        "certified_wall_s": certified_wall,
        "lm_avg_s": float(lm.time_s.mean()),
        "unique": int(unique.sum()), "statuses": certified.counts(),
        "lm_wrong": int(lm_wrong.sum()),
        "lm_wrong_ill": int((lm_wrong & ~well).sum()),
        "sigma_min": float(sigma.min()), "sigma_p1": float(np.percentile(sigma, 1)), "sigma_median": float(np.median(sigma)),
        "ill_poses": int((~well).sum()),
        "well": {
            "certified_avg_s": float(certified.time_s[well].mean()) if well.any() else None,
            "certified_max_s": float(certified.time_s[well].max()) if well.any() else None,
            "lm_avg_s": float(lm.time_s[well].mean()) if well.any() else None,
        },
        "ill": {
            "certified_avg_s": float(certified.time_s[~well].mean()) if (~well).any() else None,
            "certified_max_s": float(certified.time_s[~well].max()) if (~well).any() else None,
            "unique": int(unique[~well].sum()),
        },
        "max_angle_error_deg": float(np.nanmax(angle_error_deg(certified.rotation, rotations))),
    }
    w = out["well"]
    out["goals"] = {
        "certified_over_lm": w["certified_avg_s"] / w["lm_avg_s"] if w["lm_avg_s"] else None,
        "certified_max_ms": w["certified_max_s"] * 1e3 if w["certified_max_s"] is not None else None,
        "all_unique": out["unique"] == poses,
    }
    return out


def _t(seconds) -> str:
    if seconds is None:
        return "-"
    return f"{seconds * 1e6:.0f} µs" if seconds < 1e-3 else f"{seconds * 1e3:.1f} ms" if seconds < 1 else f"{seconds:.2f} s"


def markdown(rows: list[dict]) -> str:
    head = ("| design | cables | training | test max / mean | bound median / max | certified avg / max | LM avg "
            "| unique | LM wrong | σ_min min / p1 / median | ill poses: certified avg / max | goals: cert/LM, max ≤ 10 ms |")
    lines = [head, "|" + "|".join([" --- "] * (head.count("|") - 1)) + "|"]
    for r in rows:
        g = r["goals"]
        lines.append(
            f"| {r['design']} | {r['cables']} | {r['training_s']:.0f} s | {r['test_max_m'] * 1e3:.3g} / {r['test_mean_m'] * 1e3:.3g} mm "
            f"| ±{r['bound_median_m'] * 1e3:.3g} / ±{r['bound_max_m'] * 1e3:.3g} mm "
            f"| {_t(r['well']['certified_avg_s'])} / {_t(r['well']['certified_max_s'])} | {_t(r['well']['lm_avg_s'])} "
            f"| {r['unique']}/{r['poses']} | {r['lm_wrong']} | {r['sigma_min']:.3g} / {r['sigma_p1']:.3g} / {r['sigma_median']:.3g} "
            f"| {r['ill_poses']}: {_t(r['ill']['certified_avg_s'])} / {_t(r['ill']['certified_max_s'])} "
            f"| {g['certified_over_lm']:.1f}x {'ok' if g['certified_over_lm'] <= 10 else 'MISSED'}, "
            f"{g['certified_max_ms']:.2f} ms {'ok' if g['certified_max_ms'] <= 10 else 'MISSED'} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bundles", default=str(ROOT / "bundles" / "zoo"))
    parser.add_argument("--geometries", default=str(ROOT / "geometries"))
    parser.add_argument("--pipeline", default=str(ROOT / "pipelines" / "zoo.yaml"))
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3, help="runs per pose; each pose's time is its fastest run")
    parser.add_argument("--no-retrain", action="store_true",
                        help="bench the bundles under --bundles as they are (each trained with its own pipeline)")
    parser.add_argument("--only", nargs="*", help="bench only these designs (bundle names); all are still brought up to date")
    parser.add_argument("--threads", type=int, default=1, help="torch threads for training")
    parser.add_argument("--json", help="write the rows as JSON here")
    parser.add_argument("--compare-widen", action="store_true",
                        help="bench each design also with widen=False (no wide-domain proof), right after it")
    args = parser.parse_args()

    if args.no_retrain:
        folders = find_bundles(Path(args.bundles))
    else:
        outcome = retrain(args.bundles, args.geometries, args.pipeline, progress=False, threads=args.threads,
                          echo=lambda m: print(m, flush=True))
        for problem in outcome.problems:
            print(f"problem: {problem}")
        folders = [r.output for r in outcome.results]
    rows = []
    for folder in sorted(folders, key=lambda f: cdprkit.load_bundle(f).name):
        bundle = cdprkit.load_bundle(folder)
        if args.only and bundle.name not in args.only:
            continue
        print(f"benching {bundle.name} ...", flush=True)
        rows.append(bench_design(bundle, args.poses, args.seed, args.repeat))
        if args.compare_widen:
            rows.append(bench_design(bundle, args.poses, args.seed, args.repeat, {"widen": False}))
    print(f"\n{args.poses} poses a design from the central 90 % of its workspace, seed {args.seed}, each pose's time "
          f"the fastest of {args.repeat} runs; machine: {machine()}")
    pipelines = sorted({r["pipeline"] for r in rows})
    print(f"pipeline: {', '.join(pipelines) if args.no_retrain else args.pipeline}\n")
    print(markdown(rows))
    missed = [r["design"] for r in rows if not (r["goals"]["all_unique"] and r["goals"]["certified_over_lm"] <= 10
                                                 and r["goals"]["certified_max_ms"] <= 10)]
    print(f"\ngoals met on {len(rows) - len(missed)} of {len(rows)} designs" + (f"; missed: {', '.join(missed)}" if missed else ""))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
