"""QoS between rosbag2 metadata and rclpy (no DDS traffic)."""
from __future__ import annotations

from rclpy.duration import Duration, Infinite
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosHistory, QosReliability, QosTime

from stmot_ros.replay.qos import lossless, playback_qos, recorded_qos, subscription_qos
from test.replay.bags import qos


def test_playback_qos_follows_the_recorded_publishers() -> None:
    p = playback_qos("/camera/image_raw", [qos(reliable=False, depth=5)])
    assert (p.reliability, p.durability, p.history, p.depth) == \
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE, HistoryPolicy.KEEP_LAST, 5)
    p = playback_qos("/x", [qos(transient=True, depth=3), qos(depth=7)])  # mixed: volatile, largest depth
    assert (p.reliability, p.durability, p.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 7)
    p = playback_qos("/x", [qos(transient=True, depth=3), qos(transient=True, reliable=False)])
    assert (p.reliability, p.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.TRANSIENT_LOCAL)
    p = playback_qos("/x", [])  # no profiles recorded: the ROS default
    assert (p.reliability, p.durability, p.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10)
    # infinite (rosbag2's sentinel) durations stay unset; a finite one is kept
    finite = qos()._replace(lifespan=QosTime(2, 500))
    assert playback_qos("/x", [finite]).lifespan == Duration(seconds=2, nanoseconds=500)
    assert playback_qos("/x", [qos()]).deadline == QoSProfile(depth=1).deadline


def test_tf_static_is_always_transient_local_and_keeps_every_message() -> None:
    for offered in ([], [qos(reliable=False, depth=1)], [qos(transient=True, depth=1)]):
        p = playback_qos("/tf_static", offered, message_count=4)
        assert (p.reliability, p.durability, p.depth) == \
            (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, max(4, offered[0].depth if offered else 10))


def test_lossless_is_reliable_with_room_for_the_window() -> None:
    p = lossless(playback_qos("/img", [qos(reliable=False, depth=2)]), window=8)
    assert (p.reliability, p.depth, p.durability) == (ReliabilityPolicy.RELIABLE, 8, DurabilityPolicy.VOLATILE)


def test_recorded_and_subscription_qos() -> None:
    offered = QoSProfile(depth=0, history=HistoryPolicy.UNKNOWN, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    offered.deadline = Infinite
    q = recorded_qos(offered)
    assert (q.history, q.depth, q.reliability, q.durability) == \
        (QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)
    assert q.deadline == QosTime(9223372036, 854775807)
    s = subscription_qos([offered], 50)
    assert (s.reliability, s.durability, s.depth) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 50)
    best = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    s = subscription_qos([offered, best], 50)
    assert (s.reliability, s.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
