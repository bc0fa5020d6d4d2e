"""Track markers: one CYLINDER per placed track with its id, a DELETE per ended track, for either flavour."""
from __future__ import annotations

import pytest

from msg_adapters.factory import RclpyFactory, RosbagsFactory
from msg_adapters.markers import MARKER_ARRAY, NAMESPACE, track_markers
from msg_adapters.typestore import typestore

STAMP = 1_700_000_000_250_000_000


def test_placed_tracks_and_ended_ones() -> None:
    msg = track_markers(RosbagsFactory(), STAMP, "odom", [(3, (1.5, -2.0)), (11, (0.0, 4.0))], [5])
    add, add2, delete = msg.markers
    assert [(m.id, m.action, m.type) for m in msg.markers] == [(3, 0, 3), (11, 0, 3), (5, 2, 3)]
    assert all(m.ns == NAMESPACE and m.header.frame_id == "odom" for m in msg.markers)
    assert (add.header.stamp.sec, add.header.stamp.nanosec) == divmod(STAMP, 10**9)
    assert (add.pose.position.x, add.pose.position.y, add.pose.position.z) == (1.5, -2.0, 0.9)
    assert add.pose.orientation.w == 1.0 and add.text == "3" and delete.text == "5"
    assert (add.scale.x, add.scale.y, add.scale.z) == (0.6, 0.6, 1.8)
    assert add.lifetime.sec == 0 and add.lifetime.nanosec == 0  # forever, until deleted
    # a stable colour per id, different between ids, valid RGBA
    again = track_markers(RosbagsFactory(), STAMP + 1, "odom", [(3, (9.0, 9.0))], []).markers[0]
    assert (again.color.r, again.color.g, again.color.b) == (add.color.r, add.color.g, add.color.b)
    assert (add.color.r, add.color.g, add.color.b) != (add2.color.r, add2.color.g, add2.color.b)
    assert all(0.0 <= c <= 1.0 for m in msg.markers for c in (m.color.r, m.color.g, m.color.b)) and add.color.a > 0
    assert track_markers(RosbagsFactory(), STAMP, "odom", [], []).markers == []


def test_serializes_and_rclpy_reads_the_same() -> None:
    """rosbags serializes the rosbags flavour; rclpy reads those bytes as the message its own flavour makes (through
    its serializer too: the colours are float32 on the wire)."""
    pytest.importorskip("visualization_msgs.msg")
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    tracks, ended = [(7, (2.0, 3.0))], [8, 9]
    raw = bytes(typestore().serialize_cdr(track_markers(RosbagsFactory(), STAMP, "map", tracks, ended), MARKER_ARRAY))
    own = serialize_message(track_markers(RclpyFactory(), STAMP, "map", tracks, ended))
    assert deserialize_message(raw, MarkerArray) == deserialize_message(own, MarkerArray)
