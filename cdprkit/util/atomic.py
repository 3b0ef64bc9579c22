"""Write-then-rename outputs, the one implementation for the whole package.

An output name only ever holds a complete file or folder: the content is written under a hidden
temporary name beside it and renamed into place (os.replace, atomic on POSIX). What is published
gets the modes `open()` and `mkdir()` would give it under the process umask (mkstemp and mkdtemp
make private 0600/0700 entries, which a lab's shared folder should not get).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import CdprkitError


class OutputError(CdprkitError):
    """An output cannot be written as asked (exists without --force, missing folder, ...)."""


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def publish_modes(path: Path) -> None:
    """Give `path` (a file, or a folder and everything under it) the usual umask modes."""
    umask = _umask()
    path = Path(path)
    if path.is_dir():
        os.chmod(path, 0o777 & ~umask)
        for sub in path.rglob("*"):
            os.chmod(sub, (0o777 if sub.is_dir() else 0o666) & ~umask)
    else:
        os.chmod(path, 0o666 & ~umask)


class AtomicFile:
    """A binary file written under a hidden temporary name in the output's folder.

    `commit()` renames it over `path`; `abort()` removes it. An existing `path` is refused unless
    `force`. A process killed outright (SIGKILL, power loss) can leave the hidden `.NAME.*.part`
    file behind, never a half-written `NAME`. `error` is the exception class for refusals (so a
    log writer reports a LogError, for example).
    """

    def __init__(self, path, force: bool = False, error: type[CdprkitError] = OutputError):
        self.path = os.fspath(path)
        self.force = force
        self.error = error
        self._check_target()
        folder = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(folder):
            raise error(f"{self.path}: the folder {folder} does not exist")
        fd, self.temp_path = tempfile.mkstemp(prefix=f".{os.path.basename(self.path)}.", suffix=".part", dir=folder)
        self.file = os.fdopen(fd, "wb")
        self.done = False

    def _check_target(self) -> None:
        if os.path.isdir(self.path):
            raise self.error(f"{self.path}: is a folder, expected an output file name")
        if os.path.exists(self.path) and not self.force:
            raise self.error(f"{self.path}: already exists; use --force to replace it")

    def commit(self) -> None:
        if self.done:
            return
        self.file.flush()
        os.fsync(self.file.fileno())
        self.file.close()
        try:
            self._check_target()  # it may have appeared while we were writing
            publish_modes(Path(self.temp_path))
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
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.temp_path)


def write_bytes(path, data: bytes, force: bool = True) -> None:
    """Write a whole small file atomically (a cache entry, a compiled library)."""
    out = AtomicFile(path, force=force)
    try:
        out.file.write(data)
        out.commit()
    except BaseException:
        out.abort()
        raise


def temp_dir_beside(target: Path, tag: str = "tmp") -> Path:
    """A fresh hidden folder next to `target`, to build a folder output in."""
    target = Path(target)
    return Path(tempfile.mkdtemp(prefix=f".{target.name}.{tag}-", dir=target.parent))


def replace_dir(source: Path, target: Path) -> None:
    """Move the finished folder `source` to `target`, replacing a previous `target` folder.

    POSIX cannot rename over a non-empty folder, so a previous target is first renamed aside
    (still whole), then the new one takes its name, then the old one is deleted: at every moment
    `target` is either the complete old folder, absent for an instant, or the complete new one.
    """
    source, target = Path(source), Path(target)
    publish_modes(source)
    old = None
    if target.exists():
        old = temp_dir_beside(target, "old")
        os.replace(target, old / "x")
    os.replace(source, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_dir(target):
    """Build a folder output: yields a temporary folder beside `target`, renamed into place on
    success (replacing a previous `target`), removed on any exception."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_dir_beside(target)
    try:
        yield tmp
        replace_dir(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
