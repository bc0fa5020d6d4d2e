"""write_text_atomic: the text arrives whole or not at all, with the umask's mode, never over a non-file."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from stmot_ros.errors import OutputError
from stmot_ros.textfile import write_text_atomic


def test_writes_with_the_umask_and_replaces_a_file(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "r.txt"
    old = os.umask(0o027)
    try:
        write_text_atomic(path, "a\n")
    finally:
        os.umask(old)
    assert path.read_text() == "a\n" and path.stat().st_mode & 0o777 == 0o640
    write_text_atomic(path, "b\n")
    assert path.read_text() == "b\n"
    assert sorted(p.name for p in path.parent.iterdir()) == ["r.txt"]  # no temporary file left


def test_a_failed_write_keeps_the_previous_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.txt"
    path.write_text("old\n")

    def full(_fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError, match=r"r\.txt: cannot write results: No space left on device"):
        write_text_atomic(path, "new\n")
    assert path.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.txt"]


def test_never_replaces_a_folder_or_a_fifo(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match="is a folder, not a sidecar file"):
        write_text_atomic(tmp_path / "d", "x", "sidecar")
    os.mkfifo(tmp_path / "f")
    with pytest.raises(OutputError, match="is not a regular file"):
        write_text_atomic(tmp_path / "f", "x")
    assert (tmp_path / "f").is_fifo()
