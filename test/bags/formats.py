"""Bags of the other formats the stmot tools read, rewritten from an MCAP bag with ``rosbags-convert``.

    sqlite = rewrite_bag(mcap_bag, tmp / "campus_db3", "sqlite3")   # rosbag2 folder: metadata.yaml + .db3
    ros1 = rewrite_bag(mcap_bag, tmp / "campus.bag", "ros1")        # ROS 1 bag file

``rosbags-convert`` (rosbags' CLI, run as ``python -m rosbags.convert`` of this interpreter) reads the type
definitions that the MCAP file of ``stmot convert`` embeds (vision_msgs 4.x and tf2_msgs included), so no source
typestore is needed. Into SQLite 3 it copies the CDR bytes. Into ROS 1 it is given ``--dst-typestore
ros1_noetic``: types that ROS 1 Noetic has get Noetic's definitions and MD5 sums (a ROS 1 tool accepts them:
``sensor_msgs/CameraInfo`` has ``D, K, R, P``, not ROS 2's ``d, k, r, p``, which the default ``copy`` would keep
and so give another MD5 sum); the types rosbags' Noetic store lacks, ``tf2_msgs/TFMessage`` and vision_msgs,
are copied from the source definitions (it says "Missing msgtype in destination, copying from source"), which
gives tf2_msgs/TFMessage its ROS 1 MD5 sum too. Messages become ROS 1 serialized (``std_msgs/Header`` gets
``seq`` 0) and transient-local topics (``/tf_static``) latched. stmot's ``custom_data`` (metadata.yaml) survives
in neither format: readers fall back to the ``/camera/camera_info`` stamps for the frame clock.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Literal

Format = Literal["sqlite3", "ros1"]


def rewrite_bag(src: Path, dst: Path, fmt: Format) -> Path:
    """Rewrite the bag ``src`` (a rosbag2 folder or a file rosbags reads) into the new ``dst`` with rosbags-convert.

    ``sqlite3``: ``dst`` becomes a rosbag2 folder (metadata.yaml + ``<dst name>.db3``); ``ros1``: ``dst`` is the
    ROS 1 ``.bag`` file to write (its name must end in ``.bag``). Returns the path to give the stmot tools (the
    folder, or the ``.bag`` file). AssertionError with rosbags-convert's output when it fails.
    """
    src, dst = Path(src), Path(dst)
    if fmt == "ros1" and dst.suffix != ".bag":
        raise ValueError(f"{dst}: a ROS 1 bag's name must end in .bag (rosbags-convert picks the format by it)")
    if fmt not in ("sqlite3", "ros1"):
        raise ValueError(f"format {fmt!r}: expected sqlite3 or ros1")
    if dst.exists():
        raise FileExistsError(f"{dst}: exists")
    dst.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "rosbags.convert", "--src", str(src), "--dst", str(dst)]
    cmd += ["--dst-storage", "sqlite3"] if fmt == "sqlite3" else ["--dst-typestore", "ros1_noetic"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and dst.exists(), \
        f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return dst


def campus_bags(mot15: Path, root: Path) -> dict[str, Path]:
    """TUD-Campus of ``mot15`` converted (``stmot convert``) into ``root/mcap/TUD-Campus``, and rewritten: name ->
    path of ``mcap`` (the original folder), ``mcap-file`` (its .mcap file), ``sqlite3`` (folder),
    ``sqlite3-file`` (its .db3 file), ``ros1`` (.bag file)."""
    from stmot_ros.bags import convert_sequence

    original = convert_sequence(mot15 / "TUD-Campus", root / "mcap").bag
    sqlite = rewrite_bag(original, root / "sqlite3" / "TUD-Campus", "sqlite3")
    ros1 = rewrite_bag(original, root / "ros1" / "TUD-Campus.bag", "ros1")
    return {"mcap": original, "mcap-file": original / "TUD-Campus.mcap", "sqlite3": sqlite,
            "sqlite3-file": sqlite / "TUD-Campus.db3", "ros1": ros1}


def bad_bag_files(folder: Path, ros1_bag: Path) -> dict[str, Path]:
    """Files in ``folder`` that look like bags of the other formats and are not: ``truncated`` (the first half of
    ``ros1_bag``), ``not_db`` (a text file named ``.db3``) and ``other`` (a file of no bag format)."""
    files = {"truncated": folder / "truncated.bag", "not_db": folder / "notes.db3", "other": folder / "notes.txt"}
    data = ros1_bag.read_bytes()
    files["truncated"].write_bytes(data[: len(data) // 2])
    files["not_db"].write_text("this is not an SQLite database\n")
    files["other"].write_text("x")
    return files


# -- damaged MCAP files (the integrity, info, export and reindex tests) ------------------------------------------
def flip_bytes(file: Path, at: int | None = None, count: int = 64) -> int:
    """Invert ``count`` bytes of ``file`` from offset ``at`` (default: the middle of the file); returns ``at``."""
    data = bytearray(file.read_bytes())
    at = len(data) // 2 if at is None else at
    for k in range(at, min(at + count, len(data))):
        data[k] ^= 0xFF
    file.write_bytes(bytes(data))
    return at


def truncate(file: Path, fraction: float = 0.5) -> int:
    """Cut ``file`` to ``fraction`` of its size (a copy or a write that stopped); returns the new size."""
    data = file.read_bytes()
    size = int(len(data) * fraction)
    file.write_bytes(data[:size])
    return size


def corrupt_summary_length(file: Path) -> int:
    """Set the length field of the first record of ``file``'s summary section to 2**63 (what made the mcap
    reader allocate until MemoryError); returns the summary's offset."""
    import struct

    data = bytearray(file.read_bytes())
    footer_at = len(data) - 8 - 29
    (summary_start,) = struct.unpack_from("<Q", data, footer_at + 9)
    assert summary_start, f"{file} has no summary section"
    struct.pack_into("<Q", data, summary_start + 1, 2**63)
    file.write_bytes(bytes(data))
    return summary_start
