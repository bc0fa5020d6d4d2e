"""``Recorder``: what ``ros2 bag record`` does for a few topics, into a rosbag2 bag (metadata version 9, MCAP).

    with Recorder(Path("out/tracks_bag"), ["/tracks"], node=node) as rec:
        ...                       # the messages published on /tracks meanwhile are written to the bag
    print(rec.report.counts)

* **Types and QoS.** On entering, each topic's type and offered QoS are taken from the publishers that the
  graph shows for it (waiting up to ``discovery_timeout`` for one to appear), or the type from ``types``. The
  subscription is reliable / transient local only when every discovered publisher is (as ``ros2 bag record``
  adapts), keep last ``depth``. The bag's metadata records the type, its RIHS01 hash and the offered QoS
  profiles; the MCAP file embeds the message definitions from ``msg_adapters.typestore.typestore()`` (ROS 2
  Jazzy + vision_msgs), so a type that typestore does not know cannot be recorded (clear error).
* **Bytes.** Subscriptions are ``raw=True``: the serialized CDR bytes from the wire go straight into the writer.
* **Log time.** ``log_time="receive"`` (default, as rosbag2): the time the message was received, from the
  middleware's reception timestamp (ns since the epoch, system clock). ``log_time="header"``: the message's
  header stamp, which lines the recording up with the played bag's stamps (for a type without a header the
  receive time is used). The choice is stored in the bag's ``custom_data`` (``stmot.log_time``), beside the
  caller's ``custom_data`` (the player's: the played bag's frame clock and sequence).
* **Always a valid bag.** The bag is written under a temporary name beside the target,
  ``.NAME.partial-XXXXXXXX/NAME``, and renamed to ``NAME`` when it is closed: at the end of the ``with`` block
  however it ends (an exception, ``KeyboardInterrupt`` after SIGINT, SIGTERM handled by the caller), so a
  recording cut short is still a complete, readable bag. Only a hard kill leaves the hidden partial folder.
  An existing target is never replaced unless ``overwrite=True``, and then only if it is a bag (it holds
  ``metadata.yaml``) or an empty folder.
* **Spinning.** The recorder spins ``node`` in a background thread unless an executor already spins it; with
  ``node=None`` it starts a ROS context and node of its own (see :class:`~stmot_ros.replay.session.RosSession`).
"""
from __future__ import annotations

import secrets
import shutil
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from rclpy.node import Node
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError

from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import has_header, header_stamp, message_class, stamp_ns
from stmot_ros.replay.qos import recorded_qos, subscription_qos
from stmot_ros.replay.session import RosSession

LogTime = Literal["receive", "header"]
POLL = 0.02  # seconds between graph polls while waiting for publishers / matches


@dataclass
class RecordReport:
    """What a recording wrote: message counts per topic, types, the log-time choice and the time span (s)."""

    path: Path
    counts: dict[str, int]
    types: dict[str, str]
    log_time: str
    first_ns: int | None = None
    last_ns: int | None = None
    interrupted: bool = False

    @property
    def duration(self) -> float:
        """Seconds between the first and the last log time (0 for fewer than two messages)."""
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9

    def to_json(self) -> dict[str, Any]:
        return {"path": str(self.path), "counts": dict(self.counts), "types": dict(self.types),
                "log_time": self.log_time, "duration_s": self.duration}


def check_target(out: Path, overwrite: bool) -> None:
    """Raise unless ``out`` may be written: absent, or (with ``overwrite``) a bag folder or an empty folder."""
    if not out.exists():
        if not out.parent.is_dir():
            raise ReplayError(f"record: folder {out.parent} of the output bag {out} does not exist")
        return
    if not overwrite:
        raise ReplayError(f"record: {out} exists already; pass --overwrite (overwrite=True) to replace it")
    if out.is_dir() and ((out / "metadata.yaml").is_file() or not any(out.iterdir())):
        return
    raise ReplayError(f"record: {out} exists and is not a rosbag2 bag or an empty folder; not replacing it")


@dataclass
class _Topic:
    name: str
    msgtype: str
    cls: Any
    header: bool
    connection: Any = None
    subscription: Any = None
    publishers: int = 0
    count: int = 0


class Recorder:
    """Records ``topics`` into the MCAP bag ``out`` while open (a context manager; see the module doc)."""

    def __init__(self, out: Path | str, topics: Sequence[str], node: Node | None = None, *,
                 overwrite: bool = False, log_time: LogTime = "receive", depth: int = 100,
                 discovery_timeout: float = 30.0, types: Mapping[str, str] | None = None,
                 shm_profile: bool = True, custom_data: Mapping[str, str] | None = None) -> None:
        from msg_adapters.typestore import typestore

        if log_time not in ("receive", "header"):
            raise ReplayError(f"record: log time {log_time!r} is not 'receive' or 'header'")
        if not topics:
            raise ReplayError("record: no topics to record")
        if depth < 1:
            raise ReplayError(f"record: history depth {depth} must be >= 1")
        self.out = Path(out)
        self.topics = list(dict.fromkeys(topics))
        self.log_time: LogTime = log_time
        self.depth = depth
        self.discovery_timeout = discovery_timeout
        self.overwrite = overwrite
        self._types = dict(types or {})
        self._custom = {**(custom_data or {}), "stmot.log_time": log_time}
        self._store = typestore()
        self._session = RosSession(node, name="stmot_recorder", shm_profile=shm_profile)
        self._lock = threading.Lock()
        self._writer: Writer | None = None
        self._tmp_root: Path | None = None
        self._topics: dict[str, _Topic] = {}
        self._first: int | None = None
        self._last: int | None = None
        self._last_rx = time.monotonic()
        self.report: RecordReport | None = None
        self.interrupted = False

    # -- life cycle --------------------------------------------------------------------------------------
    def __enter__(self) -> Recorder:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self.interrupted = True
        self.close()

    def open(self) -> None:
        """Open the bag under its temporary name, subscribe to every topic and wait until they are matched."""
        check_target(self.out, self.overwrite)
        self._tmp_root = self.out.parent / f".{self.out.name}.partial-{secrets.token_hex(4)}"
        self._tmp_root.mkdir()
        try:
            self._writer = Writer(self._tmp_root / self.out.name, version=9, storage_plugin=StoragePlugin.MCAP)
            for key, value in self._custom.items():
                self._writer.set_custom_data(key, value)
            self._writer.open()
            self._session.__enter__()
            self._subscribe_all()
        except BaseException:
            self.close(discard=True)
            raise

    @property
    def node(self) -> Node:
        assert self._session.node is not None
        return self._session.node

    def _discover(self, topic: str, deadline: float) -> list[Any]:
        from stmot_ros.replay.notices import WaitNotice

        notice = WaitNotice(f"a publisher of {topic} to record (on ROS_DOMAIN_ID "
                            f"{self.node.context.get_domain_id()})")
        while True:
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos or time.monotonic() >= deadline:
                return infos
            notice.tick()
            time.sleep(POLL)

    def _subscribe_all(self) -> None:
        deadline = time.monotonic() + self.discovery_timeout
        for name in self.topics:
            self._topics[name] = self._subscribe(name, deadline)
        for t in self._topics.values():  # every discovered publisher matched before the caller goes on
            while t.subscription.get_publisher_count() < t.publishers:
                if time.monotonic() >= deadline:
                    raise ReplayError(f"record: topic {t.name}: {t.subscription.get_publisher_count()} of "
                                      f"{t.publishers} publishers matched within {self.discovery_timeout:.1f} s "
                                      f"(incompatible QoS?)")
                time.sleep(POLL)

    def _subscribe(self, name: str, deadline: float) -> _Topic:
        """The bag connection and the raw subscription of topic ``name``, with the type and QoS its publishers
        announce (waiting for one until ``deadline`` unless its type is given)."""
        infos = self._discover(name, deadline) if name not in self._types else \
            self.node.get_publishers_info_by_topic(name)
        msgtype = self._types.get(name) or (infos[0].topic_type if infos else None)
        if msgtype is None:
            raise ReplayError(f"record: no publisher of topic {name} appeared within {self.discovery_timeout:.1f} s, "
                              f"so its type is unknown (give it with types={{'{name}': 'pkg/msg/Type'}})")
        if other := sorted({i.topic_type for i in infos} - {msgtype}):
            raise ReplayError(f"record: topic {name} has publishers of types {[msgtype, *other]}")
        if msgtype not in self._store.fielddefs:
            raise ReplayError(f"record: topic {name}: type {msgtype} is not in the project typestore "
                              f"(msg_adapters.typestore), so its schema cannot be embedded in the bag")
        cls = message_class(msgtype, where=f"record: topic {name}")
        t = _Topic(name, msgtype, cls, has_header(cls), publishers=len(infos))
        offered = [i.qos_profile for i in infos]
        t.connection = self._writer.add_connection(
            name, msgtype, typestore=self._store, serialization_format="cdr",
            offered_qos_profiles=[recorded_qos(q) for q in offered])
        t.subscription = self.node.create_subscription(
            cls, name, self._callback(t), subscription_qos(offered, self.depth), raw=True)
        return t

    def _callback(self, t: _Topic) -> Any:
        use_header = self.log_time == "header" and t.header

        def on_message(raw: bytes, info: dict[str, Any]) -> None:
            ts = stamp_ns(header_stamp(raw)) if use_header else int(info["received_timestamp"])
            with self._lock:
                if self._writer is None:  # closed meanwhile
                    return
                self._writer.write(t.connection, ts, raw)
                t.count += 1
                self._first = ts if self._first is None else min(self._first, ts)
                self._last = ts if self._last is None else max(self._last, ts)
                self._last_rx = time.monotonic()

        return on_message

    # -- while recording ---------------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: t.count for name, t in self._topics.items()}

    def idle_for(self) -> float:
        """Seconds since the last message was written (or since the recorder opened)."""
        return time.monotonic() - self._last_rx

    def wait_idle(self, idle: float, timeout: float, stop: threading.Event | None = None) -> None:
        """Return once no message arrived for ``idle`` seconds, or after ``timeout`` s, or when ``stop`` is set."""
        deadline = time.monotonic() + timeout
        while self.idle_for() < idle and time.monotonic() < deadline and not (stop and stop.is_set()):
            self._session.check()
            time.sleep(min(POLL, max(0.0, idle - self.idle_for())))

    def wait_count(self, topic: str, count: int, timeout: float, stop: threading.Event | None = None) -> bool:
        """Return True once ``count`` messages of ``topic`` are written; False after ``timeout`` s or on ``stop``
        (or when ``topic`` is not recorded)."""
        t = self._topics.get(topic)
        deadline = time.monotonic() + timeout
        while t is not None and t.count < count:
            self._session.check()
            if time.monotonic() >= deadline or (stop and stop.is_set()):
                return False
            time.sleep(POLL / 10)
        return t is not None

    def check(self) -> None:
        """Raise an error that a recording callback hit (e.g. a full disk), in the calling thread."""
        self._session.check()

    # -- closing -----------------------------------------------------------------------------------------
    def close(self, *, discard: bool = False) -> RecordReport | None:
        """Stop recording, finalise the bag and move it into place (idempotent); returns the report."""
        for t in self._topics.values():
            if t.subscription is not None:
                try:
                    self.node.destroy_subscription(t.subscription)
                except Exception:  # noqa: BLE001 - the node may be gone with its context
                    pass
                t.subscription = None
        self._session.close()
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is None:
            return self.report
        tmp_bag = self._tmp_root / self.out.name
        if discard:
            writer.abort()
            shutil.rmtree(self._tmp_root, ignore_errors=True)
            return None
        try:
            writer.close()
        except (WriterError, OSError) as exc:
            raise ReplayError(f"record: closing {tmp_bag} failed: {exc}") from exc
        if self.out.exists():
            try:
                check_target(self.out, self.overwrite)
            except ReplayError as exc:
                raise ReplayError(f"{exc}; the recording is kept at {tmp_bag}") from None
            shutil.rmtree(self.out)
        tmp_bag.rename(self.out)
        self._tmp_root.rmdir()
        self.report = RecordReport(self.out, self.counts, {n: t.msgtype for n, t in self._topics.items()},
                                   self.log_time, self._first, self._last, self.interrupted)
        return self.report
