"""`cdprkit bench`: the paper's Table 1 on a bundle, every method in one run."""

from __future__ import annotations

import json

import click

from .options import domain_errors

ALL_METHODS = ("interval", "nn-interval", "certified", "lm", "nn")


def _methods(ctx, param, value: str) -> tuple[str, ...]:
    methods = tuple(m.strip() for m in value.split(",") if m.strip())
    unknown = [m for m in methods if m not in ALL_METHODS]
    if unknown or not methods:
        raise click.BadParameter(f"unknown method(s) {', '.join(unknown) or '(none)'}; choose from {', '.join(ALL_METHODS)}")
    return methods


def _write(path: str, data: bytes, force: bool) -> None:
    from ..logs.atomic import AtomicOutput

    out = AtomicOutput(path, force)
    try:
        out.file.write(data)
        out.commit()
    except BaseException:
        out.abort()
        raise


@click.command()
@click.argument("bundle", type=click.Path(path_type=str))
@click.option("--poses", default=1000, show_default=True, type=click.IntRange(1), help="Poses to solve.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the pose sample.")
@click.option("--methods", default=",".join(ALL_METHODS), show_default=True, callback=_methods,
              help="Comma-separated methods to measure.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=str), help="Write the figures as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=str), help="Write a PNG bar chart of the times.")
@click.option("--force", is_flag=True, help="Replace existing --json / --plot files.")
@domain_errors
def bench(bundle: str, poses: int, seed: int, methods: tuple[str, ...], json_path, plot_path, force: bool) -> None:
    """Reproduce the paper's Table 1 on BUNDLE.

    Poses are drawn in the paper's test region (4 x 4 x 3 m at the workspace centre, ±10° XYZ);
    every method solves the same poses to 1e-5 m in one run, so the ratios between methods hold on
    a noisy machine. Times per pose are the solvers' own (compiled code; the network's batch time
    divided by the batch size); the Python call latency is shown beside them.
    """
    from ..bench import format_table, plot, run_bench
    from ..bundle import load_bundle

    loaded = load_bundle(bundle)
    for path in (json_path, plot_path):  # refuse before the long run, not after it
        if path and not force:
            import os

            if os.path.exists(path):
                raise click.ClickException(f"{path}: already exists; use --force to replace it")
    report = run_bench(loaded, poses=poses, seed=seed, methods=methods,
                       progress=lambda m: click.echo(f"solving {poses} poses with {m} ...", err=True))
    click.echo(format_table(report))
    if json_path:
        _write(json_path, (json.dumps(report, indent=1) + "\n").encode(), force)
        click.echo(f"wrote {json_path}")
    if plot_path:
        import tempfile, os

        with tempfile.TemporaryDirectory(dir=os.path.dirname(os.path.abspath(plot_path))) as tmp:
            png = os.path.join(tmp, "bench.png")
            plot(report, png)
            with open(png, "rb") as f:
                _write(plot_path, f.read(), force)
        click.echo(f"wrote {plot_path}")
