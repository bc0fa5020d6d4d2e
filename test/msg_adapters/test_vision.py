"""Detection2DArray <-> rows (rosbags flavour; the rclpy flavour is in test_rclpy_flavour.py)."""
from __future__ import annotations

import numpy as np
import pytest

from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.typestore import typestore
from msg_adapters.vision import DETECTION_ARRAY, check_rows, detection_array, detection_array_rows


def test_round_trip_and_layout() -> None:
    f = RosbagsFactory()
    boxes = np.array([[10.0, 20.0, 30.0, 40.0], [0.5, 1.5, 2.0, 3.0]])
    scores = np.array([0.9, 0.1])
    keep = boxes.copy(), scores.copy()
    msg = detection_array(f, 1_000_000_007, "camera", boxes, scores, [7, "12"], "person")
    assert np.array_equal(boxes, keep[0]) and np.array_equal(scores, keep[1])  # inputs untouched
    d = msg.detections[0]
    assert (d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.size_x, d.bbox.size_y) == (25, 40, 30, 40)
    assert d.bbox.center.theta == 0 and d.id == "7" and msg.detections[1].id == "12"
    assert (d.results[0].hypothesis.class_id, d.results[0].hypothesis.score) == ("person", 0.9)
    assert d.results[0].pose.pose.orientation.w == 1.0 and not d.results[0].pose.covariance.any()
    assert d.header.frame_id == "camera" and d.header.stamp.nanosec == 7 and d.header is not msg.header
    blob = typestore().serialize_cdr(msg, DETECTION_ARRAY)
    back = detection_array_rows(typestore().deserialize_cdr(blob, DETECTION_ARRAY))
    np.testing.assert_allclose(back.boxes, boxes)
    assert back.scores.tolist() == [0.9, 0.1] and back.ids == ("7", "12") and back.class_ids == ("person",) * 2
    assert back.stamp_ns == 1_000_000_007 and back.frame_id == "camera" and len(back) == 2


def test_untracked_and_empty() -> None:
    f = RosbagsFactory()
    msg = detection_array(f, 1, "camera", np.zeros((0, 4)), [])
    assert msg.detections == [] and len(detection_array_rows(msg)) == 0
    msg = detection_array(f, 1, "camera", [[1, 1, 1, 1]], [0.5])
    assert msg.detections[0].id == ""
    msg.detections[0].results = []
    rows = detection_array_rows(msg)
    assert np.isnan(rows.scores[0]) and rows.class_ids == ("",)


@pytest.mark.parametrize("boxes, scores, ids, message", [
    ([[1, 1, 0, 1]], [1.0], None, "row 0: box .* non-positive"),
    ([[1, 1, 1, -1]], [1.0], None, "non-positive"),
    ([[1, np.nan, 1, 1]], [1.0], None, "non-finite"),
    ([[1, 1, 1, 1]], [np.inf], None, "non-finite"),
    ([[1, 1, 1]], [1.0], None, r"shape \(N, 4\)"),
    ([[1, 1, 1, 1]], [1.0, 2.0], None, "2 values for 1 boxes"),
    ([[1, 1, 1, 1]], [1.0], ["a", "b"], "2 ids for 1 boxes"),
])
def test_bad_rows(boxes, scores, ids, message: str) -> None:
    with pytest.raises(AdapterError, match=message):
        check_rows(boxes, scores, ids)


def test_reading_bad_boxes_fails() -> None:
    f = RosbagsFactory()
    msg = detection_array(f, 1, "camera", [[1, 1, 1, 1]], [0.5])
    msg.detections[0].bbox.size_x = 0.0
    with pytest.raises(AdapterError, match=r"detections\[0\]"):
        detection_array_rows(msg)
