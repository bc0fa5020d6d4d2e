"""The played side of a bag: which topics, their types, QoS and output names, read with rosbags.

Three formats are played (:func:`open_reader`): a rosbag2 bag (a folder with ``metadata.yaml`` and ``.mcap`` or
``.db3`` files; a file inside it stands for the folder), a lone ``.mcap`` or ``.db3`` file, and a ROS 1 ``.bag``
file. rosbag2 messages must be CDR and are played as they are. ROS 1 messages are converted to CDR of the ROS 2
types they map to, as ``rosbags-convert --src X.bag --dst DIR`` converts them: type names as rosbags gives them
(``sensor_msgs/msg/Image``; ``tf/tfMessage`` becomes ``tf2_msgs/msg/TFMessage``), ``std_msgs/Header`` without
``seq``, bytes from ``Typestore.ros1_to_cdr``. A type whose ROS 1 definition does not serialize like the
project's ROS 2 one (ROS 2 Jazzy + vision_msgs 4.x: e.g. ``visualization_msgs/Marker``, which gained fields) is
migrated field by field instead (rosbags' ``--dst-typestore`` migration: added fields get their defaults, fields
ROS 2 lacks are dropped), with a warning. ROS 1 topics get the QoS that ros1_bridge gives them: reliable,
volatile, keep last 10; latched topics transient local (keeping one message per latched publisher).
MCAP files are checked: their summary sections are read when the bag is opened
(:func:`stmot_ros.bags.integrity.read_summary`), rosbags checks each chunk's CRC as it reads it, and a failure
is located by a scan (:func:`~stmot_ros.bags.integrity.damage_behind`), so a truncated or corrupted file stops
the replay with one line naming the file and the byte offset instead of playing wrong bytes. Errors name the bag and the
topic. :func:`recording_metadata` is what a recording made while playing a bag
carries of it (its frame clock and sequence, for ``stmot export``).
"""
from __future__ import annotations

from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader

from msg_adapters.typestore import ros2_name, ros2_view, typestore, wire_difference
from stmot_ros.bags.errors import BagError
from stmot_ros.errors import StmotError
from stmot_ros.bags.info import STORAGE_NAMES, locate_bag
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import has_header, message_class
from stmot_ros.replay.notices import say
from stmot_ros.replay.qos import DEFAULT_DEPTH, playback_qos

_INFINITE = QosTime(9223372036, 854775807)  # rosbag2's spelling of "not set"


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


def locate(bag: Path) -> tuple[Path, str]:
    """(the path to open, its format: ``rosbag2`` folder, ``mcap`` or ``sqlite3`` file, ``rosbag1`` file) of
    ``bag``, as :func:`stmot_ros.bags.info.locate_bag` finds them; ReplayError naming ``bag`` otherwise."""
    try:
        loc = locate_bag(bag)
    except BagError as exc:
        raise ReplayError(f"bag {exc}") from None
    return loc.path, loc.format


def _ros1_qos(latched: bool, depth: int) -> Qos:
    """The offered QoS of a ROS 1 connection as ros1_bridge publishes it (see the module doc)."""
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE, _INFINITE, _INFINITE,
               QosLiveliness.AUTOMATIC, _INFINITE, False)


class BagSource:
    """An open bag of any format, with the interface of a rosbags rosbag2 ``Reader`` that the player uses:
    ``connections`` (ROS 2 type names; ``ext.offered_qos_profiles``), ``messages(connections, start, stop)``
    yielding (connection, log time in ns, CDR bytes), ``start_time``, ``end_time`` (ns after the last message),
    ``duration``, ``message_count``, ``close()``. ``format`` is ``rosbag2``, ``mcap``, ``sqlite3`` or
    ``rosbag1``; ``migrated`` maps each ROS 1 type that is migrated field by field to how it differs."""

    def __init__(self, bag: Path, path: Path, fmt: str) -> None:
        self.bag = bag
        self.path = path
        self.format = fmt
        self.connections: list[Connection] = []
        self.migrated: dict[str, str] = {}
        self._reader: Any = None
        self._source: dict[int, Connection] = {}   # connection id -> the underlying reader's connection
        self._mine: dict[int, Connection] = {}     # the underlying connection id -> ours
        self._convert: dict[int, Callable[[Any], Any]] = {}  # connection id -> ROS 1 bytes to CDR
        self._mcap: list[Path] = []  # the MCAP files, read with their CRCs checked
        self._open = False

    def open(self) -> None:
        from stmot_ros.bags.info import BagLocation
        from stmot_ros.bags.integrity import read_summary
        from stmot_ros.bags.reader import mcap_files

        self._mcap = mcap_files(BagLocation(self.path, self.format))
        for file in self._mcap:
            read_summary(file)  # a Damage naming the file and offset, before rosbags reads it
        self._reader = AnyReader([self.path]) if self.format == "rosbag1" else Reader(self.path)
        self._reader.open()
        self._open = True
        if self.format == "rosbag1":
            self._adapt_ros1()
        else:
            self.connections = list(self._reader.connections)
            if other := sorted({f"{c.topic} ({c.ext.serialization_format})" for c in self.connections
                                if getattr(c.ext, "serialization_format", "cdr") != "cdr"}):
                raise ValueError(f"messages not serialized as CDR on {', '.join(other)}")
            self._source = {c.id: c for c in self.connections}
            self._mine = dict(self._source)

    def _adapt_ros1(self) -> None:
        ros1 = self._reader.typestore
        view, project = ros2_view(ros1), typestore()
        cache: dict[str, object] = {}   # rosbags' migration plans and default messages, for this bag
        latched = {}
        for c in self._reader.connections:
            if getattr(c.ext, "latching", 0):
                latched[c.topic] = latched.get(c.topic, 0) + 1
        converters: dict[str, Callable[[Any], Any]] = {}
        for c in self._reader.connections:
            name = ros2_name(c.msgtype)
            if c.msgtype not in converters:
                diff = wire_difference(view, project, name) if name in project.fielddefs else None
                if diff is None:
                    converters[c.msgtype] = partial(view.ros1_to_cdr, typename=name)
                else:
                    from rosbags.convert.converter import migrate_bytes
                    converters[c.msgtype] = partial(migrate_bytes, ros1, project, c.msgtype, name, cache,
                                                    src_is2=False, dst_is2=True)
                    self.migrated[name] = diff
            is_latched = bool(getattr(c.ext, "latching", 0))
            qos = _ros1_qos(is_latched, latched[c.topic] if is_latched else DEFAULT_DEPTH)
            mine = Connection(c.id, c.topic, name, c.msgdef, "", c.msgcount, ConnectionExtRosbag2("cdr", [qos]), self)
            self.connections.append(mine)
            self._source[c.id] = c
            self._mine[c.id] = mine
            self._convert[c.id] = converters[c.msgtype]

    def close(self) -> None:
        if self._open:
            self._open = False
            self._reader.close()

    @property
    def start_time(self) -> int:
        return int(self._reader.start_time)

    @property
    def end_time(self) -> int:
        return int(self._reader.end_time)

    @property
    def duration(self) -> int:
        return int(self._reader.duration)

    @property
    def message_count(self) -> int:
        return int(self._reader.message_count)

    def messages(self, connections: Collection[Connection] = (), start: int | None = None,
                 stop: int | None = None) -> Iterator[tuple[Connection, int, Any]]:
        """(connection, log time in ns, CDR bytes) of the messages of ``connections`` (all when empty) from
        ``start`` to before ``stop`` (ns), in log-time order; ReplayError naming the bag (and topic)."""
        try:
            source = [self._source[c.id] for c in connections or self.connections]
        except KeyError as exc:
            raise ReplayError(f"bag {self.bag}: connection {exc} is not one of this bag's") from None
        if not source:
            return
        try:
            for sconn, t_ns, raw in self._reader.messages(connections=source, start=start, stop=stop):
                conn = self._mine[sconn.id]
                convert = self._convert.get(conn.id)
                if convert is not None:
                    try:
                        raw = bytes(convert(raw))
                    except Exception as exc:  # rosbags' SerdeError, struct.error ... for a malformed message
                        raise ReplayError(f"bag {self.bag}, topic {conn.topic}: the {conn.msgtype} message at "
                                          f"log time {t_ns} ns cannot be converted from ROS 1 to CDR: {exc}") \
                            from None
                yield conn, t_ns, raw
        except ReplayError:
            raise
        except Exception as exc:  # a damaged chunk, a truncated file ...
            if self._mcap:
                from stmot_ros.bags.integrity import damage_behind
                raise ReplayError(f"bag {self.bag}: cannot be read: {damage_behind(self._mcap, exc)}") from None
            raise ReplayError(f"bag {self.bag}: cannot be read: {exc}") from exc


def open_reader(bag: Path) -> BagSource:
    """An open :class:`BagSource` of ``bag`` (any format of :func:`locate`); ReplayError naming the bag when it
    is missing, not a bag, or unreadable."""
    bag = Path(bag)
    path, fmt = locate(bag)
    reader = BagSource(bag, path, fmt)
    try:
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, AnyReaderError, KeyError, OSError ... for a bad bag
        try:
            reader.close()
        except Exception:  # half open: rosbags released what it had opened
            pass
        raise ReplayError(f"bag {bag}: cannot be read as {STORAGE_NAMES[fmt]}: {exc}") from exc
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


def played_topics(reader: BagSource | Reader, bag: Path, topics: Sequence[str], remap: Mapping[str, str], *,
                  skip_unknown_types: bool = False, skipped: dict[str, str] | None = None) -> list[PlayedTopic]:
    """The topics to play (all, or ``topics``), with remaps applied; errors for unknown topics and types.

    With ``skip_unknown_types``, a topic whose type has no installed Python message package is left out
    instead (``skipped`` receives topic -> reason), as ``ros2 bag play`` ignores such topics.
    """
    by_topic: dict[str, list[Connection]] = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    result = []
    for name in _selected(by_topic, topics, remap, bag):
        try:
            result.append(_played_topic(reader, bag, name, by_topic[name], remap.get(name, name)))
        except _UnknownType as exc:
            if not skip_unknown_types:
                raise ReplayError(f"{exc}; leave the topic out with --topics, or pass --skip-unknown-types") \
                    from None
            if skipped is not None:
                skipped[name] = str(exc)
    if not result:
        raise ReplayError(f"bag {bag}: no topic left to play")
    outs = [t.out for t in result]
    if dup := sorted({o for o in outs if outs.count(o) > 1}):
        raise ReplayError(f"bag {bag}: several played topics would be published as {', '.join(dup)}")
    return result


def _selected(by_topic: Mapping[str, list[Connection]], topics: Sequence[str], remap: Mapping[str, str],
              bag: Path) -> list[str]:
    """The bag topics to play: ``topics`` (each once) or all; errors for topics and remaps the bag lacks."""
    wanted = list(dict.fromkeys(topics)) if topics else list(by_topic)
    if missing := [t for t in wanted if t not in by_topic]:
        raise ReplayError(f"bag {bag}: no topic {', '.join(missing)} (the bag has {', '.join(sorted(by_topic))})")
    if unknown := [t for t in remap if t not in wanted]:
        raise ReplayError(f"bag {bag}: --remap of {', '.join(unknown)}, which is not a played topic "
                          f"(played: {', '.join(wanted)})")
    return wanted


class _UnknownType(ReplayError):
    """A topic's type has no installed Python message package (``--skip-unknown-types`` leaves it out)."""


def _played_topic(reader: BagSource | Reader, bag: Path, name: str, conns: list[Connection], out: str) -> PlayedTopic:
    """Bag topic ``name`` (its connections ``conns``) as it is played under the name ``out``."""
    types = sorted({c.msgtype for c in conns})
    if len(types) > 1:
        raise ReplayError(f"bag {bag}, topic {name}: several message types {types}")
    try:
        cls = message_class(types[0], where=f"bag {bag}, topic {name}")
    except ReplayError as exc:
        raise _UnknownType(str(exc)) from None
    if why := getattr(reader, "migrated", {}).get(types[0]):
        say(f"warning: bag {bag}, topic {name}: the ROS 1 definition of {types[0]} differs from ROS 2's ({why}); its "
            f"messages are migrated field by field (fields ROS 2 adds get their defaults, fields it lacks are "
            f"dropped)")
    offered = [q for c in conns for q in getattr(c.ext, "offered_qos_profiles", [])]
    count = sum(c.msgcount for c in conns)
    return PlayedTopic(name, out, types[0], cls, playback_qos(name, offered, message_count=count), conns, count,
                       has_header(cls))


def recording_metadata(bag: Path) -> dict[str, str]:
    """The ``custom_data`` of a recording made while playing ``bag``: what ``stmot export`` needs of it, its frame
    clock (from the bag's ``custom_data``, else its camera_info stamps) and sequence name; a warning and the
    rest when the bag does not tell."""
    from stmot_ros.bags.reader import BagReader

    custom = {"stmot.source_bag": str(bag.resolve())}
    try:
        with BagReader(bag) as reader:
            played = reader.custom_data
            clock = reader.frame_clock()
    except StmotError as exc:
        say(f"warning: the recording gets no frame clock (stmot export will need --frame-rate and --start-time): "
            f"{exc}")
        return custom
    custom.update({"stmot.frame_rate": f"{clock.frame_rate:.17g}", "stmot.start_time_ns": str(clock.start_ns),
                   "stmot.sequence": played.get("stmot.sequence", bag.stem if bag.is_file() else bag.name)})
    if "stmot.frames" in played:
        custom["stmot.frames"] = played["stmot.frames"]
    return custom
