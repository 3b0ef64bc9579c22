"""The one atomic-output helper (cdprkit/util/atomic.py): complete or absent, umask modes, --force."""

from __future__ import annotations

import os
import stat

import pytest

from cdprkit.errors import LogError
from cdprkit.util.atomic import AtomicFile, OutputError, atomic_dir


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_file_appears_whole_with_the_umask_mode_and_is_not_replaced_without_force(tmp_path):
    target = tmp_path / "out.bin"
    out = AtomicFile(target)
    out.file.write(b"abc")
    assert not target.exists()  # nothing under the name until commit
    out.commit()
    assert target.read_bytes() == b"abc"
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~_umask()  # as open() would, not mkstemp's 0600
    with pytest.raises(OutputError, match="already exists; use --force"):
        AtomicFile(target)
    with pytest.raises(LogError, match="already exists"):
        AtomicFile(target, error=LogError)
    again = AtomicFile(target, force=True)
    again.file.write(b"new")
    again.abort()
    assert target.read_bytes() == b"abc" and [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_folder_output_is_complete_or_absent(tmp_path):
    target = tmp_path / "bag"
    with pytest.raises(RuntimeError):
        with atomic_dir(target) as tmp:
            (tmp / "a").write_text("half")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []  # no half folder, no temporary left
    with atomic_dir(target) as tmp:
        (tmp / "a").write_text("whole")
    assert (target / "a").read_text() == "whole"
    assert stat.S_IMODE(target.stat().st_mode) == 0o777 & ~_umask()
    assert stat.S_IMODE((target / "a").stat().st_mode) == 0o666 & ~_umask()
