"""Shared arguments and the boundary where domain errors become click errors."""

from __future__ import annotations

import functools

import click

from ..errors import CdprkitError
from ..model.geometry import Geometry


def domain_errors(command):
    """Turn any CdprkitError into one readable message and exit code 1, never a traceback."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except CdprkitError as exc:
            raise click.ClickException(str(exc)) from None

    return wrapper


geometry_argument = click.argument("geometry", type=click.Path(dir_okay=False, path_type=str))


def load_geometry(path: str) -> Geometry:
    return Geometry.from_yaml(path)


def pipeline_options(command):
    """Options shared by `train` and `retrain`: where the stage cache lives, threads, progress bars."""
    command = click.option(
        "--progress/--no-progress", default=True, show_default=True, help="Show a progress bar with the loss while training."
    )(command)
    command = click.option(
        "--threads", type=click.IntRange(min=1), default=None, help="torch threads for training (default: torch's choice)."
    )(command)
    command = click.option(
        "--cache",
        type=click.Path(file_okay=False, path_type=str),
        default=None,
        help="Stage cache folder (default: .cache next to the bundle folder).",
    )(command)
    return command


class ProgressBar:
    """A tqdm bar on stderr (unit/s), opened at the first update so that an early error prints
    alone; `total=None` for streams of unknown length (a truncated log has no message count)."""

    def __init__(self, total: int | None = None, unit: str = "samples"):
        self.total, self.unit, self._bar = total, unit, None

    def expect(self, total: int | None) -> None:
        """Set the total once it is known (before the first update: then the bar shows an ETA)."""
        if self._bar is None:
            self.total = total

    def update(self, n: int) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit=f" {self.unit}", unit_scale=True, dynamic_ncols=True, leave=False)
        self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
