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
* **Always a valid bag.** The bag is written by :class:`~stmot_ros.bags.writer.BagWriter` (chunk CRCs, summary,
  footer) under a temporary name beside the target, ``.NAME.partial-XXXXXXXX/NAME``, and renamed to ``NAME``
  when it is closed: at the end of the ``with`` block however it ends (an exception, ``KeyboardInterrupt``
  after SIGINT, SIGTERM handled by the caller), so a recording cut short is still a complete, readable bag.
  An existing target is never replaced unless ``overwrite=True``, and then only if it is a bag (it holds
  ``metadata.yaml``) or an empty folder. Hidden folders that earlier, killed recordings left beside the
  target are reported (a warning naming them and ``stmot reindex``), never deleted.
* **Crash safety.** The open chunk is flushed to the file once its oldest message is ``flush_interval`` s old
  (checked on every write and by a timer thread) or it holds ``flush_messages`` messages, and the hidden
  folder's ``metadata.yaml`` (marked incomplete) is refreshed; after ``kill -9`` the hidden folder holds every
  message older than the flush interval, and ``stmot reindex`` makes a valid bag of it.
* **Complete or not.** The bag's ``custom_data`` says ``stmot.complete: "true"`` when it was closed normally,
  ``"false"`` with ``stmot.incomplete_reason`` (and ``stmot.frames_expected`` / ``stmot.frames_played``)
  after :meth:`Recorder.mark_incomplete`, or reason ``interrupted`` when an exception ended the ``with`` block
  or the caller set :attr:`Recorder.interrupted`. ``stmot export`` refuses an incomplete recording unless
  ``--allow-incomplete``.
* **Spinning.** The recorder spins ``node`` in a background thread unless an executor already spins it; with
  ``node=None`` it starts a ROS context and node of its own (see :class:`~stmot_ros.replay.session.RosSession`).
"""
from __future__ import annotations

import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from rclpy.node import Node

from stmot_ros.bags.errors import BagError
from stmot_ros.bags.writer import BagWriter
from stmot_ros.bags.writer import Topic as BagTopic
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import has_header, header_stamp, message_class, stamp_ns
from stmot_ros.replay.qos import recorded_qos, subscription_qos
from stmot_ros.replay.session import RosSession

LogTime = Literal["receive", "header"]
POLL = 0.02  # seconds between graph polls while waiting for publishers / matches
FLUSH_INTERVAL = 1.0  # s: a recorded message is on disk at most this long after it arrived (plus a timer tick)
FLUSH_MESSAGES = 1000  # ... or once this many messages wait in the open chunk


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
    complete: bool = True
    incomplete_reason: str = ""

    @property
    def duration(self) -> float:
        """Seconds between the first and the last log time (0 for fewer than two messages)."""
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9

    def to_json(self) -> dict[str, Any]:
        return {"path": str(self.path), "counts": dict(self.counts), "types": dict(self.types),
                "log_time": self.log_time, "duration_s": self.duration, "complete": self.complete,
                **({"incomplete_reason": self.incomplete_reason} if not self.complete else {})}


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
    connection: BagTopic | None = None
    subscription: Any = None
    publishers: int = 0
    count: int = 0


class Recorder:
    """Records ``topics`` into the MCAP bag ``out`` while open (a context manager; see the module doc)."""

    def __init__(self, out: Path | str, topics: Sequence[str], node: Node | None = None, *,
                 overwrite: bool = False, log_time: LogTime = "receive", depth: int = 100,
                 discovery_timeout: float = 30.0, types: Mapping[str, str] | None = None,
                 shm_profile: bool = True, custom_data: Mapping[str, str] | None = None,
                 flush_interval: float = FLUSH_INTERVAL, flush_messages: int = FLUSH_MESSAGES) -> None:
        from msg_adapters.typestore import typestore

        if log_time not in ("receive", "header"):
            raise ReplayError(f"record: log time {log_time!r} is not 'receive' or 'header'")
        if not topics:
            raise ReplayError("record: no topics to record")
        if depth < 1:
            raise ReplayError(f"record: history depth {depth} must be >= 1")
        if not flush_interval > 0 or flush_messages < 1:
            raise ReplayError(f"record: flush interval {flush_interval!r} s must be > 0 and flush_messages "
                              f"{flush_messages!r} >= 1")
        self.flush_interval = float(flush_interval)
        self.flush_messages = int(flush_messages)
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
        self._writer: BagWriter | None = None
        self._flusher: threading.Thread | None = None
        self._stop_flusher = threading.Event()
        self._flush_error: BaseException | None = None
        self._topics: dict[str, _Topic] = {}
        self._first: int | None = None
        self._last: int | None = None
        self._last_rx = time.monotonic()
        self.report: RecordReport | None = None
        self.interrupted = False
        self._incomplete: dict[str, str] | None = None

    def mark_incomplete(self, reason: str, *, frames_expected: int | None = None,
                        frames_played: int | None = None) -> None:
        """Mark the bag being recorded as incomplete: its ``custom_data`` gets ``stmot.complete: "false"``,
        ``stmot.incomplete_reason`` = ``reason`` and, when given, ``stmot.frames_expected`` /
        ``stmot.frames_played`` (as strings). A bag closed without this carries ``stmot.complete: "true"``
        (unless an exception or KeyboardInterrupt ended the ``with`` block: reason ``interrupted``). The last
        call wins; call it before :meth:`close`."""
        marks = {"stmot.complete": "false", "stmot.incomplete_reason": str(reason)}
        if frames_expected is not None:
            marks["stmot.frames_expected"] = str(int(frames_expected))
        if frames_played is not None:
            marks["stmot.frames_played"] = str(int(frames_played))
        self._incomplete = marks

    # -- life cycle --------------------------------------------------------------------------------------
    def __enter__(self) -> Recorder:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self.interrupted = True
        self.close()

    @property
    def partial_folder(self) -> Path | None:
        """The hidden folder the bag is written in while recording (what ``stmot reindex`` recovers after a
        kill); None when not recording."""
        return self._writer.partial_folder if self._writer is not None else None

    def open(self) -> None:
        """Open the bag under its temporary name, subscribe to every topic and wait until they are matched."""
        from stmot_ros.replay.notices import say

        check_target(self.out, self.overwrite)
        writer = BagWriter(self.out, overwrite=self.overwrite, store=self._store, flush_interval=self.flush_interval,
                           flush_messages=self.flush_messages, keep_on_failure=True,
                           on_warning=lambda text: say(f"warning: record: {text}"))
        try:
            writer.open()
        except BagError as exc:
            raise ReplayError(f"record: {exc}") from None
        self._writer = writer
        try:
            writer.set_custom_data(self._custom)
            self._session.__enter__()
            self._subscribe_all()
            self._flusher = threading.Thread(target=self._flush_loop, name="stmot_recorder_flush", daemon=True)
            self._flusher.start()
        except BaseException:
            self.close(discard=True)
            raise

    def _flush_loop(self) -> None:
        """Flush chunks whose oldest message is ``flush_interval`` s old while no message comes to do it."""
        while not self._stop_flusher.wait(self.flush_interval / 4):
            with self._lock:
                if self._writer is None:
                    return
                try:
                    self._writer.poll()
                except BaseException as exc:  # noqa: BLE001 - reported in the caller's thread by check()
                    self._flush_error = exc
                    return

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
        assert self._writer is not None
        try:
            with self._lock:
                t.connection = self._writer.add_topic(name, msgtype, [recorded_qos(q) for q in offered])
        except BagError as exc:
            raise ReplayError(f"record: {exc}") from None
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
        """Raise an error that a recording callback or the flush timer hit (e.g. a full disk), in the calling
        thread."""
        self._session.check()
        if self._flush_error is not None:
            exc = self._flush_error
            raise ReplayError(f"record: {exc}") from None

    def _completion(self) -> dict[str, str]:
        """The ``custom_data`` entries that say whether the recording is complete (see the module doc)."""
        if self._incomplete is not None:
            return dict(self._incomplete)
        if self.interrupted:
            return {"stmot.complete": "false", "stmot.incomplete_reason": "interrupted"}
        return {"stmot.complete": "true"}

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
        self._stop_flusher.set()
        if self._flusher is not None:
            self._flusher.join()
            self._flusher = None
        with self._lock:
            writer, self._writer = self._writer, None
        if writer is None:
            return self.report
        if discard:
            writer.abort()
            return None
        marks = self._completion()
        try:
            writer.set_custom_data(marks)
            writer.close()
        except BagError as exc:  # the hidden folder is kept (keep_on_failure); the message names it
            raise ReplayError(f"record: {exc}") from None
        complete = marks["stmot.complete"] == "true"
        self.report = RecordReport(self.out, self.counts, {n: t.msgtype for n, t in self._topics.items()},
                                   self.log_time, self._first, self._last, self.interrupted, complete,
                                   marks.get("stmot.incomplete_reason", ""))
        return self.report
