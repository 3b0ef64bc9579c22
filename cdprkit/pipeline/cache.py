"""Content-addressed stage cache: `<root>/<stage>/<key>/`, each entry written whole or not at all.

An entry is produced in a temporary sibling folder and renamed into place with `os.replace`, so
an interrupted run leaves at most a `.tmp-*` folder (ignored, removed by the next run) and never
a half entry. Each entry holds a `stage.json` with the key, what went into it and the sha256 of
every file; a reused entry is re-hashed, and a damaged one is recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

STAGE_FILE = "stage.json"


def sha256_file(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def tree_checksums(folder, exclude: tuple[str, ...] = ()) -> dict[str, str]:
    """sha256 of every regular file under folder, by POSIX relative path."""
    folder = Path(folder)
    sums = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.is_file() and rel not in exclude:
            sums[rel] = sha256_file(path)
    return sums


def key_of(payload: dict) -> str:
    """sha256 of a JSON payload in canonical form (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def replace_dir(source: Path, target: Path) -> None:
    """Move the finished folder `source` to `target`, replacing a previous `target` folder.

    POSIX cannot rename over a non-empty folder, so a previous target is first renamed aside
    (still whole), then the new one takes its name, then the old one is deleted: at every moment
    `target` is either the complete old folder, absent for an instant, or the complete new one.
    """
    source, target = Path(source), Path(target)
    _normal_permissions(source)
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        os.replace(target, old / "x")
    os.replace(source, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _normal_permissions(folder: Path) -> None:
    """mkdtemp makes 0700 folders (and some writers 0600 files); publish with the usual umask modes."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(folder, 0o777 & ~umask)
    for path in folder.rglob("*"):
        os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~umask)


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
        return entry

    def meta(self, stage: str, key: str) -> dict:
        return json.loads((self.path(stage, key) / STAGE_FILE).read_text())

    def write(self, stage: str, key: str, produce, inputs: dict) -> Path:
        """Run produce(tmp_folder) -> extra metadata, and publish the folder as the entry."""
        parent = self.root / stage
        parent.mkdir(parents=True, exist_ok=True)
        for stale in parent.glob(f".tmp-{key[:16]}-*"):  # left by an interrupted run
            if time.time() - stale.stat().st_mtime > 60:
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
