"""``play``: what ``ros2 bag play`` (and, with ``record``, ``ros2 bag record``) does, for rosbag2 (MCAP, SQLite 3)
and ROS 1 bags (:func:`stmot_ros.replay.bag.open_reader`).

    report = play(Path("bags/TUD-Campus"), PlayOptions(rate=0, wait_for_subscribers=1))
    print(report.summary())

Every topic of the bag (or ``topics``) is published with its recorded type and QoS (see
:mod:`stmot_ros.replay.qos`; ``/tf_static`` transient local), under its ``remap`` name. The serialized CDR bytes
of the bag are published as they are (``Publisher.publish(bytes)``, rclpy's raw publish): nothing is
deserialized.

**Timing.** Messages go out in log-time order. With ``rate > 0`` the gaps between log times are kept, divided
by ``rate``. With ``rate == 0`` they go out as fast as the subscribers take them: every publisher is made
reliable (with a history of at least ``window``), and after every ``window`` messages on a topic the player
waits until all matched subscriptions acknowledged them (``wait_for_all_acked``), so no more than ``window``
messages per topic are ever in flight. An acknowledged message sits in the subscriber's DDS queue: it is lost
only if the subscriber's own history (keep last N) overflows before its callback takes it, i.e. a subscriber
with depth >= 2 * window that keeps up with its input loses nothing. A slower pipeline should use lockstep.
Subscribers acknowledge when the writer announces its data (a heartbeat): the SHM profile
(``config/fastdds_shm.xml``) sets a 5 ms heartbeat period; with Fast DDS's default of 3 s a window of small
messages can wait that long (the player warns once when an acknowledgement takes over a second).

**Lockstep** (``lockstep=True``): a *frame* is every message whose header stamp equals the stamp of a
``lockstep_topic`` message (default ``/camera/image_raw`` or ``/camera/image_raw/compressed``, whichever the
bag has). Before the first message of a frame goes out, the player waits until a message with the header
stamp of each earlier frame but the ``lockstep_ahead`` newest has arrived on ``lockstep_output`` (default
``/tracks``; ``lockstep_ahead=None``, the default, reads it from the ``output_lag`` parameter of the node that
publishes the output, 0 when it has none), at most
``lockstep_timeout`` s per frame (then :class:`ReplayError` naming the stamp, frame and topics). Publishers are
reliable as for ``rate == 0``. A frame's messages skip the acknowledgement window (its output confirms them;
the history holds the ``lockstep_ahead + 1`` frames in flight); messages without a header, or with a stamp of no
frame, go out in order through the window, without waiting for outputs. ``lockstep_ahead`` must be at least the
node's output lag (5 in its default preset; fewer stalls each frame until the node's flush timeout); one more
keeps the next frame queued at the node while it works on the current one (pipelined, still lossless and in
order). With ``rate > 0`` the timing is kept too, and a wait pauses the playback clock. The outputs are taken by
the main thread itself, on a node of its own (:class:`_Lockstep`); a recording of the output topic is waited for
until it holds every output the lockstep saw.

**Clock.** With ``clock_hz``, ``/clock`` (rosgraph_msgs/Clock, best effort, keep last 1 as ``ros2 bag play``)
carries the playback time (the bag's log time): at ``clock_hz`` when ``rate > 0`` (also when the playback
is behind schedule), and before each message with a new log time when ``rate == 0``.

**Matching.** Before publishing anything the player waits, at most ``wait_timeout`` s (then an error naming the
topics), for the subscriptions that matter, never a fixed time:

* the *consumers* of the playback, the nodes that publish the lockstep output or a recorded topic, are found in
  the graph; the player waits until each played topic that one of them subscribes to has a matched
  subscription (the lockstep node not subscribing to the frame topic, or no consumer subscribing to any played
  topic, is an error naming the topics it lacks and those it subscribes to);
* with ``wait_topics`` (published names), until each of them has ``max(1, wait_for_subscribers)``;
* otherwise, with ``wait_for_subscribers=N``, until each played topic that some node subscribes to has N
  (topics nobody subscribes to, such as ``/ground_truth``, are not waited for).

A wait of more than a second says once, on stderr, what it waits for (:class:`~stmot_ros.replay.graph.WaitNotice`).

**Recording.** With ``record``, a :class:`~stmot_ros.replay.recorder.Recorder` on the same node records
``record_topics`` (default: the lockstep output, ``/tracks``) from before the first message until
``record_idle`` s after the last one (or the end of the lockstep), and always closes the bag, also when the
playback is stopped (``stop`` event, SIGINT in the CLI) or fails. The recording's ``custom_data`` carries the
played bag's frame clock and sequence (``stmot.frame_rate``, ``stmot.start_time_ns``, ``stmot.sequence``,
``stmot.source_bag``), so that ``stmot export`` of it needs no options.
"""
from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from stmot_ros.errors import StmotError
from stmot_ros.replay.bag import PlayedTopic, open_reader, played_topics
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.graph import (GraphNode, WaitNotice, consumer_inputs, publishers_of, read_parameter,
                                    subscribed, subscriptions_of)
from stmot_ros.replay.msgtypes import Stamp, has_header, header_stamp, message_class
from stmot_ros.replay.qos import lossless, subscription_qos
from stmot_ros.replay.recorder import Recorder, check_target
from stmot_ros.replay.session import RosSession

LOCKSTEP_TOPICS = ("/camera/image_raw", "/camera/image_raw/compressed")
POLL = 0.02  # seconds: granularity of the waits that also watch the stop event
SLOW_ACK = 1.0  # seconds: an acknowledgement wait longer than this is reported once
INPUTS_GRACE = 2.0  # seconds a consumer may show none of the played topics (graph still filling) before an error
PARAMETER_TIMEOUT = 5.0  # seconds: longest wait for the output node's output_lag parameter


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag; every field is documented in :mod:`stmot_ros.replay.player` and ``stmot replay -h``.

    Times are seconds; ``rate`` is a factor of the recorded speed (0 = as fast as the subscribers take it).
    """

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    remap: Mapping[str, str] = field(default_factory=dict)
    loop: bool = False
    max_loops: int | None = None        # with loop: passes before stopping (None: until stopped)
    start_offset: float = 0.0
    clock_hz: float | None = None
    wait_for_subscribers: int = 0
    wait_topics: tuple[str, ...] = ()   # published names; empty: every played topic
    wait_timeout: float = 30.0
    window: int = 4                     # rate 0 / lockstep: unacknowledged messages per topic
    ack_timeout: float = 30.0
    lockstep: bool = False
    lockstep_topic: str | None = None
    lockstep_output: str = "/tracks"
    lockstep_output_type: str | None = None  # default: the type its publishers announce
    lockstep_timeout: float = 10.0
    lockstep_ahead: int | None = None   # frames published beyond the outputs received; None: the node's output_lag
    record: Path | None = None
    record_topics: tuple[str, ...] = ()
    record_log_time: Literal["receive", "header"] = "receive"
    record_idle: float = 1.0
    record_depth: int = 100
    overwrite: bool = False
    progress: bool = False
    skip_unknown_types: bool = False   # leave out topics whose type is not installed (warning) instead of failing
    shm_profile: bool = True
    node_name: str = "stmot_replay"

    def __post_init__(self) -> None:
        checks = [
            (self.rate >= 0 and math.isfinite(self.rate), f"rate {self.rate} must be >= 0"),
            (self.start_offset >= 0, f"start offset {self.start_offset} s must be >= 0"),
            (self.clock_hz is None or self.clock_hz > 0, f"clock rate {self.clock_hz} Hz must be > 0"),
            (self.wait_for_subscribers >= 0, f"wait for {self.wait_for_subscribers} subscribers: must be >= 0"),
            (self.window >= 1, f"in-flight window {self.window} must be >= 1"),
            (min(self.wait_timeout, self.ack_timeout, self.lockstep_timeout) > 0, "timeouts must be > 0"),
            (self.lockstep_ahead is None or self.lockstep_ahead >= 0,
             f"lockstep ahead {self.lockstep_ahead} must be >= 0"),
            (self.record_idle >= 0, f"record idle time {self.record_idle} s must be >= 0"),
            (self.max_loops is None or self.max_loops >= 1, f"max loops {self.max_loops} must be >= 1"),
            (self.record is not None or not self.record_topics, "--record-topics needs --record OUT_BAG"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ReplayError(msg)
        if self.record is not None and not self.record_topics:  # what a lockstep through the node produces
            object.__setattr__(self, "record_topics", (self.lockstep_output,))

    @property
    def lossless(self) -> bool:
        """Reliable publishers with an acknowledged in-flight window (``rate == 0`` or lockstep)."""
        return self.rate == 0 or self.lockstep


@dataclass
class PlayReport:
    """What a playback did. ``published`` is keyed by the published (remapped) topic name."""

    bag: Path
    published: dict[str, int]
    types: dict[str, str]
    recorded: dict[str, int] = field(default_factory=dict)
    record_path: Path | None = None
    wall_s: float = 0.0
    bag_s: float = 0.0
    loops: int = 0
    frames: int = 0
    clock_published: int = 0
    interrupted: bool = False
    skipped: dict[str, str] = field(default_factory=dict)   # topic -> why it was not played
    # lockstep: header stamp (sec, nanosec) of each frame -> system time (ns) its first message was published,
    # the clock of a recording's receive log times (so that latency = log time - this)
    frame_sent_ns: dict[tuple[int, int], int] = field(default_factory=dict)

    @property
    def rtf(self) -> float:
        """Real-time factor: bag time played per wall-clock second."""
        return self.bag_s / self.wall_s if self.wall_s > 0 else 0.0

    def summary(self) -> str:
        """A plain-text table of the playback: per topic, and totals."""
        topics = list(self.published) + [t for t in self.recorded if t not in self.published]
        w = max([len(t) for t in topics] + [5])
        lines = [f"{'topic':<{w}}  {'type':<36} {'published':>9} {'recorded':>9}"]
        for t in topics:
            rec = str(self.recorded[t]) if t in self.recorded else "-"
            lines.append(f"{t:<{w}}  {self.types.get(t, '?'):<36} {self.published.get(t, 0):>9} {rec:>9}")
        state = "interrupted" if self.interrupted else "done"
        lines.append(f"{state}: {sum(self.published.values())} messages in {self.wall_s:.2f} s wall, "
                     f"{self.bag_s:.2f} s of bag time, real-time factor {self.rtf:.2f}, {self.loops} pass(es)"
                     + (f", {self.frames} lockstep frames" if self.frames else "")
                     + (f", {self.clock_published} /clock messages" if self.clock_published else ""))
        for t, why in self.skipped.items():
            lines.append(f"skipped {t}: {why}")
        if self.record_path is not None:
            lines.append(f"recorded {sum(self.recorded.values())} messages into {self.record_path}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        return {"bag": str(self.bag), "published": dict(self.published), "types": dict(self.types),
                "recorded": dict(self.recorded), "record_path": str(self.record_path) if self.record_path else None,
                "wall_s": self.wall_s, "bag_s": self.bag_s, "rtf": self.rtf, "loops": self.loops,
                "frames": self.frames, "clock_published": self.clock_published, "interrupted": self.interrupted,
                "skipped": dict(self.skipped)}


class _Lockstep:
    """Frames of the lockstep topic, and the output stamps seen so far.

    The output subscription lives on a node of its own that the main thread waits on (:meth:`wait_output`) for
    a frame's output, so that the output wakes the thread that publishes the next frame directly: handing it
    over from the session's spin thread cost 0.2-0.25 ms per frame (``benchmarks/node_latency.py``)."""

    def __init__(self, topic: PlayedTopic, output: str, frames: dict[Stamp, int]) -> None:
        self.topic = topic
        self.output = output
        self.frames = frames                  # stamp -> frame index (order in the bag)
        self.seen: set[Stamp] = set()
        self.received = 0                     # output messages taken, over all passes
        self.pending: dict[Stamp, int] = {}   # started frames whose output has not been waited for
        self.highest = -1                     # highest frame index started
        self.node: Node | None = None
        self.executor: SingleThreadedExecutor | None = None
        self.subscription: Any = None
        self._wait_set: Any = None

    def on_output(self, raw: bytes) -> None:
        self.seen.add(header_stamp(raw))
        self.received += 1

    def wait_output(self, timeout_s: float) -> None:
        """Take the outputs that have arrived; when none has, wait up to ``timeout_s`` for one and take it.

        A wait set that holds the subscription alone, made once: an executor pass builds one from every entity
        of its nodes each time, ~0.05 ms per frame. The executor (and its pass) serves when rclpy offers no
        such wait set."""
        if self._take():
            return
        ws = self._wait_set
        if ws is None:
            assert self.executor is not None
            self.executor.spin_once(timeout_sec=timeout_s)
            return
        sub, node = self.subscription, self.node
        assert sub is not None and node is not None
        with node.context.handle, sub.handle:
            ws.clear_entities()
            ws.add_subscription(sub.handle)
            ws.wait(int(timeout_s * 1e9))
        self._take()

    def _take(self) -> bool:
        sub, took = self.subscription, False
        while sub is not None:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            self.on_output(taken[0])
            took = True
        return took

    def reset(self) -> None:
        self.seen.clear()
        self.pending.clear()
        self.highest = -1

    def open(self, beside: Node) -> Node:
        """Create the lockstep node and its executor in the context of ``beside``; returns the node."""
        self.node = rclpy.create_node(f"{beside.get_name()}_lockstep", namespace=beside.get_namespace(),
                                      context=beside.context, start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=beside.context)
        self.executor.add_node(self.node)
        try:
            from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
            with beside.context.handle:
                self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, beside.context.handle)
        except (ImportError, AttributeError, TypeError):  # another rclpy: its executor's pass
            self._wait_set = None
        return self.node

    def close(self) -> None:
        if self.executor is not None and self.node is not None:
            self.executor.remove_node(self.node)
            self.executor.shutdown(timeout_sec=1.0)
        if self.node is not None:
            self.node.destroy_node()  # with its subscription
        self.node = self.executor = self.subscription = self._wait_set = None


class _Player:
    def __init__(self, bag: Path, options: PlayOptions, node: Node | None, stop: threading.Event | None) -> None:
        self.bag = Path(bag)
        self.opt = options
        self.stop = stop if stop is not None else threading.Event()
        self.reader = open_reader(self.bag)
        try:
            self._prepare()
        except BaseException:
            self.reader.close()
            raise
        self.session = RosSession(node, name=options.node_name, shm_profile=options.shm_profile)
        self.pubs: dict[str, Any] = {}
        self.inflight: dict[str, int] = {}
        self.clock_pub: Any = None
        self.clock_cls: Any = None
        self.warned_slow_ack = False
        self.ahead = options.lockstep_ahead  # None until read from the output node (lockstep)
        self.producer: GraphNode | None = None  # lockstep: the node publishing the output
        self._wait_start = 0.0  # monotonic s: when the wait for subscribers began
        self.t0: float | None = None
        self.report = PlayReport(self.bag, {t.out: 0 for t in self.topics}, {t.out: t.msgtype for t in self.topics},
                                 skipped=dict(self.skipped))

    # -- preparation -------------------------------------------------------------------------------------
    def _prepare(self) -> None:
        self.skipped: dict[str, str] = {}
        self.topics = played_topics(self.reader, self.bag, self.opt.topics, self.opt.remap,
                                    skip_unknown_types=self.opt.skip_unknown_types, skipped=self.skipped)
        for name, why in self.skipped.items():
            print(f"stmot replay: warning: skipping topic {name}: {why}", file=sys.stderr, flush=True)
        self.by_conn = {c.id: t for t in self.topics for c in t.connections}
        meta = self.reader
        self.start_ns = meta.start_time + int(round(self.opt.start_offset * 1e9))
        if self.start_ns >= meta.end_time and meta.message_count:
            raise ReplayError(f"bag {self.bag}: start offset {self.opt.start_offset} s is past its end "
                              f"(duration {meta.duration / 1e9:.3f} s)")
        self.total = self._count_in_range()
        self.lock: _Lockstep | None = self._lockstep_frames() if self.opt.lockstep else None
        if self.opt.record is not None:
            check_target(Path(self.opt.record), self.opt.overwrite)

    def _count_in_range(self) -> int:
        if self.opt.start_offset == 0:
            return sum(t.count for t in self.topics)
        conns = [c for t in self.topics for c in t.connections]
        return sum(1 for _ in self.reader.messages(connections=conns, start=self.start_ns))

    def _lockstep_frames(self) -> _Lockstep:
        names = {t.name: t for t in self.topics}
        if self.opt.lockstep_topic is not None:
            name = self.opt.lockstep_topic
            if name not in names:
                raise ReplayError(f"bag {self.bag}: lockstep topic {name} is not a played topic "
                                  f"(played: {', '.join(names)})")
        else:
            name = next((n for n in LOCKSTEP_TOPICS if n in names), None)
            if name is None:
                raise ReplayError(f"bag {self.bag}: no lockstep topic: it has neither of {', '.join(LOCKSTEP_TOPICS)}"
                                  f" among the played topics; choose one with --lockstep-topic")
        topic = names[name]
        if not topic.header:
            raise ReplayError(f"bag {self.bag}, lockstep topic {name}: type {topic.msgtype} has no std_msgs/Header")
        frames: dict[Stamp, int] = {}
        for _, _, raw in self.reader.messages(connections=topic.connections, start=self.start_ns):
            frames.setdefault(header_stamp(raw), len(frames))
        if not frames:
            raise ReplayError(f"bag {self.bag}, lockstep topic {name}: no message to play")
        return _Lockstep(topic, self.opt.lockstep_output, frames)

    def _create_endpoints(self) -> None:
        node = self.session.node
        if self.lock is not None:  # first: how far ahead to publish depends on the node that answers
            self._subscribe_output()
            self._resolve_ahead()
        for t in self.topics:
            # lockstep keeps up to lockstep_ahead + 1 frames unconfirmed: the history must hold them
            depth = max(self.opt.window, self.ahead + 2 if self.lock is not None else 0)
            qos = lossless(t.qos, depth) if self.opt.lossless else t.qos
            try:
                self.pubs[t.out] = node.create_publisher(t.cls, t.out, qos)
            except Exception as exc:
                raise ReplayError(f"bag {self.bag}, topic {t.name}: cannot create a publisher of {t.msgtype} "
                                  f"on {t.out}: {exc}") from exc
            self.inflight[t.out] = 0
        if self.opt.clock_hz is not None:
            self.clock_cls = message_class("rosgraph_msgs/msg/Clock", where="/clock")
            self.clock_pub = node.create_publisher(
                self.clock_cls, "/clock",
                QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT))

    def _subscribe_output(self) -> None:
        lock, node = self.lock, self.session.node
        domain = node.context.get_domain_id()
        deadline = time.monotonic() + self.opt.wait_timeout
        notice = WaitNotice(f"a node publishing {lock.output} (is stmot node running on ROS_DOMAIN_ID {domain}?)")

        def found(infos: list[Any]) -> bool:  # publishers, each with its node known
            return bool(infos) and all(GraphNode(i.node_namespace, i.node_name).known for i in infos)

        infos = node.get_publishers_info_by_topic(lock.output)
        # with the output's type given, its publisher may come later (the subscription then matches it)
        while not found(infos) and (infos or self.opt.lockstep_output_type is None) \
                and time.monotonic() < deadline and not self.stop.is_set():
            notice.tick()
            time.sleep(POLL)
            infos = node.get_publishers_info_by_topic(lock.output)
        if not infos and self.opt.lockstep_output_type is None:
            if self.stop.is_set():
                raise ReplayError("lockstep: stopped while waiting for a node publishing " + lock.output)
            played = [t.out for t in self.topics]
            idle = [t for t in played if t not in subscribed(node, played)]
            why = (f"nothing subscribes to {', '.join(idle)}" if len(idle) == len(played) else
                   f"{', '.join(t for t in played if t not in idle)} have subscribers")
            raise ReplayError(f"lockstep: no node runs: within {self.opt.wait_timeout:.1f} s {why}, and nothing "
                              f"publishes the output topic {lock.output} (start stmot node on ROS_DOMAIN_ID "
                              f"{domain} first)")
        self._check_one_producer(len(infos))
        self.producer = GraphNode(infos[0].node_namespace, infos[0].node_name) if found(infos) else None
        msgtype = self.opt.lockstep_output_type or infos[0].topic_type
        cls = message_class(msgtype, where=f"lockstep output topic {lock.output}")
        if not has_header(cls):
            raise ReplayError(f"lockstep output topic {lock.output}: type {msgtype} has no std_msgs/Header")
        lock.subscription = lock.open(node).create_subscription(
            cls, lock.output, lock.on_output, subscription_qos([i.qos_profile for i in infos], 100), raw=True)
        while lock.subscription.get_publisher_count() < len(infos):
            if time.monotonic() >= deadline or self.stop.is_set():
                raise ReplayError(f"lockstep: the subscription to {lock.output} did not match its "
                                  f"{len(infos)} publisher(s) within {self.opt.wait_timeout:.1f} s")
            time.sleep(POLL)

    def _check_one_producer(self, count: int | None = None) -> None:
        """Lockstep answers to one node: an error naming the publishers of the output when there are more (a
        node started twice would answer every frame twice). ``count``: the publishers as the graph has them;
        default, those the output subscription matched (cheap enough for every frame)."""
        lock = self.lock
        if count is None:
            count = lock.subscription.get_publisher_count() if lock.subscription is not None else 0
        if count > 1:
            node = self.session.node
            deadline = time.monotonic() + INPUTS_GRACE  # the graph may not know every publisher's node yet
            found = publishers_of(node, lock.output)
            while not all(p.known for p in found) and time.monotonic() < deadline:
                time.sleep(POLL)
                found = publishers_of(node, lock.output)
            names = ", ".join(sorted(p.fqn for p in found))
            raise ReplayError(f"lockstep: {lock.output} has {count} publishers ({names}); lockstep needs exactly "
                              f"one (is the node running twice on ROS_DOMAIN_ID {node.context.get_domain_id()}?)")

    def _resolve_ahead(self) -> None:
        """Lockstep without ``lockstep_ahead``: publish as many frames ahead as the output node holds back (its
        ``output_lag`` parameter), else none."""
        if self.ahead is not None:
            return
        if self.producer is None:  # no publisher of the output yet (its type was given): nothing to ask
            self.ahead = 0
            print("stmot replay: lockstep: no node publishes the output yet: strict lockstep (give "
                  "--lockstep-ahead N for a node that holds frames back)", file=sys.stderr, flush=True)
            return
        lag = read_parameter(self.session.node, self.producer, "output_lag",
                             min(PARAMETER_TIMEOUT, self.opt.wait_timeout))
        if isinstance(lag, int) and not isinstance(lag, bool) and lag >= 0:
            self.ahead = lag
            if lag:
                print(f"stmot replay: lockstep: {self.producer.fqn} reports each frame {lag} frames late "
                      f"(output_lag): publishing up to {lag} frames ahead", file=sys.stderr, flush=True)
        else:
            self.ahead = 0
            print(f"stmot replay: lockstep: {self.producer.fqn} has no output_lag parameter: strict lockstep "
                  "(give --lockstep-ahead N for a node that holds frames back)", file=sys.stderr, flush=True)

    def _consumers(self) -> list[GraphNode]:
        """The nodes that publish the lockstep output or a recorded topic (the player's own excluded)."""
        node = self.session.node
        topics = ([self.lock.output] if self.lock is not None else []) + \
            (list(self.opt.record_topics) if self.recorder is not None else [])
        mine = {GraphNode(node.get_namespace(), node.get_name())}
        if self.lock is not None and self.lock.node is not None:
            mine.add(GraphNode(self.lock.node.get_namespace(), self.lock.node.get_name()))
        return [c for c in dict.fromkeys(p for t in topics for p in publishers_of(node, t)) if c not in mine]

    def _wait_targets(self, pubs: Mapping[str, Any]) -> Any:
        """A function giving the topics to wait for and how many subscriptions each needs, or None when there is
        nothing to wait for (see the module doc)."""
        node, n = self.session.node, self.opt.wait_for_subscribers
        if self.opt.wait_topics:
            if unknown := [t for t in self.opt.wait_topics if t not in pubs]:
                raise ReplayError(f"bag {self.bag}: --wait-topics {', '.join(unknown)} is not a published topic "
                                  f"(published: {', '.join(pubs)})")
            return lambda: (list(self.opt.wait_topics), max(n, 1))
        def targets() -> tuple[list[str], int] | None:
            consumers = self._consumers()  # their publishers were discovered already (lockstep, recorder)
            if consumers:
                return self._consumer_topics(consumers), 1
            return (subscribed(node, self.pubs), n) if n > 0 else None
        return targets

    def _consumer_topics(self, consumers: list[GraphNode]) -> list[str]:
        """The played topics the consumers subscribe to (none while one of them is not yet known by name); an
        error when none of them subscribes to any for ``INPUTS_GRACE`` s (the graph fills in over a moment)."""
        node = self.session.node
        if not all(c.known for c in consumers):
            return []
        inputs = consumer_inputs(node, consumers, self.pubs)
        # lockstep: the node answering must read the frames; otherwise some consumer must read something
        deaf = next((c for c in consumers if self.lock is not None and c == self.producer
                     and self.lock.topic.out not in inputs[c]), None)
        if deaf is None and not any(inputs.values()):
            deaf = consumers[0]
        if deaf is not None and time.monotonic() - self._wait_start < INPUTS_GRACE:
            return []  # not yet: keep waiting (the graph may still be filling in)
        if deaf is not None:
            outs = [t for t in ([self.lock.output] if self.lock else []) + list(self.opt.record_topics)
                    if deaf in publishers_of(node, t)]
            missing = [t for t in self.pubs if t not in inputs[deaf]]
            theirs = subscriptions_of(node, deaf)
            raise ReplayError(f"bag {self.bag}: {deaf.fqn} (publishing {', '.join(outs)}) does not subscribe to "
                              f"{', '.join(missing)} of the bag{' (the lockstep frames)' if self.lock else ''}; it "
                              f"subscribes to {', '.join(theirs) or 'nothing'} (rename the bag's topics with "
                              f"--remap OLD:=NEW, or the node's with --ros-args -r)")
        return list(dict.fromkeys(t for topics in inputs.values() for t in topics))

    def _wait_for_subscribers(self) -> None:
        pubs = dict(self.pubs)
        if self.clock_pub is not None:
            pubs["/clock"] = self.clock_pub
        targets = self._wait_targets(pubs)
        self._wait_start = time.monotonic()
        deadline = self._wait_start + self.opt.wait_timeout
        domain = self.session.node.context.get_domain_id()
        state: dict[str, Any] = {}

        def what() -> str:
            names, n = state["names"], state["n"]
            return (f"{n} subscriber(s) of each of {', '.join(names)}" if names else
                    f"a subscriber of any of {', '.join(self.pubs)}") + f" on ROS_DOMAIN_ID {domain}"
        notice = WaitNotice(what)
        while not self.stop.is_set():
            wanted = targets()
            if wanted is None:  # nothing to wait for
                return
            names, n = wanted
            state.update(names=names, n=n)
            short = {t: c for t in names if (c := pubs[t].get_subscription_count()) < n}
            if names and not short:
                if self.lock is not None:
                    self._check_one_producer(len(publishers_of(self.session.node, self.lock.output)))
                return
            if time.monotonic() >= deadline:
                counts = ", ".join(f"{t} has {c}" for t, c in short.items()) or "no played topic has one"
                raise ReplayError(f"bag {self.bag}: waited {self.opt.wait_timeout:.1f} s for {what()}: {counts}")
            notice.tick()
            self.session.check()
            time.sleep(POLL)

    # -- playback ----------------------------------------------------------------------------------------
    def _publish_clock(self, t_ns: int) -> None:
        msg = self.clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self.clock_pub.publish(msg)
        self.report.clock_published += 1

    def _wait_acked(self, out: str) -> None:
        pub = self.pubs[out]
        start = time.monotonic()
        deadline = start + self.opt.ack_timeout
        while not pub.wait_for_all_acked(Duration(seconds=0.1)):
            if self.stop.is_set():
                return
            now = time.monotonic()
            if now >= deadline:
                raise ReplayError(f"topic {out}: messages not acknowledged by its {pub.get_subscription_count()} "
                                  f"subscriber(s) within {self.opt.ack_timeout:.1f} s (bag {self.bag})")
            if now - start > SLOW_ACK and not self.warned_slow_ack:
                self.warned_slow_ack = True
                print(f"stmot replay: warning: acknowledgements on {out} take over {SLOW_ACK} s: a subscriber is "
                      f"slow, or the Fast DDS writers announce their data only every 3 s (the default heartbeat "
                      f"period; config/fastdds_shm.xml sets 5 ms, FASTRTPS_DEFAULT_PROFILES_FILE="
                      f"{os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE', '')!r})", file=sys.stderr, flush=True)
        self.inflight[out] = 0

    def _wait_frames_before(self, index: int) -> bool:
        """Wait for the output of every started frame before frame ``index``; False when stopped."""
        lock = self.lock
        for stamp, k in sorted(lock.pending.items(), key=lambda kv: kv[1]):
            if k >= index:
                continue
            deadline = time.monotonic() + self.opt.lockstep_timeout
            while stamp not in lock.seen:
                if self.stop.is_set():
                    return False
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise ReplayError(
                        f"lockstep: no message with header stamp {stamp[0]}.{stamp[1]:09d} arrived on "
                        f"{lock.output} within {self.opt.lockstep_timeout:.1f} s after frame {k + 1} of "
                        f"{len(lock.frames)} ({lock.topic.name} and the messages sharing its stamp) was "
                        f"published (bag {self.bag})")
                lock.wait_output(min(POLL * 5, remaining))
            self._check_one_producer()
            self.session.check()
            del lock.pending[stamp]
            self.report.frames += 1
        return True

    def _lockstep_gate(self, t: PlayedTopic, raw: bytes) -> tuple[bool, Stamp | None] | None:
        """Before publishing ``raw``: start its frame (waiting for earlier ones).

        Returns (waited, frame stamp): whether it waited, and the stamp of the frame ``raw`` belongs to, or None
        (a frame's delivery is confirmed by its output, so it needs no acknowledgement window). None: stopped.
        """
        if not t.header:
            return False, None
        stamp = header_stamp(raw)
        k = self.lock.frames.get(stamp)
        if k is None:
            return False, None
        waited = False
        if k > self.lock.highest:
            if self.lock.pending:
                if not self._wait_frames_before(k - self.ahead):
                    return None
                waited = True
            self.lock.highest = k
        self.lock.pending.setdefault(stamp, k)
        return waited, stamp

    def _tick_clock(self, anchor: list[float], now: float) -> float:
        """Publish /clock if a tick is due (``rate > 0``); returns the monotonic time of the next tick."""
        due = anchor[2] + 1.0 / self.opt.clock_hz
        if now >= due:
            self._publish_clock(anchor[1] + (now - anchor[0]) * self.opt.rate * 1e9)
            anchor[2] = now
            due = now + 1.0 / self.opt.clock_hz
        return due

    def _sleep_until(self, target: float, anchor: list[float]) -> None:
        """Sleep until the monotonic time ``target``, ticking /clock at ``clock_hz`` meanwhile."""
        while not self.stop.is_set():
            now = time.monotonic()
            if now >= target:
                return
            step = target - now
            if self.opt.clock_hz is not None:
                step = min(step, self._tick_clock(anchor, now) - now)
            self.stop.wait(max(step, 0.0))

    def _one_pass(self, bar: Any) -> bool:
        """Play the selected range once; False when stopped."""
        self._span = [None, None]  # first and last log time published in this pass
        try:
            return self._play_range(bar)
        finally:
            first, last = self._span
            if first is not None and last is not None:
                self.report.bag_s += (last - first) / 1e9

    def _play_range(self, bar: Any) -> bool:
        opt, rate = self.opt, self.opt.rate
        conns = [c for t in self.topics for c in t.connections]
        anchor: list[float] = []            # [wall monotonic, bag ns, last clock tick]
        span = self._span
        last_clock_ns = -1
        last_bar = 0.0
        for conn, t_ns, raw in self.reader.messages(connections=conns, start=self.start_ns):
            if self.stop.is_set():
                return False
            topic = self.by_conn[conn.id]
            if not isinstance(raw, bytes):
                raw = bytes(raw)
            if span[0] is None:
                span[0] = t_ns
            if rate > 0:
                if not anchor:
                    anchor = [time.monotonic(), float(t_ns), -math.inf]
                    if opt.clock_hz is not None:
                        self._publish_clock(t_ns)
                        anchor[2] = anchor[0]
                self._sleep_until(anchor[0] + (t_ns - anchor[1]) / rate / 1e9, anchor)
                if self.stop.is_set():
                    return False
            frame: Stamp | None = None
            if self.lock is not None:
                gate = self._lockstep_gate(topic, raw)
                if gate is None:
                    return False
                waited, frame = gate
                if waited and rate > 0:  # the wait pauses the playback clock
                    anchor[0], anchor[1] = time.monotonic(), float(t_ns)
            if rate == 0 and opt.clock_hz is not None and t_ns > last_clock_ns:
                self._publish_clock(t_ns)
                last_clock_ns = t_ns
            if rate > 0 and opt.clock_hz is not None:  # also when behind schedule (no sleep in between)
                self._tick_clock(anchor, time.monotonic())
            if frame is not None and self.report.loops == 0:  # first pass: loops repeat the stamps
                self.report.frame_sent_ns.setdefault(frame, time.time_ns())
            self.pubs[topic.out].publish(raw)
            self.report.published[topic.out] += 1
            span[1] = t_ns
            if opt.lossless and frame is None:  # a frame's messages are confirmed by its output instead
                self.inflight[topic.out] += 1
                if self.inflight[topic.out] >= opt.window:
                    self._wait_acked(topic.out)
            self.session.check()
            if bar is not None:
                bar.update()
                now = time.monotonic()
                if now - last_bar > 0.25:
                    played = self.report.bag_s + (t_ns - span[0]) / 1e9
                    bar.set_postfix_str(f"rtf {played / max(now - self.t0, 1e-9):.2f}", refresh=False)
                    last_bar = now
        # the end of a pass: everything delivered, the last frames confirmed
        if opt.lossless:
            for out in self.pubs:
                self._wait_acked(out)
        if self.lock is not None:
            if not self._wait_frames_before(len(self.lock.frames) + 1):
                return False
            self.lock.reset()
        return True

    def _drain(self) -> None:
        """Let reliable messages reach their subscribers before the publishers go away."""
        deadline = time.monotonic() + min(self.opt.ack_timeout, 10.0)
        for out, pub in self.pubs.items():
            if self.pubs[out].qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            while not pub.wait_for_all_acked(Duration(seconds=0.1)):
                if self.stop.is_set() or time.monotonic() >= deadline:
                    break

    def _destroy_endpoints(self) -> None:
        """Remove what the player created on the node (it may be the caller's, which lives on)."""
        node = self.session.node
        if node is None:
            return
        for pub in [*self.pubs.values(), self.clock_pub]:
            if pub is not None:
                node.destroy_publisher(pub)
        self.pubs, self.clock_pub = {}, None
        if self.lock is not None:
            self.lock.close()

    def run(self) -> PlayReport:
        self.recorder: Recorder | None = None
        self.bar: Any = None
        try:
            with self.session:
                try:
                    self._run()
                finally:  # while the node still exists
                    self._finish()
        except KeyboardInterrupt:
            self.report.interrupted = True
            raise
        finally:
            self.reader.close()
        return self.report

    def _run(self) -> None:
        opt = self.opt
        self._create_endpoints()
        if opt.record is not None:
            self.recorder = Recorder(opt.record, opt.record_topics, self.session.node, overwrite=opt.overwrite,
                                     log_time=opt.record_log_time, depth=opt.record_depth,
                                     discovery_timeout=opt.wait_timeout, custom_data=self._recording_metadata())
            self.recorder.open()
        self._wait_for_subscribers()
        if opt.progress:
            from tqdm import tqdm
            self.bar = tqdm(total=None if opt.loop else self.total, unit="msg", desc=self.bag.name,
                            dynamic_ncols=True, leave=False)
        self.t0 = time.monotonic()
        completed = True
        while not self.stop.is_set():
            completed = self._one_pass(self.bar)
            if completed:
                self.report.loops += 1
            if not completed or not opt.loop or (opt.max_loops and self.report.loops >= opt.max_loops):
                break
        self.report.interrupted = self.stop.is_set() or not completed
        self.report.wall_s = time.monotonic() - self.t0
        if not self.report.interrupted:
            self._drain()
            if self.recorder is not None and self.lock is not None:  # the outputs seen here, recorded there too
                self.recorder.wait_count(self.lock.output, self.lock.received, timeout=10.0, stop=self.stop)
            if self.recorder is not None:
                self.recorder.wait_idle(opt.record_idle, timeout=max(opt.record_idle * 10, 10.0), stop=self.stop)

    def _recording_metadata(self) -> dict[str, str]:
        """What ``stmot export`` needs of a recording, taken from the played bag: its frame clock (from its
        ``custom_data``, else its camera_info stamps) and sequence name; a warning and the rest when the bag does
        not tell."""
        from stmot_ros.bags.reader import BagReader

        custom = {"stmot.source_bag": str(self.bag.resolve())}
        try:
            with BagReader(self.bag) as reader:
                played = reader.custom_data
                clock = reader.frame_clock()
        except StmotError as exc:
            print(f"stmot replay: warning: the recording gets no frame clock (stmot export will need "
                  f"--frame-rate and --start-time): {exc}", file=sys.stderr, flush=True)
            return custom
        custom.update({"stmot.frame_rate": f"{clock.frame_rate:.17g}", "stmot.start_time_ns": str(clock.start_ns),
                       "stmot.sequence": played.get("stmot.sequence",
                                                    self.bag.stem if self.bag.is_file() else self.bag.name)})
        if "stmot.frames" in played:
            custom["stmot.frames"] = played["stmot.frames"]
        return custom

    def _finish(self) -> None:
        """Close the progress bar and the recording, and remove the player's endpoints (also after errors)."""
        if self.t0 is not None and not self.report.wall_s:
            self.report.wall_s = time.monotonic() - self.t0
        if self.bar is not None:
            self.bar.close()
        try:
            if self.recorder is not None:
                self.recorder.interrupted = self.report.interrupted or self.stop.is_set()
                rec = self.recorder.close()
                if rec is not None:
                    self.report.recorded = dict(rec.counts)
                    self.report.record_path = rec.path
                    for topic, msgtype in rec.types.items():
                        self.report.types.setdefault(topic, msgtype)
        finally:
            self._destroy_endpoints()


def play(bag: Path, options: PlayOptions | None = None, node: Node | None = None, *,
         stop: threading.Event | None = None) -> PlayReport:
    """Play ``bag`` with ``options`` (see the module doc) and return what was published and recorded.

    ``node``: publish from this node (spun in a thread of the player's unless an executor already spins it);
    None: a ROS context and node of the player's own (the Fast DDS SHM profile is put into the environment
    first unless ``options.shm_profile`` is False or a profile is already chosen). ``stop``: set it (e.g. from
    a signal handler) to end the playback early; the report then says ``interrupted`` and a recording is still
    closed into a valid bag. Raises :class:`ReplayError` for a missing bag or topic, an unknown type, a timeout
    while waiting for subscribers, acknowledgements or lockstep output.
    """
    return _Player(bag, options or PlayOptions(), node, stop).run()
