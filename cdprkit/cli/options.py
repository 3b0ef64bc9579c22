"""Shared arguments and the boundary where domain errors become click errors."""

from __future__ import annotations

import functools

import click

from ..errors import CdprkitError
from ..geometry import Geometry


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
