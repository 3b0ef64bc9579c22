"""Table 1 of the paper, reproduced on a bundle: every method on the same poses, in one run.

Poses are drawn in the paper's test region scaled to the robot: the paper tested in 4 x 4 x 3 m /
±10° inside its 6 x 5 x 4 m / ±20° training region, so every robot gets those fractions of its own
workspace (2/3, 4/5, 3/4 of the x, y, z spans and half of each angle range, at the centre); IPAnema 3,
whose workspace is the paper's training region, gets the paper's test region. Their lengths come by
equation (1), and each method solves them to the accuracy (1e-5 m). Time per pose
is the solver's own time (see cdprkit.solvers.methods); the single-call latency from Python is
measured beside it on the first poses. All methods run in the same process one after the other,
so their ratios hold on a noisy machine.
"""

from __future__ import annotations

import os
import platform
import time

import numpy as np

from ..errors import CdprkitError
from ..model.rotations import rotation_xyz
from ..model.sampling import sample_poses
from ..fk.certified import METHODS

PAPER_TABLE = {  # Schmidt, Müller, Pott, Table 1 (i7-2600K, 1000 poses)
    "interval": {"avg_time_s": 0.292, "max_time_s": 0.764, "avg_boxes": 60690, "max_boxes": 173356},
    "nn-interval": {"avg_time_s": 0.00121, "max_time_s": 0.016, "avg_boxes": 77, "max_boxes": 303},
    "lm": {"avg_time_s": 0.000015, "avg_iterations": 4, "max_iterations": 5},
}
SOLVED = {"nn": ("uncertified",), "lm": ("converged",)}
# The paper's test region as fractions of its training region (4 x 4 x 3 m of 6 x 5 x 4 m; ±10° of ±20°).
TEST_FRACTIONS = ([4.0 / 6.0, 4.0 / 5.0, 3.0 / 4.0], 10.0 / 20.0)


def bench_region(workspace):
    """The bench's pose region for a workspace: the paper's proportions of it, at its centre."""
    return workspace.scaled(*TEST_FRACTIONS)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def angle_error_deg(rotation: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Rotation angle of truth^T R, degrees (NaN where R is NaN).

    From the chord ||R - truth||_F = 2 sqrt(2) sin(angle / 2), accurate for tiny angles (arccos
    of the trace is not: it cannot resolve angles below about 1e-8 rad).
    """
    chord = np.linalg.norm(rotation - truth, axis=(1, 2))
    return np.degrees(2.0 * np.arcsin(np.minimum(1.0, chord / (2.0 * np.sqrt(2.0)))))


def _stat(values, reduce) -> float | None:
    return None if values is None else float(reduce(values))


def run_bench(bundle, poses: int = 1000, seed: int = 0, methods=METHODS, latency_poses: int = 50,
              progress=None, noise: float = 0.0, tolerance: float | None = None, rounds: int = 1) -> dict:
    """Solve `poses` test-region poses with each method; the JSON document `cdprkit bench` writes.

    noise: standard deviation (metres) of Gaussian noise added to the lengths (seeded by `seed`);
    tolerance: the length tolerance every method is given (None: the geometry's). Errors are then
    against the true poses, which the noisy lengths only determine to about the noise.
    rounds: the methods solve the poses this many times in turn, and each keeps its fastest round
    (by average time per pose): a slow phase of the machine in one method's turn then does not
    decide the ratios. The results are the same in every round; only the times differ."""
    geometry = bundle.geometry
    region = bench_region(geometry.workspace)
    positions, angles = sample_poses(region, poses, seed)
    rotations = rotation_xyz(angles)
    lengths = geometry.inverse_kinematics(positions, rotations)
    if noise > 0:
        lengths = lengths + np.random.default_rng(seed).normal(0.0, noise, lengths.shape)
    options = {} if tolerance is None else {"tolerance": tolerance}
    report = {"machine": machine(), "poses": poses, "seed": seed, "bundle": bundle.name, "noise_m": noise,
              "tolerance_m": tolerance,
              "region": {**region.to_dict(), "rule": "paper's test/training proportions of the workspace: "
                         "x, y, z spans x 2/3, 4/5, 3/4, angle ranges x 1/2, same centre"},
              "methods": {}}
    def extra(method):
        return options if method in ("certified", "nn-interval", "interval") else {}

    fastest, round_times = {}, {method: [] for method in methods}
    for round_ in range(rounds):
        for method in methods:
            if progress:
                progress(method if rounds == 1 else f"{method} (round {round_ + 1} of {rounds})")
            if round_ == 0:  # warm-up: compile, load, cache
                bundle.solve_many(lengths[:2], method=method, threads=1, **extra(method))
            result = bundle.solve_many(lengths, method=method, threads=1, **extra(method))
            round_times[method].append(float(result.time_s.mean()))
            if method not in fastest or result.time_s.mean() < fastest[method].time_s.mean():
                fastest[method] = result
    report["rounds"] = rounds
    for method in methods:
        result = fastest[method]
        ok = np.isin(result.status, SOLVED.get(method, ("unique", "multiple")))
        position_error = np.linalg.norm(result.position - positions, axis=1)
        angle_error = angle_error_deg(result.rotation, rotations)
        latency = []
        for k in range(min(latency_poses, poses)):
            start = time.perf_counter()
            bundle.solve(lengths[k], method=method, **extra(method))
            latency.append(time.perf_counter() - start)
        entry = {
            "avg_time_s": float(result.time_s.mean()),
            "round_avg_time_s": round_times[method],
            "max_time_s": float(result.time_s.max()),
            "avg_boxes": _stat(result.boxes, np.mean),
            "max_boxes": _stat(result.boxes, np.max),
            "avg_iterations": _stat(result.iterations, np.mean),
            "max_iterations": _stat(result.iterations, np.max),
            "solved": int(ok.sum()),
            "unique": int(np.sum(result.status == "unique")) if method not in SOLVED else None,
            "max_position_error_m": float(np.nanmax(position_error)) if ok.any() else None,
            "max_angle_error_deg": float(np.nanmax(angle_error)) if ok.any() else None,
            "avg_latency_s": float(np.mean(latency)) if latency else None,
            "avg_network_time_s": result.network_time_s if method != "interval" else None,
            "statuses": result.counts(),
        }
        report["methods"][method] = entry
    if "certified" in methods:  # batch throughput on every core
        start = time.perf_counter()
        bundle.solve_many(lengths, method="certified", threads=os.cpu_count() or 1, **options)
        report["certified_throughput_poses_per_s"] = poses / (time.perf_counter() - start)
    return report


def _fmt(value, unit: str = "") -> str:
    if value is None:
        return "-"
    if unit == "s":
        for scale, name in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs")):
            if abs(value) >= scale:
                return f"{value / scale:.3g} {name}"
        return f"{value * 1e9:.3g} ns"
    if isinstance(value, float) and not float(value).is_integer():
        return f"{value:.3g}"
    return f"{int(value)}"


def format_table(report: dict) -> str:
    """The bench as a table a person reads, with the paper's figures beside ours."""
    rows = [("avg time / pose", "avg_time_s", "s"), ("  of which network", "avg_network_time_s", "s"),
            ("max time / pose", "max_time_s", "s"),
            ("avg boxes", "avg_boxes", ""), ("max boxes", "max_boxes", ""),
            ("avg iterations", "avg_iterations", ""), ("max iterations", "max_iterations", ""),
            ("solved", "solved", ""), ("proven unique", "unique", ""),
            ("max position error", "max_position_error_m", "m"), ("max angle error", "max_angle_error_deg", "deg"),
            ("Python call latency", "avg_latency_s", "s")]
    methods = list(report["methods"])
    header = ["figure"] + methods
    lines = [header]
    for label, key, unit in rows:
        line = [label]
        for m in methods:
            value = report["methods"][m].get(key)
            text = _fmt(value, "s" if unit == "s" else "")
            if unit in ("m", "deg") and value is not None:
                text = f"{value:.2g} {unit}"
            paper = PAPER_TABLE.get(m, {}).get(key)
            if paper is not None:
                text += f" (paper {_fmt(paper, 's' if unit == 's' else '')})"
            line.append(text)
        lines.append(line)
    widths = [max(len(r[i]) for r in lines) for i in range(len(header))]
    out = ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in lines]
    out.insert(1, "  ".join("-" * w for w in widths))
    m = report["methods"]
    ratios = []
    if "interval" in m and "nn-interval" in m:
        ratios.append(f"interval / nn-interval time: {m['interval']['avg_time_s'] / m['nn-interval']['avg_time_s']:.0f}x (paper 241x)")
    if "certified" in m and "lm" in m:
        ratios.append(f"certified / lm time: {m['certified']['avg_time_s'] / m['lm']['avg_time_s']:.1f}x")
    if "certified_throughput_poses_per_s" in report:
        ratios.append(f"certified solve_many throughput: {report['certified_throughput_poses_per_s']:.0f} poses/s")
    noisy = ""
    if report.get("noise_m"):
        noisy = f", noise {report['noise_m'] * 1e3:g} mm"
    if report.get("tolerance_m") is not None:
        noisy += f", tolerance {report['tolerance_m'] * 1e3:g} mm"
    statuses = [f"statuses {m}: " + ", ".join(f"{c} {n}" for n, c in entry["statuses"].items())
                for m, entry in report["methods"].items()]
    header_lines = [f"{report['poses']} poses, seed {report['seed']}, bundle {report['bundle']}{noisy}", f"machine: {report['machine']}"]
    if "region" in report:
        header_lines.append("region: " + describe_region(report["region"]))
    if report.get("rounds", 1) > 1:
        header_lines.append(f"times: each method's fastest of {report['rounds']} rounds, the methods in turn")
    ratios += statuses
    return "\n".join(header_lines + [""] + out + [""] + ratios)


def describe_region(region: dict) -> str:
    """'4 x 4 x 3 m at [x, y, z], angles [-10, 10] x ... deg' from a region's to_dict()."""
    lo, hi = np.array(region["position_min"]), np.array(region["position_max"])
    size = " x ".join(f"{v:.4g}" for v in hi - lo)
    centre = ", ".join(f"{v:.4g}" for v in 0.5 * (lo + hi))
    angles = " x ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(region["rotation_min_deg"], region["rotation_max_deg"]))
    return f"{size} m at [{centre}] m, XYZ angles {angles} deg"


def plot(report: dict, path) -> None:
    """Bar chart of average and maximum time per pose (log scale), PNG, to a path or binary file."""
    try:  # optional: comes with the train extra, and only --plot needs it
        import matplotlib
    except ImportError:
        raise CdprkitError("--plot needs matplotlib: pip install 'cdprkit[train]' (or matplotlib)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(report["methods"])
    avg = [report["methods"][m]["avg_time_s"] for m in methods]
    worst = [report["methods"][m]["max_time_s"] for m in methods]
    x = np.arange(len(methods))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.bar(x - 0.2, avg, 0.4, label="average")
    ax.bar(x + 0.2, worst, 0.4, label="maximum")
    ax.set_yscale("log")
    ax.set_xticks(x, methods)
    ax.set_ylabel("time per pose [s]")
    ax.set_title(f"cdprkit bench: {report['bundle']}, {report['poses']} poses")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
