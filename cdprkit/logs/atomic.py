"""Write-then-rename output files: the output name only ever holds a complete file."""

from __future__ import annotations

import os
import tempfile

from ..errors import LogError


class AtomicOutput:
    """A binary file written under a hidden temporary name in the output's folder.

    `commit()` renames it over `path` (os.replace, atomic on POSIX and Windows); `abort()` removes
    it. An existing `path` is refused unless `force`. A process killed outright (SIGKILL, power
    loss) can leave the hidden `.NAME.*.part` file behind, never a half-written `NAME`.
    """

    def __init__(self, path, force: bool = False):
        self.path = os.fspath(path)
        self.force = force
        self._check_target()
        folder = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(folder):
            raise LogError(f"{self.path}: the folder {folder} does not exist")
        fd, self.temp_path = tempfile.mkstemp(prefix=f".{os.path.basename(self.path)}.", suffix=".part", dir=folder)
        self.file = os.fdopen(fd, "wb")
        self.done = False

    def _check_target(self) -> None:
        if os.path.isdir(self.path):
            raise LogError(f"{self.path}: is a folder, expected an output file name")
        if os.path.exists(self.path) and not self.force:
            raise LogError(f"{self.path}: already exists; use --force to replace it")

    def commit(self) -> None:
        if self.done:
            return
        self.file.flush()
        os.fsync(self.file.fileno())
        self.file.close()
        try:
            self._check_target()  # it may have appeared while we were writing
            os.replace(self.temp_path, self.path)
        except BaseException:
            self.abort()
            raise
        self.done = True

    def abort(self) -> None:
        if self.done:
            return
        self.done = True
        try:
            self.file.close()
        finally:
            try:
                os.unlink(self.temp_path)
            except FileNotFoundError:
                pass
