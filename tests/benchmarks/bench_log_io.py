"""Benchmark (not a test): log I/O alone, no solver: reading joint states, writing poses + status.

    python tests/benchmarks/bench_log_io.py [--samples 20000] [--chunk 2000] [--geometry geometries/ipanema3.yaml]
        [--repeat 3]

Reading: `CableLengthLog` over a simulated log (ros2 and json), consumed the way `solve_log`
consumes it (a list per chunk). Writing: `PoseLogWriter.write_samples` once per chunk with the
FkStatus columns `cdprkit solve` writes (ros2 and foxglove). Prints the best of `--repeat` runs in us per sample.
The issue's budget: read <= 5 us and write <= 10 us a sample (ros2).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def fake_results(n: int, rng, num_cables: int):
    """Columns shaped like a certified solve's: 2 % invalid samples, 1 % without a pose."""
    from cdprkit.model.rotations import quaternion_from_rotation, rotation_xyz

    invalid = rng.random(n) < 0.02
    no_pose = ~invalid & (rng.random(n) < 0.01)
    positions = rng.uniform(-1, 1, (n, 3))
    rotations = rotation_xyz(rng.uniform(-0.3, 0.3, (n, 3)))
    positions[invalid | no_pose] = np.nan
    quaternions = quaternion_from_rotation(rotations)

    def solved(values, fill=np.nan):
        return np.where(invalid.reshape((n,) + (1,) * (np.ndim(values) - 1)), fill, values)

    status = np.where(invalid, "invalid_input", np.where(no_pose, "none", "unique")).astype(object)
    message = np.where(invalid, "invalid cable length(s): cable_3 = nan", np.where(no_pose, "no pose (none)", "")).astype(object)
    has_pose = np.isfinite(positions[:, 0])
    columns = {
        "status": status,
        "message": message,
        "method": "certified",
        "boxes": solved(rng.integers(1, 5, n), -1),
        "solve_time_us": solved(rng.uniform(50, 400, n)),
        "max_cable_residual": solved(rng.uniform(0, 1e-9, n)),
        "enclosure_width": solved(rng.uniform(0, 1e-9, n)),
        "position_min": solved(positions - 1e-9),
        "position_max": solved(positions + 1e-9),
        "tolerance": solved(np.full(n, 1e-9)),
        "cable_residuals": solved(rng.uniform(0, 1e-9, (n, num_cables))),
        "worst_cable": np.where(has_pose, "cable_3", "").astype(object),
        "certified": status == "unique",
        "has_pose": has_pose,
        "start": np.where(invalid, "", np.where(rng.random(n) < 0.5, "neighbours", "network")).astype(object),
    }
    return positions, quaternions, rotations, columns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=20_000)
    parser.add_argument("--chunk", type=int, default=2000)
    parser.add_argument("--geometry", default=str(ROOT / "geometries" / "ipanema3.yaml"))
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from cdprkit import Geometry
    from cdprkit.io import CableLengthLog, PoseLogWriter
    from cdprkit.apps import simulate_log

    geometry = Geometry.from_yaml(args.geometry)
    n, chunk = args.samples, args.chunk
    folder = Path(tempfile.mkdtemp(prefix="bench-io-"))
    rng = np.random.default_rng(0)
    log_times = 1_704_067_200 * 10**9 + np.arange(n, dtype=np.int64) * 1_000_000
    stamps = np.stack(np.divmod(log_times, 10**9), axis=1)
    positions, quaternions, rotations, columns = fake_results(n, rng, geometry.num_cables)

    def best(run) -> float:
        times = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            run()
            times.append(time.perf_counter() - t)
        return min(times) / n * 1e6

    for fmt in ("ros2", "json"):
        log = folder / f"sim-{fmt}.mcap"
        simulate_log(geometry, log, n, format=fmt, force=True)

        def read():
            pending = []
            for sample in CableLengthLog(log, geometry):
                pending.append(sample)
                if len(pending) >= chunk:
                    pending = []

        print(f"read  {fmt:8s} {best(read):6.2f} us/sample")

    for fmt in ("ros2", "foxglove"):
        out = folder / f"out-{fmt}.mcap"

        def write():
            with PoseLogWriter(out, geometry, format=fmt, force=True) as w:
                for a in range(0, n, chunk):
                    b = min(a + chunk, n)
                    cols = {k: v[a:b] for k, v in columns.items()}
                    w.write_samples(log_times[a:b], stamps[a:b], positions[a:b], quaternions[a:b], rotations[a:b], cols)

        print(f"write {fmt:8s} {best(write):6.2f} us/sample (write_samples), {out.stat().st_size / n:.0f} bytes/sample")
    for path in folder.iterdir():
        path.unlink()
    folder.rmdir()


if __name__ == "__main__":
    main()
