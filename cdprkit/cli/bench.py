"""`cdprkit bench`: the paper's Table 1 on a bundle, every method in one run."""

from __future__ import annotations

import json

import click

from ..fk.certified import METHODS
from .options import domain_errors


def _methods(ctx, param, value: str) -> tuple[str, ...]:
    methods = tuple(m.strip() for m in value.split(",") if m.strip())
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise click.BadParameter(f"unknown method(s) {', '.join(unknown) or '(none)'}; choose from {', '.join(METHODS)}")
    return methods


@click.command()
@click.argument("bundle", type=click.Path(path_type=str))
@click.option("--poses", default=1000, show_default=True, type=click.IntRange(1), help="Poses to solve.")
@click.option("--seed", default=0, show_default=True, type=int, help="Seed of the pose sample.")
@click.option("--methods", default=",".join(METHODS), show_default=True, callback=_methods,
              help="Comma-separated methods to measure.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=str), help="Write the figures as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=str), help="Write a PNG bar chart of the times.")
@click.option("--noise", default=0.0, show_default=True, type=click.FloatRange(min=0),
              help="Gaussian noise (standard deviation, metres) added to the lengths.")
@click.option("--tolerance", default=None, type=click.FloatRange(min=0),
              help="Cable-length tolerance in metres for the interval methods (default: the geometry's).")
@click.option("--rounds", default=1, show_default=True, type=click.IntRange(1),
              help="Solve the poses this many times, the methods in turn, and keep each method's fastest "
                   "round (for a machine whose speed swings).")
@click.option("--force", is_flag=True, help="Replace existing --json / --plot files.")
@domain_errors
def bench(bundle: str, poses: int, seed: int, methods: tuple[str, ...], json_path, plot_path, noise: float,
          tolerance, rounds: int, force: bool) -> None:
    """Reproduce the paper's Table 1 on BUNDLE.

    Poses are drawn in the paper's test region scaled to the robot: the same fractions of the
    bundle's workspace as the paper's 4 x 4 x 3 m / ±10° of its 6 x 5 x 4 m / ±20° (so IPAnema 3
    gets exactly the paper's region); the region is printed and written to --json;
    every method solves the same poses to 1e-5 m in one run, so the ratios between methods hold on
    a noisy machine. Times per pose are the solvers' own (compiled code; the network's batch time
    divided by the batch size); the Python call latency is shown beside them. --noise and
    --tolerance make the lengths noisy and give the interval methods a tolerance (the status counts
    are in the output and the JSON).
    """
    from ..apps.bench import format_table, plot, run_bench
    from ..bundle import load_bundle
    from ..util.atomic import AtomicFile

    loaded = load_bundle(bundle)
    # Opened before the long run, so an existing file is refused up front; renamed into place
    # only when written, removed on any error.
    outputs = {}
    try:
        for name, path in (("json", json_path), ("plot", plot_path)):
            if path:
                outputs[name] = AtomicFile(path, force)
        report = run_bench(loaded, poses=poses, seed=seed, methods=methods, noise=noise, tolerance=tolerance,
                           rounds=rounds,
                           progress=lambda m: click.echo(f"solving {poses} poses with {m} ...", err=True))
        click.echo(format_table(report))
        if "json" in outputs:
            outputs["json"].file.write((json.dumps(report, indent=1) + "\n").encode())
        if "plot" in outputs:
            plot(report, outputs["plot"].file)
        for name, out in outputs.items():
            out.commit()
            click.echo(f"wrote {out.path}")
    finally:
        for out in outputs.values():
            out.abort()
