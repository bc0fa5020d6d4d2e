"""``play``: what ``ros2 bag play`` (and, with ``record``, ``ros2 bag record``) does, for rosbag2 (MCAP, SQLite 3)
and ROS 1 bags (:func:`stmot_ros.replay.bag.open_reader`).

    report = play(Path("bags/TUD-Campus"), PlayOptions(rate=0, wait_for_subscribers=1))
    print(report.summary())

The bag's serialized CDR bytes are published as they are, with the recorded types and QoS, in log-time order:
at ``rate`` times the recorded pace, as fast as the subscribers acknowledge (``rate == 0``), or in lockstep with
the node's output (a frame waits for the outputs of the frames more than ``lockstep_ahead`` before it). The
rules (the acknowledgement window, what a frame is, ``/clock``, which subscriptions are waited for, recording,
frames counted, producers watched) are in ``docs/replay.md`` ("The player's rules"); this module runs them:
the pacing and ``/clock`` are in :mod:`stmot_ros.replay.pacing`, the frame bookkeeping in
:mod:`stmot_ros.replay.lockstep`, the waits on the graph in :mod:`stmot_ros.replay.matching` and
:mod:`stmot_ros.replay.graph`, :class:`PlayOptions` and :class:`PlayReport` in :mod:`stmot_ros.replay.options`
and :mod:`stmot_ros.replay.report`.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from msg_adapters.common import NS_PER_S
from stmot_ros.replay.bag import PlayedTopic, open_reader, played_topics, recording_metadata
from stmot_ros.replay.errors import ReplayError, Stopped
from stmot_ros.replay.graph import GraphNode, ProducerWatch, publishers_of
from stmot_ros.replay.lockstep import OUTPUT_DEPTH, FrameBook, OutputWaiter, frame_index, lockstep_topic
from stmot_ros.replay.matching import (SubscriberWait, check_one_producer, discover_output, discover_publishers,
                                       lockstep_ahead, producer_of, wait_matched)
from stmot_ros.replay.msgtypes import Stamp, has_header, header_stamp, message_class
from stmot_ros.replay.notices import say
from stmot_ros.replay.options import PlayOptions
from stmot_ros.replay.pacing import Pacer
from stmot_ros.replay.qos import lossless, subscription_qos
from stmot_ros.replay.recorder import Recorder, check_target
from stmot_ros.replay.report import PlayReport, Progress
from stmot_ros.replay.session import RosSession

__all__ = ["PlayOptions", "PlayReport", "play"]

OUTPUT_POLL = 0.1  # seconds: longest single wait for a lockstep output, so that a stop is noticed
SLOW_ACK = 1.0  # seconds: an acknowledgement wait longer than this is reported once
ACK_POLL = 0.1  # seconds: longest single wait for acknowledgements, so that a stop is noticed
IDLE_POLL = 0.25  # seconds: the recorder's quiet-time wait runs in slices this long, watching the producers


@dataclass
class _Span:
    """The first and last log time (ns) published in a pass."""

    first_ns: int | None = None
    last_ns: int | None = None

    @property
    def seconds(self) -> float:
        return 0.0 if self.first_ns is None or self.last_ns is None else (self.last_ns - self.first_ns) / NS_PER_S


class _Player:
    """One playback: prepared from the bag before ROS starts, then run (:meth:`run`) on a ROS session.

    Each message goes through four steps (:meth:`_play_message`): *pace* (sleep until it is due, ticking
    /clock), *gate* (lockstep: wait for earlier frames' outputs before a new frame), *publish* (with the
    acknowledgement window) and *progress*."""

    def __init__(self, bag: Path, options: PlayOptions, node: Node | None, stop: threading.Event | None) -> None:
        self.bag = Path(bag)
        self.opt = options
        self.stop = stop if stop is not None else threading.Event()
        self.reader = open_reader(self.bag)
        self.skipped: dict[str, str] = {}
        try:  # everything that can fail on the bag or the options fails here, before ROS starts
            self.topics = played_topics(self.reader, self.bag, options.topics, options.remap,
                                        skip_unknown_types=options.skip_unknown_types, skipped=self.skipped)
            for name, why in self.skipped.items():
                say(f"warning: skipping topic {name}: {why}")
            self.start_ns = self._start_ns()
            self.book = self._frame_book() if options.lockstep else None
            self.frame_topic = self.book.topic if self.book is not None else self._frame_topic()
            self.total, self.frames_per_pass = self._count_in_range()
            if options.record is not None:
                check_target(Path(options.record), options.overwrite)
        except BaseException:
            self.reader.close()
            raise
        self.by_conn = {c.id: t for t in self.topics for c in t.connections}
        self.session = RosSession(node, name=options.node_name, shm_profile=options.shm_profile)
        self.pubs: dict[str, Any] = {}          # published topic -> publisher
        self.inflight: dict[str, int] = {}      # published topic -> messages not yet acknowledged
        self.clock_pub: Any = None
        self.clock_cls: Any = None
        self.pacer = Pacer(options.rate, options.clock_hz, self._publish_clock, self.stop)
        self.waiter: OutputWaiter | None = OutputWaiter(self.book) if self.book is not None else None
        self.ahead = options.lockstep_ahead     # lockstep; None until read from the output node
        self.producer: GraphNode | None = None  # lockstep: the node publishing the output
        self.recorder: Recorder | None = None
        self.watches: list[ProducerWatch] = []  # the nodes whose output the playback depends on
        self.pass_frames = 0                    # frames played in the current pass
        self.in_pass = False                    # a pass begun and not yet ended
        self.progress: Progress | None = None
        self.warned_slow_ack = False
        self.unrecorded: str | None = None      # lockstep outputs that the recording lacks, said as a reason
        self.span = _Span()
        self.t0: float | None = None            # monotonic s: when the first pass began
        self.report = PlayReport(self.bag, {t.out: 0 for t in self.topics}, {t.out: t.msgtype for t in self.topics},
                                 skipped=dict(self.skipped))

    # -- preparation (no ROS) --------------------------------------------------------------------------
    def _start_ns(self) -> int:
        meta = self.reader
        start = meta.start_time + int(round(self.opt.start_offset * NS_PER_S))
        if start >= meta.end_time and meta.message_count:
            raise ReplayError(f"bag {self.bag}: start offset {self.opt.start_offset} s is past its end "
                              f"(duration {meta.duration / NS_PER_S:.3f} s)")
        return start

    def _count_in_range(self) -> tuple[int, int | None]:
        """(messages, frames) from the start offset on; frames: messages of the frame topic (None: it has none)."""
        frame = self.frame_topic
        if self.book is not None:
            frames: int | None = len(self.book.frames)
        else:
            frames = frame.count if frame is not None else None
        if self.opt.start_offset == 0:
            return sum(t.count for t in self.topics), frames
        ids = {c.id for c in frame.connections} if frame is not None and self.book is None else set()
        total = in_frame = 0
        for conn, _, _ in self.reader.messages(connections=self._connections(), start=self.start_ns):
            total += 1
            in_frame += conn.id in ids
        return total, (in_frame if ids else frames)

    def _frame_topic(self) -> PlayedTopic | None:
        """Without lockstep: the topic whose messages count as frames (as lockstep would choose it), if any."""
        try:
            return lockstep_topic(self.topics, self.opt.lockstep_topic, self.bag)
        except ReplayError:
            return None

    def _connections(self) -> list[Any]:
        return [c for t in self.topics for c in t.connections]

    def _frame_book(self) -> FrameBook:
        topic = lockstep_topic(self.topics, self.opt.lockstep_topic, self.bag)
        return FrameBook(topic, self.opt.lockstep_output, frame_index(self.reader, topic, self.start_ns, self.bag))

    # -- endpoints and matching --------------------------------------------------------------------------
    def _create_endpoints(self) -> None:
        node = self.session.node
        if self.waiter is not None:  # first: how far ahead to publish depends on the node that answers
            self._open_lockstep()
        for t in self.topics:
            # lockstep keeps up to lockstep_ahead + 1 frames unconfirmed: the history must hold them
            depth = max(self.opt.window, self.ahead + 2 if self.book is not None else 0)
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

    def _open_lockstep(self) -> None:
        """Find the node publishing the output, learn how far ahead to run, and subscribe to the output: within
        ``wait_timeout``, the time the node takes to tell its ``output_lag`` left out."""
        assert self.waiter is not None
        node, opt, output = self.session.node, self.opt, self.waiter.book.output
        started = time.monotonic()
        infos = discover_output(node, output, opt.lockstep_output_type is not None, [t.out for t in self.topics],
                                opt.wait_timeout, self.stop)
        check_one_producer(node, output, len(infos))
        self.producer = producer_of(infos)
        msgtype = opt.lockstep_output_type or infos[0].topic_type
        cls = message_class(msgtype, where=f"lockstep output topic {output}")
        if not has_header(cls):
            raise ReplayError(f"lockstep output topic {output}: type {msgtype} has no std_msgs/Header")
        if self.ahead is None:
            asked = time.monotonic()
            self.ahead = lockstep_ahead(node, self.producer, opt.wait_timeout)
            started += time.monotonic() - asked
        # outputs are taken when a frame needs them: up to ahead + 1 wait in the history meanwhile
        qos = subscription_qos([i.qos_profile for i in infos], max(OUTPUT_DEPTH, self.ahead + 2))
        self.waiter.open(node, cls, qos)
        wait_matched(self.waiter.subscription, output, len(infos), started + opt.wait_timeout, opt.wait_timeout,
                     self.stop)
        if self.producer is not None:
            self.watches.append(ProducerWatch(node, output, self.producer))

    def _open_recorder(self) -> None:
        """Wait (stop-aware) for the publishers of the recorded topics, open the recording, and watch them."""
        opt, node = self.opt, self.session.node
        if opt.record is None:
            return
        discover_publishers(node, opt.record_topics, opt.wait_timeout, self.stop)
        self.recorder = Recorder(opt.record, opt.record_topics, node, overwrite=opt.overwrite,
                                 log_time=opt.record_log_time, depth=opt.record_depth,
                                 discovery_timeout=opt.wait_timeout, custom_data=recording_metadata(self.bag))
        self.recorder.open()
        own = {GraphNode(n.get_namespace(), n.get_name()) for n in (node, self.waiter.node if self.waiter else None)
               if n is not None}
        watched = {(w.topic, w.producer) for w in self.watches}
        for topic in opt.record_topics:
            for producer in dict.fromkeys(publishers_of(node, topic)):
                if producer not in own and producer.known and (topic, producer) not in watched:
                    self.watches.append(ProducerWatch(node, topic, producer))

    def _wait_for_subscribers(self) -> None:
        """Until the subscriptions that matter are matched (:class:`~stmot_ros.replay.matching.SubscriberWait`):
        the consumers are the nodes publishing the lockstep output or a recorded topic, the player's excluded."""
        node, opt, book = self.session.node, self.opt, self.book
        publishers = {**self.pubs, **({"/clock": self.clock_pub} if self.clock_pub is not None else {})}
        consumed = ([book.output] if book is not None else []) + \
            (list(opt.record_topics) if self.recorder is not None else [])
        own = [n for n in (node, self.waiter.node if self.waiter else None) if n is not None]
        wait = SubscriberWait(node, self.bag, publishers, list(self.pubs), consumed,
                              {GraphNode(n.get_namespace(), n.get_name()) for n in own},
                              lockstep_output=book.output if book else None, producer=self.producer,
                              frame_topic=book.topic.out if book else None)
        wait.run(opt.wait_topics, opt.wait_for_subscribers, opt.wait_timeout, self.stop, self.session.check)

    # -- playback ----------------------------------------------------------------------------------------
    def _play_passes(self) -> None:
        """Play the range once, or ``loop`` / ``max_loops`` times; raises Stopped."""
        while not self.stop.is_set():
            self._one_pass()
            self.report.loops += 1
            if not self.opt.loop or (self.opt.max_loops and self.report.loops >= self.opt.max_loops):
                return

    def _one_pass(self) -> None:
        self.span = _Span()
        self.pass_frames = 0
        self.in_pass = True
        self.pacer.start_pass()
        if self.progress is not None:
            self.progress.restart()
        try:
            for conn, t_ns, raw in self.reader.messages(connections=self._connections(), start=self.start_ns):
                self._play_message(self.by_conn[conn.id], t_ns, raw if isinstance(raw, bytes) else bytes(raw))
            self._end_pass()
            self.in_pass = False
        finally:
            self.report.bag_s += self.span.seconds

    def _play_message(self, topic: PlayedTopic, t_ns: int, raw: bytes) -> None:
        if self.stop.is_set():
            raise Stopped
        if self.span.first_ns is None:
            self.span.first_ns = t_ns
        self.pacer.wait_until_due(t_ns)
        frame = self._gate(topic, raw, t_ns)
        self.pacer.before_publish(t_ns)
        self._publish(topic, t_ns, raw, frame)
        self._show_progress(t_ns)
        if self.watches:
            self._check_producers()

    def _gate(self, topic: PlayedTopic, raw: bytes, t_ns: int) -> Stamp | None:
        """Lockstep: the stamp of the frame ``raw`` belongs to (None: no frame's), after waiting, when it starts
        a new frame, for the outputs of the frames more than ``ahead`` before it."""
        book = self.book
        if book is None or not topic.header:
            return None
        stamp = header_stamp(raw)
        if stamp not in book.frames:
            return None
        wait_before = book.admit(stamp, self.ahead)
        if wait_before is not None:
            self._confirm_frames_before(wait_before)
            self.pacer.paused(t_ns)
        return stamp

    def _confirm_frames_before(self, index: int) -> None:
        """Wait for the output of every started frame before frame ``index``; raises Stopped, and ReplayError
        when one does not come within ``lockstep_timeout``."""
        book, waiter = self.book, self.waiter
        for stamp, k in book.due_before(index):
            deadline = time.monotonic() + self.opt.lockstep_timeout
            while stamp not in book.seen:
                if self.stop.is_set():
                    raise Stopped
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise ReplayError(
                        f"lockstep: no message with header stamp {stamp[0]}.{stamp[1]:09d} arrived on "
                        f"{book.output} within {self.opt.lockstep_timeout:.1f} s after frame {k + 1} of "
                        f"{len(book.frames)} ({book.topic.name} and the messages sharing its stamp) was "
                        f"published (bag {self.bag})")
                waiter.wait(min(OUTPUT_POLL, remaining))
                self._check_producers()
            check_one_producer(self.session.node, book.output, waiter.publisher_count())
            self.session.check()
            book.confirm(stamp)
            self.report.frames += 1
            self._frame_played()

    def _publish(self, topic: PlayedTopic, t_ns: int, raw: bytes, frame: Stamp | None) -> None:
        if frame is not None and self.report.loops == 0:  # first pass: loops repeat the stamps
            self.report.frame_sent_ns.setdefault(frame, time.time_ns())
        self.pubs[topic.out].publish(raw)
        self.report.published[topic.out] += 1
        self.span.last_ns = t_ns
        if self.book is None and topic is self.frame_topic:  # lockstep counts a frame when its output arrives
            self._frame_played()
        if self.opt.lossless and frame is None:  # a frame's messages are confirmed by its output instead
            self.inflight[topic.out] += 1
            if self.inflight[topic.out] >= self.opt.window:
                self._wait_acked(topic.out)
        self.session.check()

    def _show_progress(self, t_ns: int) -> None:
        if self.progress is not None:
            now = time.monotonic()
            played_s = self.report.bag_s + (t_ns - self.span.first_ns) / NS_PER_S
            self.progress.update(now, played_s, now - self.t0)

    def _frame_played(self) -> None:
        self.pass_frames += 1
        self.report.frames_played += 1

    def _outputs_seen(self) -> int:
        """Outputs received so far (lockstep and recording): a count that grows while the producers live."""
        return (self.book.received if self.book is not None else 0) + \
            (sum(self.recorder.counts.values()) if self.recorder is not None else 0)

    def _check_producers(self) -> None:
        """ReplayError naming the producer when a watched one is gone (:class:`~stmot_ros.replay.graph.
        ProducerWatch`; each looks at most every WATCH_PERIOD_S), and an error of the recording (a full disk)."""
        if self.recorder is not None:
            self.recorder.check()
        for watch in self.watches:
            if (why := watch.poll(self._outputs_seen)) is not None:
                raise ReplayError(self._gone(watch, why))

    def _gone(self, watch: ProducerWatch, why: str) -> str:
        n = self.frames_per_pass
        where = (f"frame {self.pass_frames} of {n}" if n is not None else
                 f"{sum(self.report.published.values())} messages")
        if self.opt.loop:
            where += f" of pass {self.report.loops + 1}"
        return f"the publisher of {watch.topic} (node {watch.producer.fqn}) is gone after {where} ({why})"

    def _end_pass(self) -> None:
        """Everything delivered, the last frames confirmed."""
        if self.opt.lossless:
            for out in self.pubs:
                self._wait_acked(out)
        if self.book is not None:
            self._confirm_frames_before(len(self.book.frames) + 1)
            # once more from the graph: a second producer discovered late answered frames twice
            check_one_producer(self.session.node, self.book.output,
                               len(self.session.node.get_publishers_info_by_topic(self.book.output)))
            self.book.reset()

    def _publish_clock(self, t_ns: int) -> None:
        msg = self.clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), NS_PER_S)
        self.clock_pub.publish(msg)
        self.report.clock_published += 1

    def _wait_acked(self, out: str) -> None:
        """Wait until every subscriber acknowledged what ``out`` published; raises Stopped, and ReplayError
        after ``ack_timeout``; says once when it takes more than ``SLOW_ACK``."""
        pub = self.pubs[out]
        start = time.monotonic()
        deadline = start + self.opt.ack_timeout
        while not pub.wait_for_all_acked(Duration(seconds=ACK_POLL)):
            if self.stop.is_set():
                raise Stopped
            now = time.monotonic()
            if now >= deadline:
                raise ReplayError(f"topic {out}: messages not acknowledged by its {pub.get_subscription_count()} "
                                  f"subscriber(s) within {self.opt.ack_timeout:.1f} s (bag {self.bag})")
            self._check_producers()
            if now - start > SLOW_ACK and not self.warned_slow_ack:
                self.warned_slow_ack = True
                say(f"warning: acknowledgements on {out} take over {SLOW_ACK} s: a subscriber is slow, or the "
                    f"Fast DDS writers announce their data only every 3 s (the default heartbeat period; "
                    f"config/fastdds_shm.xml sets 5 ms, FASTRTPS_DEFAULT_PROFILES_FILE="
                    f"{os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE', '')!r})")
        self.inflight[out] = 0

    # -- the run -----------------------------------------------------------------------------------------
    def run(self) -> PlayReport:
        failure: BaseException | None = None
        try:
            with self.session:
                try:
                    self._run()
                except BaseException as exc:
                    failure = exc
                    raise
                finally:  # while the node still exists
                    self._finish(failure)
        except KeyboardInterrupt:
            self.report.interrupted = True
            raise
        except ReplayError as exc:
            if failure is exc and self.report.record_path is not None:  # the error line says what is left
                raise ReplayError(f"{exc}; the recording {self.report.record_path} is kept, marked incomplete "
                                  f"({self.report.progress_text()})") from exc
            raise
        finally:
            self.reader.close()
        return self.report

    def _run(self) -> None:
        try:
            self._create_endpoints()
            self._open_recorder()
            self._wait_for_subscribers()
            if self.opt.progress:
                self.progress = Progress(None if self.opt.loop else self.total, self.bag.name)
            self.t0 = time.monotonic()
            self._play_passes()
        except Stopped:
            pass
        self.report.interrupted = self.stop.is_set()
        if self.t0 is not None:
            self.report.wall_s = time.monotonic() - self.t0
        if not self.report.interrupted:
            self._drain()
            self._wait_recorded()

    def _wait_recorded(self) -> None:
        """After the playback: until the recording holds every output lockstep saw and the recorded topics are
        quiet for ``record_idle`` s, watching the producers meanwhile; then one last look at them. A producer
        gone is an error; outputs not recorded mark the recording incomplete."""
        rec, opt = self.recorder, self.opt
        if rec is None:
            return
        if self.book is not None and not rec.wait_count(self.book.output, self.book.received, timeout=10.0,
                                                        stop=self.stop):
            if not self.stop.is_set():
                got = rec.counts.get(self.book.output, 0)
                self.unrecorded = (f"the recording holds {got} of the {self.book.received} outputs on "
                                   f"{self.book.output} that the lockstep received")
                say(f"warning: {self.unrecorded}")
        deadline = time.monotonic() + max(opt.record_idle * 10, 10.0)
        while rec.idle_for() < opt.record_idle and time.monotonic() < deadline and not self.stop.is_set():
            rec.wait_idle(opt.record_idle, timeout=IDLE_POLL, stop=self.stop)
            self._check_producers()
        if self.book is None:  # lockstep confirmed every frame's output already
            for watch in self.watches:
                if (why := watch.confirm(stop=self.stop)) is not None:
                    raise ReplayError(self._gone(watch, why))

    def _drain(self) -> None:
        """Let reliable messages reach their subscribers before the publishers go away."""
        deadline = time.monotonic() + min(self.opt.ack_timeout, 10.0)
        for pub in self.pubs.values():
            if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            while not pub.wait_for_all_acked(Duration(seconds=ACK_POLL)):
                if self.stop.is_set() or time.monotonic() >= deadline:
                    break
                self._check_producers()  # a killed subscriber acknowledges nothing: say so, not wait it out

    def _finish(self, failure: BaseException | None) -> None:
        """Close the progress bar and the recording (marked incomplete, with why, when the playback did not
        finish), and remove the player's endpoints (also after errors)."""
        if self.t0 is not None and not self.report.wall_s:
            self.report.wall_s = time.monotonic() - self.t0
        if self.progress is not None:
            self.progress.close()
        report = self.report
        report.interrupted = report.interrupted or self.stop.is_set() or isinstance(failure, KeyboardInterrupt)
        report.incomplete_reason = self._incomplete_reason(failure)
        if self.frames_per_pass is not None:  # the passes begun: those played, and one cut short (or none yet)
            report.frames_expected = self.frames_per_pass * max(1, report.loops + self.in_pass)
        try:
            if self.recorder is not None:
                self.recorder.interrupted = report.interrupted
                if report.incomplete_reason is not None:
                    self.recorder.mark_incomplete(report.incomplete_reason, frames_expected=report.frames_expected,
                                                  frames_played=report.frames_played)
                rec = self.recorder.close()
                if rec is not None:
                    self.report.recorded = dict(rec.counts)
                    self.report.record_path = rec.path
                    for topic, msgtype in rec.types.items():
                        self.report.types.setdefault(topic, msgtype)
        finally:
            self._destroy_endpoints()

    def _incomplete_reason(self, failure: BaseException | None) -> str | None:
        """Why the playback did not finish (None: it did): interrupted, the error, outputs not recorded."""
        if self.report.interrupted:
            return "interrupted"
        if failure is not None:
            return str(failure) or type(failure).__name__
        return self.unrecorded

    def _destroy_endpoints(self) -> None:
        """Remove what the player created on the node (it may be the caller's, which lives on)."""
        node = self.session.node
        if node is None:
            return
        for pub in [*self.pubs.values(), self.clock_pub]:
            if pub is not None:
                node.destroy_publisher(pub)
        self.pubs, self.clock_pub = {}, None
        for watch in self.watches:
            watch.close()
        self.watches = []
        if self.waiter is not None:
            self.waiter.close()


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
