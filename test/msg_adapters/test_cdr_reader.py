"""The CDR reader gives what valid_detection_rows gives for the deserialized message, and rejects bad bytes."""
from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from msg_adapters.cdr import Detection2DArrayEncoder
from msg_adapters.cdr_reader import detection_rows_from_cdr
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.typestore import typestore
from msg_adapters.vision import DETECTION_ARRAY, DetectionRows, valid_detection_rows

TEXTS = ["", "a", "ab", "abc", "camera", "pedestrian", "Fußgänger", "7", "12345678"]
SPECIAL = [np.nan, np.inf, -np.inf, 0.0, -3.0]


def random_array(rng: np.random.Generator, f: RosbagsFactory) -> Any:
    """A Detection2DArray with random strings, 0-3 results per detection and some invalid boxes and scores."""
    def text() -> str:
        return TEXTS[rng.integers(len(TEXTS))]

    def value(low: float, high: float) -> float:
        return float(SPECIAL[rng.integers(len(SPECIAL))]) if rng.random() < 0.1 else float(rng.uniform(low, high))

    def header() -> Any:
        stamp = f.new("builtin_interfaces/msg/Time", sec=int(rng.integers(0, 2**31)),
                      nanosec=int(rng.integers(0, 10**9)))
        return f.new("std_msgs/msg/Header", stamp=stamp, frame_id=text())
    dets = []
    for _ in range(rng.integers(0, 6)):
        results = []
        for _ in range(rng.integers(0, 4)):
            pose = f.new("geometry_msgs/msg/PoseWithCovariance",
                         pose=f.new("geometry_msgs/msg/Pose",
                                    position=f.new("geometry_msgs/msg/Point", x=value(-9, 9), y=1.0, z=2.0),
                                    orientation=f.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)),
                         covariance=f.float64_array(rng.uniform(-1, 1, 36)))
            results.append(f.new("vision_msgs/msg/ObjectHypothesisWithPose",
                                 hypothesis=f.new("vision_msgs/msg/ObjectHypothesis", class_id=text(),
                                                  score=value(-5, 5)), pose=pose))
        bbox = f.new("vision_msgs/msg/BoundingBox2D",
                     center=f.new("vision_msgs/msg/Pose2D",
                                  position=f.new("vision_msgs/msg/Point2D", x=value(-50, 900), y=value(-50, 600)),
                                  theta=value(-1, 1)),
                     size_x=value(-10, 300), size_y=value(-10, 300))
        dets.append(f.new("vision_msgs/msg/Detection2D", header=header(), results=results, bbox=bbox, id=text()))
    return f.new(DETECTION_ARRAY, header=header(), detections=dets)


def same_rows(got: DetectionRows, want: DetectionRows) -> None:
    assert (got.stamp_ns, got.frame_id, got.class_ids, got.ids) == \
        (want.stamp_ns, want.frame_id, want.class_ids, want.ids)
    assert got.boxes.shape == want.boxes.shape and got.boxes.dtype == np.float64
    np.testing.assert_array_equal(got.boxes, want.boxes)
    np.testing.assert_array_equal(got.scores, want.scores)


@pytest.mark.parametrize("little_endian", [True, False])
def test_reader_matches_the_deserialized_message(little_endian: bool) -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(11)
    dropped = 0
    for _ in range(300):
        msg = random_array(rng, f)
        raw = bytes(store.serialize_cdr(msg, DETECTION_ARRAY, little_endian=little_endian))
        got, bad = detection_rows_from_cdr(raw)
        want, want_bad = valid_detection_rows(msg)
        same_rows(got, want)
        assert bad == want_bad
        dropped += bad
    assert dropped > 20  # the invalid rows were exercised


def test_reader_reads_what_rclpy_and_the_encoder_write() -> None:
    from rclpy.serialization import deserialize_message
    from vision_msgs.msg import Detection2DArray
    rng = np.random.default_rng(3)
    boxes, scores = rng.uniform(1, 500, (7, 4)), rng.uniform(0, 1, 7)
    raw = Detection2DArrayEncoder("cam", "car").encode(1_700_000_000_123_456_789, boxes, scores, list(range(7)))
    got, bad = detection_rows_from_cdr(raw)
    same_rows(got, valid_detection_rows(deserialize_message(raw, Detection2DArray))[0])
    assert bad == 0 and got.ids == tuple(str(i) for i in range(7)) and got.class_ids == ("car",) * 7


def test_truncated_or_foreign_bytes_raise_adapter_error() -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(5)
    msg = random_array(rng, f)
    while not len(msg.detections):
        msg = random_array(rng, f)
    raw = bytes(store.serialize_cdr(msg, DETECTION_ARRAY))
    for cut in range(len(raw)):
        with pytest.raises(AdapterError, match=r"Detection2DArray: (not a CDR message|[\w\[\]., ]+ at byte \d+ of "
                                               rf"{max(cut, 4)}: )"):
            detection_rows_from_cdr(raw[:cut])
    with pytest.raises(AdapterError, match="not a CDR message"):
        detection_rows_from_cdr(b"\x07\x07" + raw[2:])
    huge = bytearray(raw)
    offset = 4 + 8 + 4 + len(msg.header.frame_id.encode()) + 1  # the detections count, after header.frame_id
    offset += -(offset - 4) % 4
    huge[offset:offset + 4] = (2**31).to_bytes(4, "little")
    with pytest.raises(AdapterError, match="count"):
        detection_rows_from_cdr(bytes(huge))


def test_errors_name_the_field_and_its_byte() -> None:
    raw = bytearray(Detection2DArrayEncoder("cam", "car").encode(5, [[1.0, 2.0, 3.0, 4.0]], [0.5], ["7"]))
    at = raw.rfind(b"7\x00") - 4  # detections[0].id: its length
    raw[at:at + 4] = bytes(4)
    with pytest.raises(AdapterError, match=rf"detections\[0\]\.id at byte {at} of {len(raw)}: has no terminating NUL"):
        detection_rows_from_cdr(bytes(raw))
    raw[at:at + 4] = (2).to_bytes(4, "little")
    raw[at + 4] = 0xff  # not UTF-8
    with pytest.raises(AdapterError, match=r"detections\[0\]\.id at byte \d+ of \d+: is not UTF-8"):
        detection_rows_from_cdr(bytes(raw))
