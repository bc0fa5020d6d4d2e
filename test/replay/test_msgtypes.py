"""Message classes by name, and header stamps straight from CDR bytes (no DDS traffic)."""
from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image
from std_msgs.msg import String

from msg_adapters.typestore import typestore
from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.msgtypes import has_header, header_stamp, message_class, stamp_ns
from test.replay.bags import detections


def test_message_class() -> None:
    assert message_class("sensor_msgs/msg/Image", where="t") is Image
    assert message_class("std_msgs/String", where="t") is String  # ROS 1 spelling
    assert message_class("vision_msgs/msg/Detection2DArray", where="t").__name__ == "Detection2DArray"
    with pytest.raises(ReplayError, match=r"^bag b, topic /x: unknown message type 'nope_msgs/msg/A'"):
        message_class("nope_msgs/msg/A", where="bag b, topic /x")
    with pytest.raises(ReplayError, match="has no message 'Nope'"):
        message_class("std_msgs/msg/Nope", where="t")
    with pytest.raises(ReplayError, match="not of the form"):
        message_class("Image", where="t")


def test_header_stamp_from_cdr() -> None:
    assert has_header(Image) and not has_header(String)
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1700000001, 250
    raw = serialize_message(msg)
    assert header_stamp(raw) == (1700000001, 250) and stamp_ns(header_stamp(raw)) == 1700000001_000000250
    ts = typestore()  # rosbags' CDR (what bags hold)
    raw = ts.serialize_cdr(detections(ts, 1_700_000_002_000_000_123, 0), "vision_msgs/msg/Detection2DArray")
    assert header_stamp(raw) == (1700000002, 123)
    big = bytes([0, 0, 0, 0]) + (5).to_bytes(4, "big") + (6).to_bytes(4, "big")  # CDR_BE
    assert header_stamp(big) == (5, 6)
    with pytest.raises(ValueError):
        header_stamp(b"\x00\x01\x00\x00")
