"""DiagnosticArray from status records and back, for either flavour."""
from __future__ import annotations

import pytest

from msg_adapters.diagnostics import DIAGNOSTIC_ARRAY, LEVELS, diagnostic_array, diagnostic_values
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RclpyFactory, RosbagsFactory
from msg_adapters.typestore import typestore

VALUES = {"frames": 12, "latency_p50_ms": 4.56789, "calibrated": True, "rate_image_hz": 25.0, "note": "x"}


@pytest.mark.parametrize("level", sorted(LEVELS))
def test_round_trip_of_level_message_and_values(level: str) -> None:
    msg = diagnostic_array(RosbagsFactory(), 1_000_000_123, "stmot_ros: tracker", "/stmot_node", level, "tracking",
                           VALUES)
    assert msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 123 and msg.header.frame_id == ""
    status = msg.status[0]
    assert (status.name, status.hardware_id) == ("stmot_ros: tracker", "/stmot_node")
    got_level, message, values = diagnostic_values(msg)
    assert got_level == LEVELS[level] and message == "tracking"
    # floats with three decimals, everything else as str(); the order is kept
    assert values == {"frames": "12", "latency_p50_ms": "4.568", "calibrated": "True", "rate_image_hz": "25.000",
                      "note": "x"}
    assert list(values) == list(VALUES)


def test_rclpy_flavour_reads_back_and_matches_the_serialized_rosbags_one() -> None:
    pytest.importorskip("diagnostic_msgs.msg")
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    rc = diagnostic_array(RclpyFactory(), 5, "n", "h", "WARN", "w", VALUES)
    rb = diagnostic_array(RosbagsFactory(), 5, "n", "h", "WARN", "w", VALUES)
    assert diagnostic_values(rc) == diagnostic_values(rb) == (1, "w", diagnostic_values(rb)[2])
    raw = bytes(typestore().serialize_cdr(rb, DIAGNOSTIC_ARRAY))  # the rosbags flavour serializes (byte level)
    assert deserialize_message(raw, DiagnosticArray) == rc


def test_unknown_level_and_bad_stamp_fail() -> None:
    with pytest.raises(KeyError):
        diagnostic_array(RosbagsFactory(), 0, "n", "h", "FINE", "", {})
    with pytest.raises(AdapterError, match="stamp"):
        diagnostic_array(RosbagsFactory(), -1, "n", "h", "OK", "", {})
