"""`cdprkit check`: validate robot descriptions."""

from __future__ import annotations

import click

from ..errors import GeometryError
from ..model.conditioning import workspace_conditioning
from ..model.reference_points import choose_reference_points
from .options import load_geometry


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False, path_type=str))
def check(files: tuple[str, ...]) -> None:
    """Validate robot description YAML FILES and print a summary of each.

    Exits non-zero when any file is invalid, with one line per problem naming the file, the line
    and the field. Also reports how well the cable lengths determine the pose over the workspace
    (smallest singular value of the IK Jacobian) and warns where it falls below 0.05.
    """
    failed = 0
    for path in files:
        try:
            geometry = load_geometry(path)
        except GeometryError as exc:
            failed += 1
            for problem in exc.problems:
                click.echo(f"error: {problem}", err=True)
            continue
        reference = choose_reference_points(geometry)
        click.echo(f"{path}: ok")
        click.echo(geometry.summary())
        names = ", ".join(geometry.cable_names[i] for i in reference.indices)
        norm = abs(reference.conversion).sum(axis=1).max()
        click.echo(f"  reference points: {reference.count} (at cables {names}), ||C||_inf = {norm:.3g}")
        conditioning = workspace_conditioning(geometry)
        click.echo(f"  {conditioning.describe()}")
        if conditioning.warning():
            click.echo(f"warning: {path}: {conditioning.warning()}", err=True)
    if failed:
        raise click.ClickException(f"{failed} of {len(files)} file(s) invalid")
