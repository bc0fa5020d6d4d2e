"""``BagReader``: a bag read with rosbags, and the frame clock that maps stamps back to 1-based MOTChallenge
frame numbers.

A bag is a rosbag2 folder (MCAP or SQLite 3, any recorder; a file inside it stands for the folder), a lone
``.mcap`` or ``.db3`` file, or a ROS 1 ``.bag`` file (see :func:`stmot_ros.bags.info.locate_bag`). Messages are
deserialized with the definitions embedded in the bag (rosbags' AnyReader checks them against their RIHS01
hashes, or a ROS 1 bag's MD5 sums); a bag without embedded definitions falls back to ROS 2 Jazzy's types plus
vision_msgs. A ROS 1 message keeps its ROS 1 fields (``header.seq`` too); type names are rosbags' ROS 2 style
(``sensor_msgs/msg/CameraInfo``). Only a rosbag2 folder has ``custom_data``.

MCAP files are checked: opening reads each file's summary section (:func:`stmot_ros.bags.integrity.read_summary`:
empty, truncated or a corrupted summary), and rosbags checks each chunk's CRC as it reads it; any failure while
reading is located by a scan (:func:`~stmot_ros.bags.integrity.damage_behind`), so a damaged file is one
:class:`~stmot_ros.bags.integrity.Damage` line naming the file and the byte offset, never wrong messages.
"""
from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import ReaderError as Reader1Error
from rosbags.rosbag2 import ReaderError as Reader2Error

from msg_adapters.common import header_ns
from msg_adapters.typestore import typestore
from stmot_ros.bags import topics as T
from stmot_ros.bags.errors import BagError
from stmot_ros.bags.info import STORAGE_NAMES, BagLocation, bag_info, locate_bag
from stmot_ros.bags.integrity import damage_behind, read_summary


def mcap_files(loc: BagLocation) -> list[Path]:
    """The MCAP files of a bag (a lone .mcap file, or those a rosbag2 folder's metadata.yaml lists), in
    order; empty for the other storage formats."""
    if loc.format == "mcap":
        return [loc.path]
    if loc.format == "rosbag2":
        info = bag_info(loc.path)
        if info.storage_id == "mcap":
            return [loc.path / f for f in info.files]
    return []


@dataclass(frozen=True)
class FrameClock:
    """Frame k is stamped ``start_ns + (k - 1) * 1e9 / frame_rate``; ``source`` tells where the two came from
    (``custom_data``, ``camera_info``, ``given`` or a mix)."""

    start_ns: int
    frame_rate: float
    source: str

    def frame(self, stamp_ns: int, tolerance: float = 0.25) -> int:
        """``round((stamp - start) * fps) + 1``; ValueError if the stamp is before frame 1 or further than
        ``tolerance`` frames from the grid."""
        pos = (stamp_ns - self.start_ns) * self.frame_rate / 1e9
        k = round(pos)
        if abs(pos - k) > tolerance:
            raise ValueError(f"stamp {stamp_ns} ns is {pos:.3f} frames after the start, not on the frame grid "
                             f"(start {self.start_ns} ns, {self.frame_rate:g} Hz, {self.source})")
        if k < 0:
            raise ValueError(f"stamp {stamp_ns} ns is before frame 1 (start {self.start_ns} ns, {self.source})")
        return int(k) + 1


class BagReader:
    """Context manager over one bag (any format of :func:`~stmot_ros.bags.info.locate_bag`)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self._reader: AnyReader | None = None
        self._custom: dict[str, str] | None = None
        self._location: BagLocation | None = None
        self._mcap: list[Path] = []

    def __enter__(self) -> BagReader:
        loc = locate_bag(self.path)
        self._mcap = mcap_files(loc)
        for file in self._mcap:
            read_summary(file)  # Damage naming the file and offset, before rosbags reads it
        try:
            reader = AnyReader([loc.path], default_typestore=typestore())
            reader.open()
        except Exception as e:  # rosbags' AnyReaderError, OSError, KeyError ... for a damaged or foreign file
            raise BagError(f"{self.path}: cannot read {STORAGE_NAMES[loc.format]}: {e}") from e
        self._reader, self._location = reader, loc
        return self

    @property
    def format(self) -> str:
        """``rosbag2`` (a folder), ``mcap``, ``sqlite3`` (a lone file) or ``rosbag1``."""
        if self._location is None:
            raise BagError(f"{self.path}: bag is not open")
        return self._location.format

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        reader, self._reader = self._reader, None
        if reader is not None:
            reader.close()

    @property
    def reader(self) -> AnyReader:
        if self._reader is None:
            raise BagError(f"{self.path}: bag is not open")
        return self._reader

    @property
    def topics(self) -> dict[str, tuple[str, int]]:
        """topic -> (message type, message count)."""
        return {name: (info.msgtype or "", info.msgcount) for name, info in self.reader.topics.items()}

    @property
    def custom_data(self) -> dict[str, str]:
        """``custom_data`` of metadata.yaml (empty if none, and for a lone file or a ROS 1 bag)."""
        if self._custom is None:
            loc = self._location
            self._custom = bag_info(loc.path).custom_data if loc is not None and loc.format == "rosbag2" else {}
        return dict(self._custom)

    def messages(self, topic: str) -> Iterator[tuple[int, Any]]:
        """(bag log time in ns, deserialized message) of every message on ``topic``, in log-time order."""
        conns = [c for c in self.reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f"{self.path}: no topic {topic} (topics: {', '.join(sorted(self.topics)) or 'none'})")
        if self._mcap:
            try:
                for conn, stamp, raw in self.reader.messages(connections=conns):
                    yield stamp, self.reader.deserialize(raw, conn.msgtype)
            except AnyReaderError as e:
                raise BagError(f"{self.path}: {topic}: cannot decode message: {e}") from e
            except Exception as e:  # noqa: BLE001 - a bad chunk CRC, a struct error, a MemoryError of a bad length
                raise damage_behind(self._mcap, e) from None
            return
        try:
            for conn, stamp, raw in self.reader.messages(connections=conns):
                yield stamp, self.reader.deserialize(raw, conn.msgtype)
        except AnyReaderError as e:
            raise BagError(f"{self.path}: {topic}: cannot decode message: {e}") from e
        except (Reader1Error, Reader2Error, OSError) as e:  # a damaged chunk, a truncated file
            raise BagError(f"{self.path}: {topic}: cannot read messages: {e}") from e

    def frame_clock(self, *, frame_rate: float | None = None, start_ns: int | None = None) -> FrameClock:
        """The clock of the bag's frames. Given values win; missing ones come from ``custom_data``
        (``stmot.frame_rate``, ``stmot.start_time_ns``, written by ``stmot convert``) or else from the
        ``/camera/camera_info`` header stamps (start = the first, rate = 1 / the median step)."""
        sources = []
        if frame_rate is not None or start_ns is not None:
            sources.append("given")
        custom = self.custom_data
        if frame_rate is None and "stmot.frame_rate" in custom:
            frame_rate = _number(custom["stmot.frame_rate"], "stmot.frame_rate", self.path)
            sources.append("custom_data")
        if start_ns is None and "stmot.start_time_ns" in custom:
            start_ns = int(_number(custom["stmot.start_time_ns"], "stmot.start_time_ns", self.path))
            if "custom_data" not in sources:
                sources.append("custom_data")
        if frame_rate is None or start_ns is None:
            if T.CAMERA_INFO not in self.topics:
                raise BagError(f"{self.path}: cannot tell the frame rate and start: no stmot custom_data and no "
                               f"{T.CAMERA_INFO}; give them (--frame-rate, --start-time)")
            stamps = np.unique(np.array([header_ns(m) for _, m in self.messages(T.CAMERA_INFO)], dtype=np.int64))
            if start_ns is None:
                start_ns = int(stamps[0])
            if frame_rate is None:
                if len(stamps) < 2:
                    raise BagError(f"{self.path}: one {T.CAMERA_INFO} stamp is not enough for a frame rate; "
                                   "give --frame-rate")
                frame_rate = 1e9 / float(np.median(np.diff(stamps)))
            sources.append("camera_info")
        if not (math.isfinite(frame_rate) and frame_rate > 0):
            raise BagError(f"{self.path}: frame rate {frame_rate!r} must be positive")
        return FrameClock(int(start_ns), float(frame_rate), "+".join(sources))


def _number(text: str, key: str, path: Path) -> float:
    try:
        return float(text)
    except ValueError:
        raise BagError(f"{path}: custom_data {key}={text!r} is not a number") from None
