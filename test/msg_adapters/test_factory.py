"""Message factories of both flavours."""
from __future__ import annotations

import array

import numpy as np
import pytest

from msg_adapters.errors import AdapterError
from msg_adapters.factory import RclpyFactory, RosbagsFactory


def test_rosbags_factory() -> None:
    f = RosbagsFactory()
    m = f.new("std_msgs/msg/String", data="hi")
    assert m.data == "hi" and m.__msgtype__ == "std_msgs/msg/String"
    data = b"\x01\x02\x03"
    arr = f.uint8_array(data)
    assert arr.dtype == np.uint8 and arr.tolist() == [1, 2, 3]
    img = np.zeros((2, 3, 3), np.uint8)
    assert f.uint8_array(img).shape == (18,)
    with pytest.raises(AdapterError, match="dtype float64"):
        f.uint8_array(np.zeros(3))
    assert f.float64_array([1, 2]).dtype == np.float64
    assert f.byte(2) == 2 and type(f.byte(2)) is int  # what rosbags' serializer takes for a byte field
    with pytest.raises(AdapterError, match="not in the rosbags typestore"):
        f.new("nope/msg/Nope")


def test_rclpy_factory() -> None:
    pytest.importorskip("std_msgs.msg")
    f = RclpyFactory()
    m = f.new("std_msgs/msg/String", data="hi")
    assert type(m).__module__.startswith("std_msgs.msg") and m.data == "hi"
    assert f.message_class("std_msgs/msg/String") is type(m)
    a = f.uint8_array(np.arange(4, dtype=np.uint8))
    assert isinstance(a, array.array) and a.typecode == "B" and a.tolist() == [0, 1, 2, 3]
    assert f.uint8_array(b"ab").tolist() == [97, 98]
    assert f.float64_array(np.array([1, 2])) == [1.0, 2.0]
    assert f.new("diagnostic_msgs/msg/DiagnosticStatus", level=f.byte(2)).level == b"\x02"
    with pytest.raises(AdapterError, match="not available to rclpy"):
        f.new("nope_msgs/msg/Nope")
    with pytest.raises(AdapterError, match="expected 'package/msg/Name'"):
        f.new("std_msgs/String")
