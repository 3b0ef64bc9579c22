"""Content-addressed stage cache: `<root>/<stage>/<key>/`, each entry written whole or not at all.

An entry is produced in a temporary sibling folder and renamed into place with `os.replace`, so
an interrupted run leaves at most a `.tmp-*` folder (ignored, removed by the next run) and never
a half entry. Each entry holds a `stage.json` with the key, what went into it and the sha256 of
every file; a reused entry is re-hashed, and a damaged one is recomputed.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

from ..util.atomic import replace_dir
from ..util.hashing import tree_checksums

STAGE_FILE = "stage.json"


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
