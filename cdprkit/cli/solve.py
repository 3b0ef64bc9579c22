"""`cdprkit solve`: solve every joint-state sample of an MCAP log and write the poses."""

from __future__ import annotations

import signal
import threading

import click

from ..fk.certified import METHODS
from .options import ProgressBar, domain_errors


def _terminate_cleanly():
    """SIGTERM (kill, timeout, a supervisor) raises SystemExit, so that the partial output is
    removed like on Ctrl-C instead of leaving its hidden .part file. Returns the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    return signal.signal(signal.SIGTERM, handler)


class _Tolerance(click.ParamType):
    name = "METRES|auto"

    def convert(self, value, param, ctx):
        if value is None or value == "auto" or isinstance(value, float):
            return value
        try:
            number = float(value)
        except ValueError:
            self.fail(f"{value!r} is neither a number of metres nor 'auto'", param, ctx)
        if not number >= 0 or number == float("inf"):
            self.fail(f"{value!r} must be a finite number >= 0", param, ctx)
        return number


@click.command()
@click.argument("bundle", type=click.Path(file_okay=False, path_type=str))
@click.argument("input", type=click.Path(path_type=str))
@click.option("-o", "--output", required=True, type=click.Path(path_type=str),
              help="The MCAP file to write, or a rosbag2 folder (a folder name ending in /, an existing folder, or --bag).")
@click.option("--bag", is_flag=True, default=None, help="Write OUTPUT as a rosbag2 folder (metadata.yaml and the .mcap file; ros2 format).")
@click.option("--method", default="certified", show_default=True, type=click.Choice(METHODS), help="Solver: certified, nn-interval, interval certify; lm, nn do not (docs/user-guide.md).")
@click.option("--topic", default=None, help="Joint-state topic to read (default: the log's only JointState channel).")
@click.option(
    "--format", "fmt", default=None, type=click.Choice(["ros2", "foxglove"]),
    help="Output messages: ros2 (CDR) or foxglove (JSON, with a 3D scene). Default: ros2 for a CDR input, foxglove for JSON.",
)  # fmt: skip
@click.option(
    "--tolerance", default=None, type=_Tolerance(),
    help="Cable-length tolerance in metres, or 'auto' (4 x the noise level of a first pass's least-squares residuals); default: the geometry's.",
)  # fmt: skip
@click.option(
    "--max-time", "max_time", default=1.0, show_default=True, type=click.FloatRange(min=0, min_open=True),
    help="Time limit in seconds of each interval search of one sample (status undecided when hit).",
)  # fmt: skip
@click.option(
    "--prove-none", "prove_none", is_flag=True,
    help="With a tolerance (certified): search the whole workspace for the samples proven inconsistent near the guess; "
         "status none when no pose fits anywhere (slow: up to --max-time a sample).",
)  # fmt: skip
@click.option("--threads", default=2, show_default=True, type=click.IntRange(min=1), help="Solver threads.")
@click.option("--chunk", default=2000, show_default=True, type=click.IntRange(min=1), help="Samples solved per batch.")
@click.option("--tracking/--no-tracking", default=True, show_default=True, help="Start samples from their neighbours' certified poses (certified, nn-interval).")
@click.option("--force", is_flag=True, help="Replace OUTPUT if it exists.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show a progress bar (samples/s) on stderr.")
@domain_errors
def solve(bundle, input, output, bag, method, topic, fmt, tolerance, max_time, prove_none, threads, chunk, tracking, force,
          progress) -> None:
    """Solve the forward kinematics of every sample of INPUT (an MCAP log of
    sensor_msgs/msg/JointState, or a rosbag2 folder of them) with BUNDLE and write OUTPUT.

    OUTPUT holds, at each sample's log time, the pose (/cdpr/platform_pose, /tf, and /cdpr/scene
    in foxglove format) and its status (/cdpr/fk_status, cdprkit_msgs/msg/FkStatus: status, position enclosure,
    per-cable residuals, boxes or iterations, solve time). A sample that cannot be solved gets a status and no
    pose. OUTPUT appears only when complete. A damaged input (corrupt bytes, a truncated file, a
    missing split of a bag): everything readable is solved and written, the damage is listed,
    and the exit code is 1. Formats: docs/logs.md.
    """
    from ..bundle import load_bundle
    from ..apps import solve_log

    loaded = load_bundle(bundle)
    bar = ProgressBar() if progress else None
    previous = _terminate_cleanly()
    try:
        summary = solve_log(
            loaded, input, output, method=method, topic=topic, format=fmt, tolerance=tolerance, force=force,
            progress=bar.update if bar else None, expect=bar.expect if bar else None, threads=threads, chunk=chunk, tracking=tracking, max_time_s=max_time, bag=bag,
            prove_none=prove_none,
        )  # fmt: skip
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if bar:
            bar.close()
    click.echo(summary.describe())
    if summary.input_error:
        raise click.ClickException(
            f"{summary.input_error}\nthe {summary.samples} samples read were solved and written to {summary.output}"
        )
