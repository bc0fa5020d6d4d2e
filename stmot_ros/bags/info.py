"""``stmot info``: what ``ros2 bag info`` (Jazzy) prints.

A rosbag2 folder is summarized from its ``metadata.yaml`` (a file inside the folder stands for it); a lone
``.mcap`` or ``.db3`` file and a ROS 1 ``.bag`` file from their own index, read with rosbags (storage id
``mcap``, ``sqlite3`` or ``rosbag1``; a ROS 1 bag's serialization format is ``ros1``; type names as rosbags
gives them, e.g. ``sensor_msgs/msg/Image``). :func:`locate_bag` tells which of these a path is.

Every MCAP file's summary section is read too (:func:`stmot_ros.bags.integrity.read_summary`, its CRC
checked): an empty, truncated (no footer) or corrupted file is a :class:`~stmot_ros.bags.integrity.Damage`
naming the file and byte offset. The message counts, start and duration shown are the file's statistics;
:attr:`BagInfo.notes` says when they differ from ``metadata.yaml``, when a file has no summary (counts from
``metadata.yaml`` then), and when the recording is marked incomplete. Reading every record is ``stmot info
--check`` (:mod:`stmot_ros.bags.check`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from stmot_ros.bags.errors import BagError

FORMATS = "a rosbag2 folder (metadata.yaml with .mcap or .db3 files), a .mcap or .db3 file, or a ROS 1 .bag file"
STORAGE_NAMES = {"rosbag2": "a rosbag2 bag", "mcap": "an MCAP file", "sqlite3": "a SQLite 3 file",
                 "rosbag1": "a ROS 1 bag"}

_INDENT = " " * 19


@dataclass(frozen=True)
class TopicSummary:
    name: str
    msgtype: str
    count: int
    serialization_format: str


@dataclass(frozen=True)
class BagInfo:
    """A bag's summary: data files, their total size (bytes), storage, distro, start and duration (ns)."""

    path: Path
    files: tuple[str, ...]
    size_bytes: int
    storage_id: str
    ros_distro: str
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicSummary, ...]
    custom_data: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def end_ns(self) -> int:
        return self.start_ns + self.duration_ns

    def format(self) -> str:
        """The text ``ros2 bag info`` prints (local time, as it does; topics sorted by name)."""
        lines = ["", "Files:             " + (f"\n{_INDENT}".join(self.files))]
        lines += [f"Bag size:          {_size(self.size_bytes)}",
                  f"Storage id:        {self.storage_id}",
                  f"ROS Distro:        {self.ros_distro or 'unknown'}",
                  f"Duration:          {_seconds(self.duration_ns)}s",
                  f"Start:             {_time_point(self.start_ns)}",
                  f"End:               {_time_point(self.end_ns)}",
                  f"Messages:          {self.message_count}"]
        topics = [f"Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | Serialization Format: "
                  f"{t.serialization_format}" for t in sorted(self.topics, key=lambda t: t.name)]
        lines.append("Topic information: " + f"\n{_INDENT}".join(topics))
        lines += ["Service:           0", "Service information: "]
        return "\n".join(lines) + "\n"


def _seconds(ns: int) -> str:
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def _time_point(ns: int) -> str:
    t = time.localtime(ns // 1_000_000_000)
    return f"{time.strftime('%b %e %Y %H:%M:%S', t)}.{ns % 1_000_000_000:09d} ({_seconds(ns)})"


def _size(n: int) -> str:
    size, unit = float(n), 0
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    while size >= 1024 and unit < 4:
        size /= 1024
        unit += 1
    return f"{size:.0f} {units[unit]}" if unit == 0 else f"{size:.1f} {units[unit]}"


@dataclass(frozen=True)
class BagLocation:
    """What a bag path designates: ``path`` to open (the folder of a rosbag2 bag, else the file) and
    ``format``: ``rosbag2`` (folder with metadata.yaml), ``mcap`` or ``sqlite3`` (a lone file), ``rosbag1``."""

    path: Path
    format: str


def locate_bag(path: Path | str) -> BagLocation:
    """The :class:`BagLocation` of ``path``; a file inside a rosbag2 folder stands for the folder. BagError
    naming ``path`` when it is missing or of none of the formats."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: not found")
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml); expected {FORMATS}")
        return BagLocation(path, "rosbag2")
    if path.suffix == ".bag":
        return BagLocation(path, "rosbag1")
    if (path.parent / "metadata.yaml").is_file():
        return BagLocation(path.parent, "rosbag2")
    if path.suffix in (".mcap", ".db3"):
        return BagLocation(path, "mcap" if path.suffix == ".mcap" else "sqlite3")
    raise BagError(f"{path}: not a bag; expected {FORMATS}")


def bag_info(path: Path | str) -> BagInfo:
    """The summary of the bag ``path`` (any format of :func:`locate_bag`); BagError names the bag and the
    missing or malformed field, or why the file cannot be read."""
    loc = locate_bag(path)
    if loc.format == "rosbag2":
        info = _metadata_info(loc.path)
        if info.storage_id == "mcap":
            info = _with_mcap_summaries(info)
    else:
        if loc.format == "mcap":
            from stmot_ros.bags.integrity import read_summary
            read_summary(loc.path)  # Damage for an empty, truncated or corrupted file
        info = _index_info(Path(path), loc)
    if info.custom_data.get("stmot.complete") == "false":
        reason = info.custom_data.get("stmot.incomplete_reason", "no reason given")
        info = replace(info, notes=(*info.notes, f"{info.path}: an incomplete recording ({reason})"))
    return info


def _with_mcap_summaries(info: BagInfo) -> BagInfo:
    """``info`` (from metadata.yaml) with the counts, start and duration of its MCAP files' statistics."""
    from stmot_ros.bags.integrity import read_summary

    notes = list(info.notes)
    counts: dict[str, int] = {}
    starts, ends, total = [], [], 0
    for name in info.files:
        file = info.path / name
        summary = read_summary(file)
        if summary is None or summary.statistics is None:
            notes.append(f"{file}: no summary section (statistics); the counts are metadata.yaml's (`stmot info "
                         f"--check` reads every record)")
            return replace(info, notes=tuple(notes))
        for topic, n in summary.counts().items():
            counts[topic] = counts.get(topic, 0) + n
        stats = summary.statistics
        total += stats.message_count
        if stats.message_count:
            starts.append(stats.message_start_time)
            ends.append(stats.message_end_time)
    yaml_counts = {t.name: t.count for t in info.topics}
    if yaml_counts != {**{t: 0 for t in yaml_counts}, **counts} or total != info.message_count:
        notes.append(f"{info.path}: metadata.yaml says {info.message_count} messages "
                     f"({', '.join(f'{k} {v}' for k, v in sorted(yaml_counts.items()))}) but the MCAP summary "
                     f"{total}; the counts shown are the file's")
    topics = tuple(replace(t, count=counts.get(t.name, 0)) for t in info.topics)
    start = min(starts) if starts else 0
    return replace(info, topics=topics, message_count=total, start_ns=start,
                   duration_ns=max(ends) - start if ends else 0, notes=tuple(notes))


def _index_info(given: Path, loc: BagLocation) -> BagInfo:
    """The summary of a lone .mcap / .db3 file or a ROS 1 bag, from its index (rosbags)."""
    from rosbags.rosbag1 import Reader as Reader1
    from rosbags.rosbag2 import Reader as Reader2

    try:
        reader: Any = Reader1(loc.path) if loc.format == "rosbag1" else Reader2(loc.path)
        reader.open()
    except Exception as e:  # rosbags' ReaderError, OSError, struct.error ... for a damaged or foreign file
        raise BagError(f"{given}: cannot read {STORAGE_NAMES[loc.format]}: {e}") from e
    try:
        by_topic: dict[str, list[Any]] = {}
        for c in reader.connections:
            by_topic.setdefault(c.topic, []).append(c)
        topics = tuple(
            TopicSummary(name, ", ".join(sorted({c.msgtype for c in conns})), sum(c.msgcount for c in conns),
                         ", ".join(sorted({getattr(c.ext, "serialization_format", "ros1") for c in conns})))
            for name, conns in by_topic.items())
        count = int(reader.message_count)
        start = int(reader.start_time) if count else 0
        duration = int(reader.duration) - 1 if count else 0  # rosbags: end = last + 1; rosbag2: last - first
        distro = "" if loc.format == "rosbag1" else str(reader.ros_distro or "")
        custom = getattr(getattr(reader, "storage", None), "metadata", None)
        custom_data = {str(k): str(v) for k, v in (getattr(custom, "custom", None) or {}).items()}
    finally:
        reader.close()
    return BagInfo(given, (loc.path.name,), loc.path.stat().st_size, loc.format, distro, start, duration, count,
                   topics, custom_data)


def _metadata_info(path: Path) -> BagInfo:
    """Read ``path/metadata.yaml``; BagError names the bag and the missing or malformed field."""
    meta_file = path / "metadata.yaml"
    try:
        doc = yaml.load(meta_file.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        meta: dict[str, Any] = doc["rosbag2_bagfile_information"]
        files = tuple(str(f) for f in meta["relative_file_paths"])
        topics = tuple(TopicSummary(str(t["topic_metadata"]["name"]), str(t["topic_metadata"]["type"]),
                                    int(t["message_count"]), str(t["topic_metadata"]["serialization_format"]))
                       for t in meta["topics_with_message_count"])
        info = BagInfo(path, files, sum((path / f).stat().st_size for f in files if (path / f).is_file()),
                       str(meta["storage_identifier"]), str(meta.get("ros_distro") or ""),
                       int(meta["starting_time"]["nanoseconds_since_epoch"]), int(meta["duration"]["nanoseconds"]),
                       int(meta["message_count"]), topics,
                       {str(k): str(v) for k, v in (meta.get("custom_data") or {}).items()})
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise BagError(f"{meta_file}: cannot read: {e}") from e
    except (KeyError, TypeError, ValueError) as e:
        raise BagError(f"{meta_file}: missing or malformed field {e}") from e
    missing = [f for f in files if not (path / f).is_file()]
    if missing:
        raise BagError(f"{path}: data file(s) {', '.join(missing)} listed in metadata.yaml are missing")
    return info
