"""`cdprkit info`: what a solver bundle holds, after verifying it."""

from __future__ import annotations

import json

import click

from .options import domain_errors


@click.command()
@click.argument("bundle", type=click.Path(path_type=str))
@click.option("--json", "as_json", is_flag=True, help="Print the raw manifest as JSON.")
@domain_errors
def info(bundle: str, as_json: bool) -> None:
    """Verify BUNDLE (checksums, format version) and print its manifest."""
    from ..bundle import load_bundle

    loaded = load_bundle(bundle)
    if as_json:
        click.echo(json.dumps(loaded.manifest, indent=1))
    else:
        click.echo(f"{bundle}: verified ({len(loaded.manifest['files'])} files, checksums match)")
        click.echo(loaded.summary())
