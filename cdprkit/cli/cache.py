"""`cdprkit cache list|prune`: what the stage cache holds, and removing what no bundle uses."""

from __future__ import annotations

import re
import time
from pathlib import Path

import click

from .options import domain_errors

_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400, "w": 7 * 86400}


class Age(click.ParamType):
    """A duration such as 90m, 12h, 30d or 2w (a bare number is days), in seconds."""

    name = "age"

    def convert(self, value, param, ctx):
        if isinstance(value, (int, float)):
            return float(value)
        match = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([smhdw]?)\s*", str(value))
        if not match:
            self.fail(f"{value!r}: expected a number and a unit s, m, h, d or w (for example 30d or 12h)", param, ctx)
        return float(match.group(1)) * _UNITS[match.group(2) or "d"]


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return str(n)  # pragma: no cover


def _ago(seconds: float) -> str:
    for limit, unit, size in ((120, "s", 1), (7200, "min", 60), (172800, "h", 3600)):
        if seconds < limit:
            return f"{seconds / size:.0f} {unit} ago"
    return f"{seconds / 86400:.0f} d ago"


def _where(folders: tuple[str, ...], cache: str | None) -> tuple[list[str], Path]:
    folders = list(folders) or ["bundles"]
    return folders, Path(cache) if cache is not None else Path(folders[0]) / ".cache"


def _describe(entry, now: float) -> str:
    if entry.temporary:
        what = "temporary (a run in progress, or one interrupted)"
    elif not entry.complete:
        what = "incomplete (no valid stage.json)"
    elif entry.bundles:
        what = "used by " + ", ".join(str(b) for b in entry.bundles)
    else:
        what = "unreferenced"
    return f"  {entry.stage:<11} {entry.key[:16]:<16} {_size(entry.size):>9}  {_ago(now - entry.last_used):>11}  {what}"


folders_argument = click.argument("folders", nargs=-1, type=click.Path(file_okay=False, path_type=str))
cache_option = click.option(
    "--cache", type=click.Path(file_okay=False, path_type=str), default=None,
    help="Stage cache folder (default: .cache in the first FOLDER, as `train` and `retrain` use it).")


@click.group()
def cache() -> None:
    """The stage cache of `cdprkit train` (default bundles/.cache): list it, prune it.

    Every retrain with changed inputs leaves the old stage outputs behind; `prune` removes the
    ones that no bundle under the given folders references any more.
    """


@cache.command("list")
@folders_argument
@cache_option
@domain_errors
def list_(folders: tuple[str, ...], cache: str | None) -> None:
    """Every entry of the cache: stage, key, size, last used, and the bundles under FOLDERS
    (default bundles/) that reference it."""
    from ..train.cache import Cache, survey

    folders, root = _where(folders, cache)
    now = time.time()
    entries, bundles, problems = survey(Cache(root), folders, now)
    click.echo(f"{root}: {len(entries)} entr{'y' if len(entries) == 1 else 'ies'}, {_size(sum(e.size for e in entries))}; "
               f"{len(bundles)} bundle(s) under {', '.join(folders)}")
    if entries:
        click.echo(f"  {'stage':<11} {'key':<16} {'size':>9}  {'last used':>11}  referenced by")
    for entry in entries:
        click.echo(_describe(entry, now))
    unused = [e for e in entries if not e.bundles]
    if unused:
        click.echo(f"{len(unused)} not referenced by these bundles ({_size(sum(e.size for e in unused))}): "
                   "`cdprkit cache prune` removes them")
    for problem in problems:
        click.echo(f"warning: {problem}", err=True)


@cache.command()
@folders_argument
@cache_option
@click.option("--older-than", type=Age(), default=None,
              help="Only entries last used longer ago than this (for example 30d, 12h; a bare number is days).")
@click.option("--yes", "yes", is_flag=True, default=False, help="Remove them (without it, only list what would go).")
@domain_errors
def prune(folders: tuple[str, ...], cache: str | None, older_than: float | None, yes: bool) -> None:
    """Remove the cache entries that no bundle under FOLDERS (default bundles/) references.

    A dry run unless --yes. An entry that a bundle references is never removed, and nothing is
    removed while a `cdprkit train` or `retrain` is using the cache (it is refused instead).
    Temporary folders left by interrupted runs over a day ago go too.
    """
    from ..train.cache import Cache, prune as run_prune

    folders, root = _where(folders, cache)
    now = time.time()
    result = run_prune(Cache(root), folders, older_than, dry_run=not yes, now=now)
    verb = "removed" if yes else "would remove"
    click.echo(f"{root}: {verb} {len(result.removed)} entr{'y' if len(result.removed) == 1 else 'ies'} "
               f"({_size(result.freed)}), kept {len(result.kept)} ({len(result.bundles)} bundle(s) under {', '.join(folders)})")
    for entry in result.removed:
        click.echo(_describe(entry, now))
    if result.removed and not yes:
        click.echo("dry run: nothing removed; rerun with --yes to remove them")
