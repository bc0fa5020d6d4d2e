"""``stmot info``: what ``ros2 bag info`` (Jazzy) prints, read from the bag's ``metadata.yaml``."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from stmot_ros.bags.errors import BagError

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


def bag_info(path: Path | str) -> BagInfo:
    """Read ``path/metadata.yaml``; BagError names the bag and the missing or malformed field."""
    path = Path(path)
    meta_file = path / "metadata.yaml"
    if not meta_file.is_file():
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml)")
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
