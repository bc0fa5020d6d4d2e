"""``stmot info --check``: read every record of a bag and say whether it is whole.

* MCAP (a rosbag2 folder's ``.mcap`` files, or a lone file): every record is parsed, every chunk's CRC and
  the data and summary section CRCs (when written) are checked (:func:`stmot_ros.bags.integrity.scan`); the
  first problem is reported with its byte offset. Chunks written without a CRC (0: rosbag2 Jazzy's MCAP
  plugin leaves them out by default) are counted: their contents can only be parsed, not verified.
* SQLite 3 (``.db3``): SQLite's own ``PRAGMA integrity_check`` (page structure), then every message row is
  read with rosbags. SQLite stores no checksums of the rows, so changed bytes inside a message go unseen.
* ROS 1 (``.bag``): every record is read and parsed with rosbags; the format has no checksums either.
"""
from __future__ import annotations

import sqlite3
from dataclasses import dataclass
from pathlib import Path

from stmot_ros.bags.errors import BagError
from stmot_ros.bags.info import STORAGE_NAMES, bag_info, locate_bag
from stmot_ros.bags.integrity import scan

__all__ = ["FileCheck", "check_bag"]


@dataclass(frozen=True)
class FileCheck:
    """One data file's check: ``problem`` is None when it is whole; ``detail`` what was read."""

    path: Path
    problem: str | None
    detail: str

    def line(self) -> str:
        return f"{self.path}: {'OK' if self.problem is None else 'DAMAGED'}: {self.problem or self.detail}"


def check_bag(path: Path | str) -> list[FileCheck]:
    """Check every data file of the bag ``path`` (any format of :func:`~stmot_ros.bags.info.locate_bag`)."""
    loc = locate_bag(path)
    if loc.format == "rosbag2":
        info = bag_info_files(loc.path)
        return [_check_file(loc.path / f) for f in info]
    return [_check_file(loc.path)]


def bag_info_files(folder: Path) -> tuple[str, ...]:
    """The data files metadata.yaml lists (the ``.mcap`` files of the folder when it cannot be read)."""
    try:
        return bag_info(folder).files
    except BagError:
        files = tuple(sorted(p.name for p in folder.glob("*.mcap")))
        if not files:
            raise
        return files


def _check_file(file: Path) -> FileCheck:
    if file.suffix == ".mcap":
        found = scan(file)
        if found.damage is not None:
            return FileCheck(file, str(found.damage).removeprefix(f"{file}: "), "")
        crc = (f"all {found.chunks} chunk CRCs verified" if not found.chunks_without_crc else
               f"{found.chunks - found.chunks_without_crc} of {found.chunks} chunk CRCs verified, "
               f"{found.chunks_without_crc} chunks written without a CRC (parsed only)")
        return FileCheck(file, None, f"{found.records} records, {found.messages} messages, {crc}, "
                                     f"{found.size} bytes")
    if file.suffix == ".db3":
        return _check_sqlite(file)
    return _check_ros1(file)


def _read_all(path: Path) -> int:
    """Messages read with rosbags from the bag at ``path`` (every record parsed)."""
    from rosbags.highlevel import AnyReader

    count = 0
    with AnyReader([path]) as reader:
        for _ in reader.messages():
            count += 1
    return count


def _check_sqlite(file: Path) -> FileCheck:
    try:
        con = sqlite3.connect(f"file:{file}?mode=ro", uri=True)
        try:
            rows = [r[0] for r in con.execute("PRAGMA integrity_check")]
        finally:
            con.close()
    except sqlite3.Error as e:
        return FileCheck(file, f"not a readable SQLite 3 database ({e})", "")
    if rows != ["ok"]:
        return FileCheck(file, f"SQLite integrity check failed: {'; '.join(rows[:3])}", "")
    folder = file.parent if (file.parent / "metadata.yaml").is_file() else file
    try:
        count = _read_all(folder)
    except Exception as e:  # noqa: BLE001 - rosbags' ReaderError, sqlite3.Error ... of a damaged file
        return FileCheck(file, f"cannot read its messages ({type(e).__name__}: {e})", "")
    return FileCheck(file, None, f"SQLite integrity check ok, {count} messages read (SQLite keeps no checksums "
                                 f"of the rows: changed message bytes cannot be detected)")


def _check_ros1(file: Path) -> FileCheck:
    try:
        count = _read_all(file)
    except Exception as e:  # noqa: BLE001 - rosbags' ReaderError, struct.error ... of a damaged file
        return FileCheck(file, f"cannot read {STORAGE_NAMES['rosbag1']} ({type(e).__name__}: {e})", "")
    return FileCheck(file, None, f"every record read, {count} messages (ROS 1 bags keep no checksums: changed "
                                 f"message bytes cannot be detected)")
