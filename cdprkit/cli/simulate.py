"""`cdprkit simulate`: a synthetic joint-state log to try the solver without a robot."""

from __future__ import annotations

import click

from .options import ProgressBar, domain_errors, geometry_argument, load_geometry


@click.command()
@geometry_argument
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False, path_type=str), help="The MCAP log to write.")
@click.option("--samples", default=10_000, show_default=True, type=click.IntRange(min=0), help="Number of joint-state messages.")
@click.option("--rate", default=1000.0, show_default=True, type=click.FloatRange(min=0, min_open=True), help="Sample rate in Hz.")
@click.option("--noise", default=0.0, show_default=True, type=click.FloatRange(min=0), help="Std. deviation of Gaussian noise on each length, metres.")
@click.option("--format", "fmt", default="ros2", show_default=True, type=click.Choice(["ros2", "json"]), help="CDR (ROS 2) or JSON messages.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the random trajectory and noise.")
@click.option("--force", is_flag=True, help="Replace OUTPUT if it exists.")
@domain_errors
def simulate(geometry: str, output: str, samples: int, rate: float, noise: float, fmt: str, seed: int, force: bool) -> None:
    """Write a log of GEOMETRY's cable lengths along a smooth random trajectory in its workspace.

    Topics: /cdpr/joint_states (sensor_msgs/msg/JointState, lengths in `position`, cable names in
    `name`) and /cdpr/true_pose (the poses they came from). Solve it with `cdprkit solve`.
    """
    from ..apps import simulate_log

    robot = load_geometry(geometry)
    bar = ProgressBar(samples)
    try:
        report = simulate_log(robot, output, samples, rate, noise, fmt, seed, force, progress=bar.update)
    finally:
        bar.close()
    noise_text = f"noise {noise:g} m" if noise > 0 else "no noise"
    click.echo(
        f"wrote {report.samples} samples ({report.messages} messages, {fmt}, {rate:g} Hz, {noise_text}) "
        f"to {report.path} in {report.seconds:.2f} s ({report.rate:,.0f} samples/s)"
    )
