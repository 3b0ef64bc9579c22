"""Command line: `cdprkit COMMAND`. The library does the work; each command only parses and reports."""

from __future__ import annotations

import click

from ..util.version import __version__
from .bench import bench
from .cache import cache
from .check import check
from .ik import ik
from .info import info
from .retrain import retrain
from .train import train
from .simulate import simulate
from .solve import solve


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="cdprkit")
def cli() -> None:
    """Certified forward kinematics for cable-driven parallel robots."""


cli.add_command(check)
cli.add_command(ik)
cli.add_command(train)
cli.add_command(retrain)
cli.add_command(cache)
cli.add_command(info)
cli.add_command(simulate)
cli.add_command(solve)
cli.add_command(bench)


def main() -> None:
    cli(prog_name="cdprkit")
