"""The played side of a bag: which topics, their types, QoS and output names, read with rosbags.

Only rosbag2 bags are played (a folder with ``metadata.yaml``; giving the ``.mcap`` file inside it works too).
Serialization must be CDR. Errors name the bag and the topic.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.qos import QoSProfile
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader

from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import has_header, message_class
from stmot_ros.replay.qos import playback_qos


@dataclass
class PlayedTopic:
    """One bag topic as it is played: its connections, type, rclpy class, QoS and published name."""

    name: str              # topic in the bag
    out: str               # topic published (after --remap)
    msgtype: str
    cls: Any
    qos: QoSProfile
    connections: list[Connection]
    count: int             # messages in the bag
    header: bool           # first field is a std_msgs/Header


def open_reader(bag: Path) -> Reader:
    """An open rosbags Reader of ``bag``; ReplayError naming the bag when it is missing or unreadable."""
    bag = Path(bag)
    if bag.is_file() and (bag.parent / "metadata.yaml").is_file():
        bag = bag.parent
    if not bag.exists():
        raise ReplayError(f"bag {bag}: not found")
    if not (bag / "metadata.yaml").is_file():
        raise ReplayError(f"bag {bag}: not a rosbag2 bag (no metadata.yaml)")
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, KeyError, OSError ... for a bad bag
        raise ReplayError(f"bag {bag}: cannot be read: {exc}") from exc
    return reader


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` as ``{"/a": "/b"}``."""
    out: dict[str, str] = {}
    for item in items:
        old, sep, new = item.partition(":=")
        if not sep or not old.strip() or not new.strip():
            raise ReplayError(f"--remap {item!r}: expected OLD:=NEW")
        out[old.strip()] = new.strip()
    return out


def played_topics(reader: Reader, bag: Path, topics: Sequence[str], remap: Mapping[str, str], *,
                  skip_unknown_types: bool = False, skipped: dict[str, str] | None = None) -> list[PlayedTopic]:
    """The topics to play (all, or ``topics``), with remaps applied; errors for unknown topics and types.

    With ``skip_unknown_types``, a topic whose type has no installed Python message package is left out
    instead (``skipped`` receives topic -> reason), as ``ros2 bag play`` ignores such topics.
    """
    by_topic: dict[str, list[Connection]] = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    wanted = list(dict.fromkeys(topics)) if topics else list(by_topic)
    if missing := [t for t in wanted if t not in by_topic]:
        raise ReplayError(f"bag {bag}: no topic {', '.join(missing)} (the bag has {', '.join(sorted(by_topic))})")
    if unknown := [t for t in remap if t not in wanted]:
        raise ReplayError(f"bag {bag}: --remap of {', '.join(unknown)}, which is not a played topic "
                          f"(played: {', '.join(wanted)})")
    result = []
    for name in wanted:
        conns = by_topic[name]
        types = sorted({c.msgtype for c in conns})
        if len(types) > 1:
            raise ReplayError(f"bag {bag}, topic {name}: several message types {types}")
        try:
            cls = message_class(types[0], where=f"bag {bag}, topic {name}")
        except ReplayError as exc:
            if not skip_unknown_types:
                raise ReplayError(f"{exc}; leave the topic out with --topics, or pass --skip-unknown-types") \
                    from None
            if skipped is not None:
                skipped[name] = str(exc)
            continue
        offered = [q for c in conns for q in getattr(c.ext, "offered_qos_profiles", [])]
        count = sum(c.msgcount for c in conns)
        result.append(PlayedTopic(name, remap.get(name, name), types[0], cls,
                                  playback_qos(name, offered, message_count=count), conns, count, has_header(cls)))
    if not result:
        raise ReplayError(f"bag {bag}: no topic left to play")
    outs = [t.out for t in result]
    if dup := sorted({o for o in outs if outs.count(o) > 1}):
        raise ReplayError(f"bag {bag}: several played topics would be published as {', '.join(dup)}")
    return result
