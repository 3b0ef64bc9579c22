"""Content hashes: of files, of folders, and of JSON payloads (the keys of stages and manifests)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from .rounding import round_to_nearest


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


@round_to_nearest
def key_of(payload: dict) -> str:
    """sha256 of a JSON payload in canonical form (sorted keys, no spaces)."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
