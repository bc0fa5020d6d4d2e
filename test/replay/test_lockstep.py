"""Lockstep bookkeeping (:mod:`stmot_ros.replay.lockstep`): frames of a bag and which outputs a new frame
waits for (no ROS), and the wait for outputs over DDS in this process (a claimed domain)."""
from __future__ import annotations

import time
from pathlib import Path

import pytest

from stmot_ros.replay import ReplayError
from stmot_ros.replay.bag import open_reader, played_topics
from stmot_ros.replay.lockstep import FrameBook, OutputWaiter, frame_index, lockstep_topic
from test.replay.bags import DETS, IMAGE, BagInfo, make_unknown_type_bag
from test.ros_env import DomainClaim, rclpy_context, ros_domain  # noqa: F401

S = [(100 + k, 0) for k in range(6)]  # header stamps of six frames


def book() -> FrameBook:
    return FrameBook(None, "/tracks", {s: k for k, s in enumerate(S)})  # type: ignore[arg-type]  # topic unused


def test_strict_lockstep_waits_for_the_previous_frame() -> None:
    b = book()
    assert b.admit(S[0], ahead=0) is None           # nothing started yet: no wait
    assert b.admit(S[0], ahead=0) is None           # another message of the same frame
    assert b.admit(S[1], ahead=0) == 1              # frame 1 starts: every output before frame 1 first
    assert b.due_before(1) == [(S[0], 0)]
    b.confirm(S[0])
    assert b.admit(S[1], ahead=0) is None and b.pending == {S[1]: 1} and b.highest == 1


def test_ahead_lets_that_many_frames_go_unconfirmed() -> None:
    b = book()
    waits = [b.admit(s, ahead=2) for s in S[:4]]
    assert waits == [None, -1, 0, 1]
    assert b.due_before(-1) == [] and b.due_before(0) == []  # frames 1 and 2 go out without waiting
    assert b.due_before(1) == [(S[0], 0)]                     # frame 3 needs frame 0's output
    assert b.due_before(10) == [(S[0], 0), (S[1], 1), (S[2], 2), (S[3], 3)]  # oldest first


def test_outputs_are_counted_and_a_pass_resets_the_frames() -> None:
    from rclpy.serialization import serialize_message
    from vision_msgs.msg import Detection2DArray

    b = book()
    msg = Detection2DArray()
    msg.header.stamp.sec = 103
    b.on_output(serialize_message(msg))
    b.on_output(serialize_message(msg))
    assert b.seen == {(103, 0)} and b.received == 2
    b.admit(S[0], ahead=0)
    b.reset()
    assert (b.seen, b.pending, b.highest, b.received) == (set(), {}, -1, 2)  # outputs count over all passes


def test_lockstep_topic_and_frames_of_a_bag(bag30: BagInfo, tmp_path: Path) -> None:
    reader = open_reader(bag30.path)
    try:
        topics = played_topics(reader, bag30.path, [], {})
        topic = lockstep_topic(topics, None, bag30.path)
        assert topic.name == IMAGE
        frames = frame_index(reader, topic, reader.start_time, bag30.path)
        assert list(frames) == bag30.stamps and list(frames.values()) == list(range(30))
        assert lockstep_topic(topics, DETS, bag30.path).name == DETS
        with pytest.raises(ReplayError, match="lockstep topic /nope is not a played topic"):
            lockstep_topic(topics, "/nope", bag30.path)
        assert lockstep_topic([t for t in topics if t.name != IMAGE], None, bag30.path).name == DETS  # no images
        with pytest.raises(ReplayError, match="no lockstep topic: it has neither of"):
            lockstep_topic([t for t in topics if t.name not in (IMAGE, DETS)], None, bag30.path)
        with pytest.raises(ReplayError, match="lockstep topic /camera/image_raw: no message to play"):
            frame_index(reader, topic, reader.end_time + 1, bag30.path)
    finally:
        reader.close()
    bag = make_unknown_type_bag(tmp_path / "unknown")
    reader = open_reader(bag)
    try:
        topics = played_topics(reader, bag, [], {}, skip_unknown_types=True)
        with pytest.raises(ReplayError, match="type std_msgs/msg/String has no std_msgs/Header"):
            lockstep_topic(topics, "/chatter", bag)
    finally:
        reader.close()


def test_the_output_wait_takes_every_output(ros_domain: DomainClaim) -> None:  # noqa: F811
    """Each output once, also several that arrived together, and a wait returns when none comes."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from vision_msgs.msg import Detection2DArray

    with rclpy_context(ros_domain.domain_id) as ctx:
        beside = rclpy.create_node("lockstep_test", context=ctx)
        b = FrameBook(None, "/out", {})  # type: ignore[arg-type]
        waiter = OutputWaiter(b)
        assert waiter.publisher_count() == 0
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        waiter.open(beside, Detection2DArray, qos)
        assert waiter.node.get_name() == "lockstep_test_lockstep"
        pub = beside.create_publisher(Detection2DArray, "/out", qos)
        deadline = time.monotonic() + 15
        while (pub.get_subscription_count() < 1 or waiter.publisher_count() < 1) and time.monotonic() < deadline:
            waiter.wait(0.01)
        assert waiter.publisher_count() == 1
        try:
            def send(sec: int) -> None:
                msg = Detection2DArray()
                msg.header.stamp.sec = sec
                pub.publish(serialize_message(msg))

            def wait_for(stamps: set[tuple[int, int]]) -> None:
                until = time.monotonic() + 10
                while not stamps <= b.seen and time.monotonic() < until:
                    waiter.wait(0.1)
                assert stamps <= b.seen

            send(1)
            wait_for({(1, 0)})
            for sec in (2, 3, 4):
                send(sec)
            wait_for({(2, 0), (3, 0), (4, 0)})
            assert b.received == 4
            waiter.wait(0.05)  # nothing more comes: it returns
            assert b.received == 4
        finally:
            waiter.close()
            waiter.close()  # idempotent
            assert waiter.node is None and waiter.publisher_count() == 0
            beside.destroy_node()
