"""Solve a whole joint-state log: read, solve in chunks, write poses and one status per sample.

`solve_log(bundle, input, output, ...)` streams the input (`CableLengthLog`), solves it `chunk`
samples at a time with `solve_many`, and writes through `PoseLogWriter` (atomic: the output name
appears only when everything readable has been written). Memory stays flat: one chunk of samples
and results at a time.

Tracking (methods `certified` and `nn-interval`): within a chunk the even samples are solved
first, starting from the network's guess; each odd sample then starts from the midpoint of its
two neighbours' certified poses (status `unique`), or from the one neighbour that has one, or from
the network when neither has. Along a smooth trajectory the midpoint is far closer to the true
pose than the network's guess (the error of linear interpolation, acceleration x dt^2 / 8), and it
costs no network evaluation. The guarantee is unchanged: the certificate is about the calibrated
box around whatever start, and a box that holds no pose is widened step by step up to the whole
workspace (`solve_many`), so a poor start costs time, never a silent failure. See
docs/user-guide.md for the measured effect.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, NamedTuple

import numpy as np

from ..errors import LogError
from ..fk.certified import CERTIFYING, METHODS, estimate_tolerance
from ..fk.results import Results
from ..model.reference_points import pose_to_points
from ..model.rotations import angles_xyz, quaternion_from_rotation
from ..io.reader import CableLengthLog
from ..io.writer import FORMATS, PoseLogWriter

TRACKING_METHODS = ("certified", "nn-interval")
DEFAULT_CHUNK = 2000


@dataclass
class SolveLogSummary:
    """What `solve_log` did. `input_error` is set when the input broke (truncated or corrupt):
    every message read before the break was solved and written, and the output was committed."""

    input: str
    output: str
    method: str
    format: str
    topic: str
    samples: int = 0
    poses: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    read_seconds: float = 0.0
    solve_seconds: float = 0.0
    write_seconds: float = 0.0
    pose_seconds: float = 0.0  # sum of the per-pose solve times (solve_many's time_s), all threads
    tracked: int = 0
    input_error: str | None = None
    tolerance: float | None = None  # the length tolerance used (metres; chosen by the log for "auto")
    auto_tolerance: bool = False
    over_tolerance: int = 0  # solved samples whose least-squares pose misses some length by more

    @property
    def rate(self) -> float:
        return self.samples / self.seconds if self.seconds > 0 else float("inf")

    def describe(self) -> str:
        statuses = ", ".join(f"{n} {c}" for n, c in sorted(self.counts.items(), key=lambda kv: (-kv[1], kv[0]))) or "none"
        lines = [
            f"solved {self.samples} samples from {self.input} ({self.topic}) with {self.method}: {statuses}",
            f"{self.poses} poses written ({self.format}) to {self.output}",
            f"{self.seconds:.2f} s, {self.rate:,.0f} samples/s (read {self.read_seconds:.2f} s and write "
            f"{self.write_seconds:.2f} s while the solver thread took {self.solve_seconds:.2f} s; {self.tracked} "
            f"samples started from their neighbours' certified poses)",
        ]
        if self.tolerance is not None:
            chosen = " (auto: 4 x the noise level of the least-squares residuals)" if self.auto_tolerance else ""
            lines.append(f"tolerance {self.tolerance * 1e3:.3f} mm{chosen}; {self.over_tolerance} samples needed more "
                         f"than the tolerance (least-squares residual above it)")
        return "\n".join(lines)


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def solve_log(
    bundle,
    input,
    output,
    method: str = "certified",
    topic: str | None = None,
    format: str | None = None,
    tolerance: float | str | None = None,
    force: bool = False,
    progress: Callable[[int], None] | None = None,
    expect: Callable[[int | None], None] | None = None,
    threads: int = 2,
    chunk: int = DEFAULT_CHUNK,
    tracking: bool = True,
    max_time_s: float | None = None,
    bag: bool | None = None,
    prove_none: bool = False,
) -> SolveLogSummary:
    """Solve every joint-state sample of `input` and write the poses to `output` (MCAP).

    input: an MCAP file or a rosbag2 folder (its files, in order, as one log: tracking and
    progress run across the splits). bag: write `output` as a rosbag2 folder (ros2 format);
    None: when `output` is an existing folder or ends with a path separator.

    format: 'ros2' or 'foxglove'; None picks ros2 for a CDR input, foxglove for a JSON one.
    max_time_s: time limit of each interval search of one sample (the solver's own default, 60 s,
    when None); a sample that hits it is `undecided`. Widening runs one search per step.
    tolerance: metres, None (the geometry's), or "auto": estimated from the first AUTO_SAMPLES
    readable samples (`estimate_tolerance`), in a first pass over the log.
    prove_none: with a tolerance, `certified` searches the whole workspace for the samples it proves
    `inconsistent` near the guess (`solve_many(..., prove_none=True)`): `none` where no pose fits
    anywhere, `undecided` where max_time_s stops the search.
    progress(n) is called after each chunk with the number of samples it held; expect(count) once
    the input is open, with its message count from the summary (None without one). A truncated or
    damaged input (corrupt bytes, a truncated or missing file) does not raise: everything readable
    is solved and written, and the summary's `input_error` lists the damage and the samples lost.
    Any other error removes the partial output and raises.
    """
    if method not in METHODS:
        raise LogError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if format is not None and format not in FORMATS:
        raise LogError(f"unknown output format {format!r}; choose one of {', '.join(FORMATS)}")
    if chunk < 1:
        raise ValueError("chunk must be >= 1")
    if prove_none and method != "certified":
        raise LogError(f"prove_none applies to the certified method only, not {method!r}")
    input, output = os.fspath(input), os.fspath(output)
    if bag is None:
        bag = os.path.isdir(output) or output.endswith(os.sep)
    output = os.path.normpath(output) if bag else output
    if os.path.exists(output) and _same_file(input, output):
        raise LogError(f"{output}: the output is the input log; choose another output name")
    log = CableLengthLog(input, bundle.geometry, topic)
    if format is None:
        format = "ros2" if log.kind == "ros2" else "foxglove"
    summary = SolveLogSummary(input, output, method, format, log.topic)
    if tolerance == "auto":
        tolerance = _auto_tolerance(bundle, input, topic, threads)
        summary.auto_tolerance = True
    elif isinstance(tolerance, str):
        raise LogError(f"tolerance must be a number of metres or 'auto', got {tolerance!r}")
    summary.tolerance = None if tolerance is None else float(tolerance)
    if expect is not None:
        expect(log.message_count)
    start = time.perf_counter()
    extra = {"max_time_s": float(max_time_s)} if max_time_s is not None and method in CERTIFYING else {}
    if prove_none:
        extra["prove_none"] = True
    solver = _ChunkSolver(bundle, method, tolerance, threads, tracking and method in TRACKING_METHODS, extra)
    num_cables = bundle.geometry.num_cables
    busy = 0.0  # main-thread time spent preparing, writing and waiting; the rest of the loop is reading
    waiting = 0.0

    # Pipeline: chunk k is solved on a worker thread (the compiled solver releases the GIL) while the
    # main thread writes chunk k-1 and reads chunk k+1; results are written in input order.
    def submit(samples):
        nonlocal busy
        t0 = time.perf_counter()
        chunk = _chunk(samples, num_cables)
        future = pool.submit(solver.solve, chunk.lengths[chunk.index]) if len(chunk.index) else None
        busy += time.perf_counter() - t0
        return chunk, future

    def finish(queued):
        nonlocal busy, waiting
        t0 = time.perf_counter()
        chunk, future = queued
        solved = future.result() if future is not None else (None, None)
        t1 = time.perf_counter()
        _flush(chunk, solved, solver, writer, summary, progress)
        busy += time.perf_counter() - t0
        waiting += t1 - t0

    if bag and format != "ros2":
        raise LogError(f"{output}: a rosbag2 bag holds ROS 2 (CDR) messages; use --format ros2 (a JSON input solves to "
                       f"foxglove by default)")  # fmt: skip
    with PoseLogWriter(output, bundle.geometry, format=format, force=force, bag=bag) as writer, \
            ThreadPoolExecutor(max_workers=1, thread_name_prefix="cdprkit-solve") as pool:  # fmt: skip
        pending, queued = [], None
        loop = time.perf_counter()
        try:
            for sample in log:
                pending.append(sample)
                if len(pending) >= chunk:
                    ahead = submit(pending)
                    pending = []
                    if queued is not None:
                        finish(queued)
                    queued = ahead
        except LogError as exc:
            if not log.damaged:  # not a damaged file (e.g. cable names): nothing is committed
                raise
            summary.input_error = str(exc)
        summary.read_seconds = time.perf_counter() - loop - busy
        last = submit(pending) if pending else None
        for item in (queued, last):
            if item is not None:
                finish(item)
        closing = time.perf_counter()
    summary.output = writer.path
    summary.seconds = time.perf_counter() - start
    summary.solve_seconds = solver.seconds
    summary.write_seconds = busy - waiting + (time.perf_counter() - closing)
    summary.tracked = solver.tracked
    summary.pose_seconds = solver.pose_seconds
    return summary


AUTO_SAMPLES = 20_000


def _auto_tolerance(bundle, input, topic, threads) -> float:
    rows = []
    log = CableLengthLog(input, bundle.geometry, topic)
    try:
        for _, _, lengths, problem in log:
            if problem is None:
                rows.append(lengths)
                if len(rows) >= AUTO_SAMPLES:
                    break
    except LogError:
        if not log.damaged:  # a damaged log is estimated from what is readable (the main pass reports it)
            raise
    if not rows:
        raise LogError(f"{input}: no readable sample to estimate a tolerance from")
    return estimate_tolerance(bundle, np.asarray(rows, dtype=float).reshape(len(rows), -1), threads=threads)


class _ChunkSolver:
    def __init__(self, bundle, method, tolerance, threads, tracking, extra=None):
        self.bundle, self.method, self.tolerance, self.threads, self.tracking = bundle, method, tolerance, threads, tracking
        self.extra = extra or {}
        # the tolerance certifying methods solve with (NaN for the others, which use none)
        self.tolerance_used = (float(bundle.geometry.cable_length_tolerance if tolerance is None else tolerance)
                               if method in CERTIFYING else float("nan"))  # fmt: skip
        self.seconds = 0.0
        self.pose_seconds = 0.0
        self.tracked = 0

    def solve(self, lengths: np.ndarray):
        """Results for lengths (n, m), and per row whether it started from its neighbours' poses
        (else from the network's guess)."""
        t0 = time.perf_counter()
        options = {"method": self.method, "tolerance": self.tolerance, "threads": self.threads, **self.extra}
        n = len(lengths)
        if not self.tracking or n < 2:
            result = self.bundle.solve_many(lengths, **options)
            self.seconds += time.perf_counter() - t0
            self.pose_seconds += float(np.sum(result.time_s))
            return result, np.zeros(n, dtype=bool)
        even, odd = np.arange(0, n, 2), np.arange(1, n, 2)
        first = self.bundle.solve_many(lengths[even], **options)
        f = self.bundle.reference.count
        certified = first.status == "unique"
        points = np.full((len(even), f, 3), np.nan)
        if certified.any():
            points[certified] = pose_to_points(self.bundle.reference, first.position[certified], first.rotation[certified])
        # odd sample 2j+1 sits between even samples j and j+1 (the latter may be past the chunk)
        before = points[: len(odd)]
        after = np.full_like(before, np.nan)
        after[: len(even) - 1] = points[1 : len(odd) + 1]
        both = np.isfinite(before[:, 0, 0]) & np.isfinite(after[:, 0, 0])
        start = np.where(np.isfinite(before[:, :1, :1]), before, after)  # one neighbour, or NaN (network)
        start[both] = 0.5 * (before[both] + after[both])
        second = self.bundle.solve_many(lengths[odd], start_points=start, **options)
        tracked = np.zeros(n, dtype=bool)
        tracked[odd] = np.isfinite(start[:, 0, 0])
        self.tracked += int(tracked.sum())
        out = Results.interleave([(even, first), (odd, second)], n)
        self.seconds += time.perf_counter() - t0
        self.pose_seconds += float(np.sum(out.time_s))
        return out, tracked


def _rotation_bound_deg(angle_box: np.ndarray, rotations: np.ndarray, n: int, rows: np.ndarray) -> np.ndarray:
    """FkStatus.rotation_max_angle_deg: a bound on the angle between the reported orientation and
    any orientation of the XYZ-angle enclosure. With R = Rx(a) Ry(b) Rz(c) and the rotation angle a
    bi-invariant metric, the triangle inequality bounds it by the sum over a, b, c of the distance
    from the reported angle to the far end of its interval (floating point: a report, not a
    proof). NaN where the reported angles are not inside the box (or there is none)."""
    out = np.full(n, np.nan)
    angles = angles_xyz(rotations)
    lo, hi = angle_box[:, :, 0], angle_box[:, :, 1]
    inside = np.all((lo <= angles) & (angles <= hi), axis=1)
    bound = np.sum(np.maximum(angles - lo, hi - angles), axis=1)
    out[rows[inside]] = np.degrees(bound[inside])
    return out


class _Chunk(NamedTuple):
    """One chunk of samples as arrays: what the solver needs and what the writer needs."""

    log_times: tuple
    stamps: tuple
    lengths: np.ndarray      # (n, m), all samples
    problems: np.ndarray     # (n,) the reader's problem per sample, None when readable
    index: np.ndarray        # the readable samples (those that are solved)


def _chunk(samples, num_cables: int) -> _Chunk:
    n = len(samples)
    log_times, stamps, lengths, problems = zip(*samples)
    lengths = np.array(lengths, dtype=np.float64).reshape(n, num_cables)
    problems = np.array(problems, dtype=object)
    index = np.flatnonzero(problems == None)  # noqa: E711 (elementwise on an object array)
    return _Chunk(log_times, stamps, lengths, problems, index)


def _flush(chunk: _Chunk, solved, solver: _ChunkSolver, writer: PoseLogWriter, summary: SolveLogSummary,
           progress) -> None:
    """Write one solved chunk: solved = (result, tracked) of `solver.solve(lengths[index])`, or
    (None, None) when nothing in it was readable."""
    # FkStatus columns for the whole chunk, then one write_samples call: per-sample Python work
    # here and in the writer is what made writing cost more than solving.
    log_times, stamps, problems, index = chunk.log_times, chunk.stamps, chunk.problems, chunk.index
    n = len(log_times)
    geometry = solver.bundle.geometry
    result, tracked = solved
    positions = np.full((n, 3), np.nan)
    quaternions = np.full((n, 4), np.nan)
    rotations = np.full((n, 3, 3), np.nan)
    status = np.full(n, "invalid_input", dtype=object)
    message = problems.copy()  # the reader's problem for an unreadable sample
    columns = {"status": status, "message": message, "method": solver.method}
    if result is not None:
        has_pose = np.all(np.isfinite(result.position), axis=1)
        posed = index[has_pose]
        positions[posed] = result.position[has_pose]
        rotations[posed] = result.rotation[has_pose]
        if len(posed):
            quaternions[posed] = quaternion_from_rotation(result.rotation[has_pose])
        names = np.array([str(v) for v in result.status], dtype=object)
        reasons = np.array([str(v) for v in result.reason], dtype=object)
        unexplained = ~has_pose & (reasons == "")
        reasons[unexplained] = [f"no pose ({name})" for name in names[unexplained]]
        status[index], message[index] = names, reasons

        def column(values, fill, dtype=np.float64):  # the solved samples' values, `fill` for the others
            full = np.full((n,) + np.shape(values)[1:], fill, dtype=dtype)
            if values is not None:
                full[index] = values
            return full

        if result.boxes is not None:
            columns["boxes"] = column(result.boxes, -1, np.int32)
        if result.iterations is not None:
            columns["iterations"] = column(result.iterations, -1, np.int32)
        columns["solve_time_us"] = column(result.time_s * 1e6, np.nan)
        columns["max_cable_residual"] = column(result.max_residual, np.nan)
        if result.position_box is not None:
            columns["enclosure_width"] = column(result.enclosure_width, np.nan)
            columns["position_min"] = column(result.position_box[:, :, 0], np.nan)
            columns["position_max"] = column(result.position_box[:, :, 1], np.nan)
        # fields a solver's result may give (noisy-length work): written where present
        if result.angle_box is not None and len(posed):
            columns["rotation_max_angle_deg"] = _rotation_bound_deg(result.angle_box[has_pose], rotations[posed], n, posed)
        if result.injective is not None:
            columns["injective"] = column(result.injective, False, bool)
        tolerance = result.tolerance  # a result that reports its own (e.g. an estimated one) wins
        columns["tolerance"] = column(np.broadcast_to(solver.tolerance_used if tolerance is None else tolerance, len(index)), np.nan)
        columns["start"] = column(np.where(tracked, "neighbours", "network"), "", object)
        columns["certified"] = column(result.certified & (result.status == "unique"), False, bool)
        # Per-cable residuals at the pose: which cable fits worst is how a broken encoder shows.
        residuals = np.full((n, geometry.num_cables), np.nan)
        if len(posed):
            residuals[posed] = np.abs(geometry.inverse_kinematics(positions[posed], rotations[posed]) - chunk.lengths[posed])
        columns["cable_residuals"] = residuals
        worst = np.full(n, "", dtype=object)
        if len(posed):
            worst[posed] = np.asarray(geometry.cable_names, dtype=object)[np.argmax(residuals[posed], axis=1)]
        named = result.worst_cable  # tolerance path: the most likely single outlier
        if named is not None and (named >= 0).any():
            worst[index[named >= 0]] = np.asarray(geometry.cable_names, dtype=object)[named[named >= 0]]
        columns["worst_cable"] = worst
        columns["has_pose"] = np.isfinite(positions).all(axis=1)
        summary.poses += len(posed)
        fitted = result.residuals  # the tolerance path's least-squares residuals
        if fitted is not None and summary.tolerance is not None:
            largest = np.max(np.abs(np.nan_to_num(fitted, nan=0.0)), axis=1)
            summary.over_tolerance += int(np.count_nonzero(largest > summary.tolerance))
    writer.write_samples(log_times, stamps, positions, quaternions, rotations, columns)
    counts = summary.counts
    for name, count in zip(*np.unique(status.astype(str), return_counts=True)):
        counts[str(name)] = counts.get(str(name), 0) + int(count)
    summary.samples += n
    if progress is not None:
        progress(n)
