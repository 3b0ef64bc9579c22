"""Content-addressed stage cache: `<root>/<stage>/<key>/`, each entry written whole or not at all.

An entry is produced in a temporary sibling folder and renamed into place with `os.replace`, so
an interrupted run leaves at most a `.tmp-*` folder (ignored, removed by the next run) and never
a half entry. Each entry holds a `stage.json` with the key, what went into it and the sha256 of
every file; a reused entry is re-hashed, and a damaged one is recomputed.

Pruning (`cdprkit cache prune`): an entry is *referenced* when the manifest of a bundle under the
given folders records its stage key; `prune` removes only unreferenced entries (and optionally only
those not used for a while). A run holds a shared lock on `<root>/.lock` from its first lookup to its
bundle, and `prune` takes it exclusively, so it never removes what a running `cdprkit train` is
about to read or has produced for a bundle it has not written yet. An entry's "last used" time is
its folder's modification time, which each lookup that reuses it renews.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..bundle import MANIFEST
from ..errors import CdprkitError
from ..util.atomic import replace_dir
from ..util.hashing import tree_checksums

STAGE_FILE = "stage.json"
LOCK_FILE = ".lock"
TMP_PREFIX = ".tmp-"
STALE_TMP_SECONDS = 24 * 3600  # a `.tmp-*` folder this old is left by an interrupted run, not a live one


class CacheBusy(CdprkitError):
    """The cache is in use by a running `cdprkit train` / `retrain` (it holds the cache lock)."""


class Cache:
    def __init__(self, root):
        self.root = Path(root)

    def path(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def lookup(self, stage: str, key: str) -> Path | None:
        """The entry's folder when it exists and every file still matches its checksum."""
        entry = self.path(stage, key)
        try:
            meta = json.loads((entry / STAGE_FILE).read_text())
        except (OSError, ValueError):
            return None
        if meta.get("key") != key or tree_checksums(entry, exclude=(STAGE_FILE,)) != meta.get("files"):
            return None
        with contextlib.suppress(OSError):  # "last used", for `cdprkit cache list` / `prune --older-than`
            os.utime(entry)
        return entry

    def meta(self, stage: str, key: str) -> dict:
        return json.loads((self.path(stage, key) / STAGE_FILE).read_text())

    def write(self, stage: str, key: str, produce, inputs: dict) -> Path:
        """Run produce(tmp_folder) -> extra metadata, and publish the folder as the entry."""
        parent = self.root / stage
        parent.mkdir(parents=True, exist_ok=True)
        for stale in parent.glob(f".tmp-{key[:16]}-*"):  # left by an interrupted run
            if time.time() - stale.stat().st_mtime > STALE_TMP_SECONDS:  # a live run of the same key may still be producing a younger one
                shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key[:16]}-", dir=parent))
        try:
            start = time.perf_counter()
            extra = produce(tmp) or {}
            meta = {
                "stage": stage,
                "key": key,
                "inputs": inputs,
                "seconds": time.perf_counter() - start,
                "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                **extra,
                "files": tree_checksums(tmp, exclude=(STAGE_FILE,)),
            }
            (tmp / STAGE_FILE).write_text(json.dumps(meta, indent=1, sort_keys=True))
            entry = self.path(stage, key)
            if entry.exists():  # a damaged entry, or another run finished the same key first
                if self.lookup(stage, key) is not None:
                    shutil.rmtree(tmp, ignore_errors=True)
                    return entry
            replace_dir(tmp, entry)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return entry

    @contextlib.contextmanager
    def in_use(self):
        """Hold the shared lock while a run reads and writes entries (any number of runs at once);
        `prune` waits for none of them: it refuses while one holds it."""
        self.root.mkdir(parents=True, exist_ok=True)
        with open(self.root / LOCK_FILE, "a") as handle:
            fcntl.flock(handle, fcntl.LOCK_SH)
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    @contextlib.contextmanager
    def exclusive(self):
        """The exclusive lock, or CacheBusy at once when a run holds the shared one."""
        with open(self.root / LOCK_FILE, "a") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise CacheBusy(f"{self.root}: in use by a running `cdprkit train` or `retrain`; "
                                "prune it when that has finished") from None
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def entries(self, now: float | None = None) -> list["Entry"]:
        """Every entry and every leftover temporary folder, by stage then key."""
        now = time.time() if now is None else now
        out = []
        if not self.root.is_dir():
            return out
        for stage_dir in sorted(p for p in self.root.iterdir() if p.is_dir() and not p.name.startswith(".")):
            for path in sorted(p for p in stage_dir.iterdir() if p.is_dir()):
                temporary = path.name.startswith(".")  # .tmp-*: being written or interrupted; .trash-*: being removed
                key, created, complete = path.name, None, False
                if not temporary:
                    try:
                        meta = json.loads((path / STAGE_FILE).read_text())
                        complete, created = meta.get("key") == path.name, meta.get("created")
                    except (OSError, ValueError):
                        pass
                out.append(Entry(stage_dir.name, key, path, _size(path), os.stat(path).st_mtime, created,
                                 complete, temporary))
        return out


@dataclass
class Entry:
    stage: str
    key: str                 # the folder name: the stage key, or `.tmp-...` for a temporary folder
    path: Path
    size: int                # bytes of every file under it
    last_used: float         # the folder's mtime: written, or last reused by a run
    created: str | None      # from stage.json
    complete: bool           # stage.json present and naming this key
    temporary: bool          # a `.tmp-*` (or `.trash-*`) folder: a run in progress, or one that was interrupted
    bundles: list[Path] = field(default_factory=list)  # the bundles whose manifests reference it


@dataclass
class PruneResult:
    removed: list[Entry]
    kept: list[Entry]
    bundles: list[Path]
    dry_run: bool

    @property
    def freed(self) -> int:
        return sum(e.size for e in self.removed)


def _size(path: Path) -> int:
    total = 0
    for root, _dirs, files in os.walk(path):
        for name in files:
            with contextlib.suppress(OSError):
                total += os.lstat(os.path.join(root, name)).st_size
    return total


def find_bundles(folder: Path) -> list[Path]:
    """Bundle folders (holding a manifest.json) under folder, skipping hidden folders such as .cache."""
    found = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        if MANIFEST in files:
            found.append(Path(root))
            dirs[:] = []
    return found


def references(folders) -> tuple[dict[tuple[str, str], list[Path]], list[Path], list[str]]:
    """({(stage, key): bundles referencing it}, the bundles found, problems) for the bundles under
    `folders`. A bundle's manifest records every stage's key (`stages.<name>.key`); a manifest that
    cannot be read is a problem, never silently "references nothing"."""
    refs: dict[tuple[str, str], list[Path]] = {}
    bundles, problems = [], []
    for folder in folders:
        for bundle in find_bundles(Path(folder)):
            try:
                stages = json.loads((bundle / MANIFEST).read_text())["stages"]
                keys = [(name, info["key"]) for name, info in stages.items()]
            except (OSError, ValueError, KeyError, TypeError, AttributeError):
                problems.append(f"{bundle / MANIFEST}: unreadable (no stage keys); it may reference entries")
                continue
            bundles.append(bundle)
            for ref in keys:
                refs.setdefault(ref, []).append(bundle)
    return refs, bundles, problems


def survey(cache: Cache, folders, now: float | None = None) -> tuple[list[Entry], list[Path], list[str]]:
    """The cache's entries with the bundles under `folders` that reference each."""
    refs, bundles, problems = references(folders)
    entries = cache.entries(now)
    for entry in entries:
        entry.bundles = refs.get((entry.stage, entry.key), [])
    return entries, bundles, problems


def prune(cache: Cache, folders, older_than: float | None = None, dry_run: bool = True,
          now: float | None = None) -> PruneResult:
    """Remove the entries that no bundle under `folders` references (and, with `older_than` seconds,
    only those last used longer ago), and temporary folders left by interrupted runs.

    Never removes a referenced entry, nor anything while a run holds the cache (CacheBusy). Refuses
    when no bundle is found or a manifest is unreadable: every entry would look unreferenced.
    Each entry is renamed aside first (atomic), then deleted, so no run ever sees half an entry.
    """
    if not cache.root.is_dir():
        raise CdprkitError(f"{cache.root}: no such cache folder")
    now = time.time() if now is None else now
    with cache.exclusive():
        entries, bundles, problems = survey(cache, folders, now)
        if problems:
            raise CdprkitError("\n".join(problems + ["nothing pruned: fix or remove the bundle(s) above first"]))
        if not bundles:
            raise CdprkitError(f"no bundle under {', '.join(str(f) for f in folders)}: every entry of {cache.root} "
                               "would count as unreferenced; name the folders that hold its bundles "
                               "(or delete the cache folder itself to drop it all)")
        removed, kept = [], []
        for entry in entries:
            age = now - entry.last_used
            if entry.temporary:
                doomed = age > STALE_TMP_SECONDS
            else:
                doomed = not entry.bundles and (older_than is None or age > older_than)
            (removed if doomed else kept).append(entry)
        if not dry_run:
            for entry in removed:
                trash = entry.path.with_name(f".trash-{entry.path.name}-{os.getpid()}")
                os.replace(entry.path, trash)
                shutil.rmtree(trash, ignore_errors=True)
    return PruneResult(removed, kept, bundles, dry_run)
