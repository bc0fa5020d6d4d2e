"""Lockstep bookkeeping: which messages form a frame, which frames await their output, and the wait for it.

A *frame* is every message whose header stamp equals the stamp of a message of the lockstep topic
(:func:`lockstep_topic`, :func:`frame_index`). :class:`FrameBook` (no ROS) records the frames started and the
output stamps seen, and says, when a frame starts, before which frame every earlier output must have arrived:
with ``ahead`` frames allowed in flight, frame ``k`` waits for the outputs of the frames before ``k - ahead``.

:class:`OutputWaiter` holds the output subscription on a node of its own with an executor of its own, which
only the thread that publishes the frames spins: an output then wakes that thread directly, with no hand-over
from the session's spin thread. Its node has the one subscription (no parameter services, no rosout). The
executor is rclpy's ``EventsExecutor`` (``rclpy.experimental``, rclpy >= 7.1.4), whose pass runs in C++; where
rclpy has none, the ``SingleThreadedExecutor``, whose pass in Python rebuilds a wait set and a timeout timer
each time (``python -m stmot_ros.replay.bench lockstep-wait`` compares them with each other and with a wait
set of the subscription alone).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from stmot_ros.replay.bag import BagSource, PlayedTopic
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import Stamp, header_stamp

try:
    from rclpy.experimental import EventsExecutor as _OutputExecutor
except ImportError:  # rclpy before 7.1.4
    _OutputExecutor = SingleThreadedExecutor

LOCKSTEP_TOPICS = ("/camera/image_raw", "/camera/image_raw/compressed", "/detections")  # the last: no images
OUTPUT_DEPTH = 100  # history of the output subscription: outputs taken lazily must not be overwritten


def lockstep_topic(topics: Sequence[PlayedTopic], name: str | None, bag: Path) -> PlayedTopic:
    """The played topic whose header stamps define the frames: ``name``, else the first of
    :data:`LOCKSTEP_TOPICS` the bag has; ReplayError naming the bag when there is none or it has no header."""
    names = {t.name: t for t in topics}
    if name is not None:
        if name not in names:
            raise ReplayError(f"bag {bag}: lockstep topic {name} is not a played topic (played: {', '.join(names)})")
    else:
        name = next((n for n in LOCKSTEP_TOPICS if n in names), None)
        if name is None:
            raise ReplayError(f"bag {bag}: no lockstep topic: it has neither of {', '.join(LOCKSTEP_TOPICS)} among "
                              f"the played topics; choose one with --lockstep-topic")
    topic = names[name]
    if not topic.header:
        raise ReplayError(f"bag {bag}, lockstep topic {name}: type {topic.msgtype} has no std_msgs/Header")
    return topic


def frame_index(reader: BagSource, topic: PlayedTopic, start_ns: int, bag: Path) -> dict[Stamp, int]:
    """Header stamp -> frame index (in bag order) of the messages of ``topic`` from ``start_ns`` on."""
    frames: dict[Stamp, int] = {}
    for _, _, raw in reader.messages(connections=topic.connections, start=start_ns):
        frames.setdefault(header_stamp(raw), len(frames))
    if not frames:
        raise ReplayError(f"bag {bag}, lockstep topic {topic.name}: no message to play")
    return frames


@dataclass
class FrameBook:
    """The frames of a pass (``frames``: stamp -> index), those started and not yet confirmed (``pending``),
    the highest index started, and the output stamps seen (``seen``; ``received`` counts outputs over all
    passes)."""

    topic: PlayedTopic
    output: str
    frames: dict[Stamp, int]
    seen: set[Stamp] = field(default_factory=set)
    received: int = 0
    pending: dict[Stamp, int] = field(default_factory=dict)
    highest: int = -1

    def on_output(self, raw: bytes) -> None:
        """An output message arrived (serialized; its header stamp names its frame)."""
        self.seen.add(header_stamp(raw))
        self.received += 1

    def admit(self, stamp: Stamp, ahead: int) -> int | None:
        """A message of the frame with header ``stamp`` (one of ``frames``) goes out next. Returns the frame
        index before which every started frame's output must arrive first, or None when it need not wait: it
        belongs to a frame started already, or none is pending."""
        k = self.frames[stamp]
        wait_before = None
        if k > self.highest:
            if self.pending:
                wait_before = k - ahead
            self.highest = k
        self.pending.setdefault(stamp, k)
        return wait_before

    def due_before(self, index: int) -> list[tuple[Stamp, int]]:
        """The pending frames before frame ``index``, as (stamp, index), oldest first."""
        return sorted(((s, k) for s, k in self.pending.items() if k < index), key=lambda sk: sk[1])

    def confirm(self, stamp: Stamp) -> None:
        """The output of the pending frame ``stamp`` arrived."""
        del self.pending[stamp]

    def reset(self) -> None:
        """The end of a pass: the next pass plays the same stamps again."""
        self.seen.clear()
        self.pending.clear()
        self.highest = -1


class OutputWaiter:
    """The subscription to the lockstep output, on a node and executor of its own (see the module doc)."""

    def __init__(self, book: FrameBook) -> None:
        self.book = book
        self.node: Node | None = None
        self.executor: Executor | None = None
        self.subscription: Any = None

    def open(self, beside: Node, cls: Any, qos: QoSProfile) -> None:
        """Create the node (named after ``beside``, in its context), its executor and the raw subscription."""
        self.node = rclpy.create_node(f"{beside.get_name()}_lockstep", namespace=beside.get_namespace(),
                                      context=beside.context, start_parameter_services=False, enable_rosout=False)
        self.executor = _OutputExecutor(context=beside.context)
        self.executor.add_node(self.node)
        self.subscription = self.node.create_subscription(cls, self.book.output, self.book.on_output, qos, raw=True)

    def publisher_count(self) -> int:
        """Publishers the output subscription matched (0 before :meth:`open`)."""
        return self.subscription.get_publisher_count() if self.subscription is not None else 0

    def wait(self, timeout_s: float) -> None:
        """Take an output that has arrived, or wait up to ``timeout_s`` for one and take it (an executor pass;
        the frame loop calls it until the output it needs is seen)."""
        assert self.executor is not None
        self.executor.spin_once(timeout_sec=timeout_s)

    def close(self) -> None:
        """Destroy the node (with its subscription) and the executor (idempotent)."""
        if self.executor is not None and self.node is not None:
            self.executor.remove_node(self.node)
            self.executor.shutdown(timeout_sec=1.0)
        if self.node is not None:
            self.node.destroy_node()
        self.node = self.executor = self.subscription = None
