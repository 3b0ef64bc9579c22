"""`cdprkit retrain`: bring every bundle under a folder up to date, and build bundles for new robots."""

from __future__ import annotations

import click

from .options import domain_errors, pipeline_options


@click.command()
@click.argument("folder", required=False, default="bundles", type=click.Path(file_okay=False, path_type=str))
@click.option(
    "--geometries",
    type=click.Path(file_okay=False, path_type=str),
    default="geometries",
    show_default=True,
    help="Folder of robot YAML files; each one without a bundle under FOLDER gets one.",
)
@click.option(
    "--pipeline",
    type=click.Path(dir_okay=False, path_type=str),
    default=None,
    help="Pipeline for new bundles (default: pipelines/default.yaml if present, else built-in). "
    "Existing bundles keep the pipeline file recorded in their manifest.",
)
@pipeline_options
@domain_errors
def retrain(folder: str, geometries: str, pipeline: str | None, cache: str | None, threads: int | None, progress: bool) -> None:
    """Rebuild every bundle under FOLDER (default bundles/) whose geometry or pipeline changed.

    Adding a robot is dropping its YAML into the geometries folder and running this command.
    """
    from ..train import retrain as run_retrain

    outcome = run_retrain(folder, geometries, pipeline, cache, progress=progress, threads=threads, echo=lambda m: click.echo(m, err=True))
    click.echo("")
    rebuilt = [r for r in outcome.results if r.did_work]
    current = [r for r in outcome.results if not r.did_work]
    click.echo(f"{len(outcome.results)} bundle(s) under {folder}: {len(rebuilt)} rebuilt, {len(current)} already up to date")
    for r in outcome.results:
        bound = r.manifest.get("bounds", {}).get("max")
        what = "rebuilt (" + ", ".join(r.ran) + ")" if r.did_work else "up to date"
        where = str(r.output)
        click.echo(f"  {where:<28} {what:<52} bound ±{bound * 1e3:.3f} mm" if bound is not None else f"  {where}: {what}")
    for problem in outcome.problems:
        click.echo(f"error: {problem}", err=True)
    if outcome.problems:
        raise click.ClickException(f"{len(outcome.problems)} problem(s); the other bundles were handled")
