"""`cdprkit train`: build the solver bundle of one robot (sample, convert, train, calibrate, bundle)."""

from __future__ import annotations

import click

from .options import domain_errors, geometry_argument, pipeline_options


@click.command()
@geometry_argument
@click.option(
    "--pipeline",
    "pipeline",
    type=click.Path(dir_okay=False, path_type=str),
    default=None,
    help="Pipeline YAML (default: pipelines/default.yaml if present, else the built-in defaults).",
)
@click.option(
    "-o",
    "--output",
    type=click.Path(file_okay=False, path_type=str),
    default=None,
    help="Bundle folder (default: bundles/<geometry name>/).",
)
@pipeline_options
@domain_errors
def train(geometry: str, pipeline: str | None, output: str | None, cache: str | None, threads: int | None, progress: bool) -> None:
    """Train the networks for GEOMETRY and write its solver bundle.

    Each stage runs only when what it reads (geometry numbers, its pipeline parameters, the
    cdprkit version, upstream results) changed; a rerun with nothing changed does no work.
    Pipeline fields set to `auto` (the default pipeline's sizes) are chosen from the design and
    the pipeline's time budget, and printed with the reason; the workspace's conditioning is
    reported and ill-conditioned parts warned about.
    """
    from ..train import train_bundle

    result = train_bundle(geometry, pipeline, output, cache, progress=progress, threads=threads, echo=lambda m: click.echo(m, err=True))
    click.echo(result.summary())
