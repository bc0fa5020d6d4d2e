"""The direct CDR encoders write exactly what rosbags' serializer writes for the adapters' messages (the oracle:
messages built by msg_adapters' builders, serialized by the library), and rclpy reads those bytes back."""
from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from msg_adapters import cdr
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.images import COMPRESSED_IMAGE, IMAGE, bgr8_image, compressed_image
from msg_adapters.typestore import typestore
from msg_adapters.vision import DETECTION_ARRAY, detection_array

STAMP = 1_420_070_400_123_456_789


@pytest.mark.parametrize("frame_id", ["camera", "c", "cam", "abcd", "abcde", "camera_optical_frame"])
@pytest.mark.parametrize("class_id", ["pedestrian", "p", "pe", "ped", "pede", "car"])
def test_detection_arrays_byte_identical(frame_id: str, class_id: str) -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(len(frame_id) * 31 + len(class_id))
    enc = cdr.Detection2DArrayEncoder(frame_id, class_id)
    for n in (0, 1, 2, 3, 7):
        boxes = rng.uniform(1, 500, (n, 4))
        scores = rng.uniform(0, 1, n)
        for ids in (None, [str(rng.integers(0, 10 ** rng.integers(1, 7))) if rng.random() > 0.3 else ""
                           for _ in range(n)]):
            want = bytes(store.serialize_cdr(detection_array(f, STAMP, frame_id, boxes, scores, ids, class_id),
                                             DETECTION_ARRAY))
            assert enc.encode(STAMP, boxes, scores, ids) == want
            fast_ids = None if ids is None else [i.encode() for i in ids]
            assert enc.encode(STAMP, boxes, scores, fast_ids, validate=False) == want


def track_array(f: RosbagsFactory, stamp_ns: int, frame_id: str, boxes: np.ndarray, scores: Any, ids: list[int],
                class_id: str, positions: list[Any]) -> Any:
    """The oracle of the node's tracks message: detection_array with ``results[0].pose.pose.position`` = (x, y, 0)
    where a world position is known."""
    msg = detection_array(f, stamp_ns, frame_id, boxes, scores, ids, class_id)
    for det, pos in zip(msg.detections, positions):
        if pos is not None:
            point = det.results[0].pose.pose.position
            point.x, point.y = float(pos[0]), float(pos[1])
    return msg


def test_track_arrays_with_world_positions_byte_identical() -> None:
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(5)
    enc = cdr.Detection2DArrayEncoder("camera", "car")
    for n in (0, 1, 4):
        boxes, scores = rng.uniform(1, 500, (n, 4)), rng.uniform(0, 1, n)
        ids = [int(i) for i in rng.integers(1, 100000, n)]
        positions = [None if rng.random() < 0.3 else rng.uniform(-50, 50, 2) for _ in range(n)]
        want = bytes(store.serialize_cdr(track_array(f, STAMP, "camera", boxes, scores, ids, "car", positions),
                                         DETECTION_ARRAY))
        assert enc.encode(STAMP, boxes, scores, ids, positions=positions) == want
    with pytest.raises(AdapterError, match="positions"):
        enc.encode(STAMP, np.ones((2, 4)), [1.0, 1.0], positions=[None])


def test_images_byte_identical() -> None:
    f, store = RosbagsFactory(), typestore()
    data = bytes(range(256)) * 5 + b"\xff\xd9"
    for frame_id in ("camera", "c", "abcdefgh"):
        for fmt in ("jpeg", "png", "rgb8; jpeg compressed bgr8"):
            want = bytes(store.serialize_cdr(compressed_image(f, STAMP, frame_id, data, fmt), COMPRESSED_IMAGE))
            parts = cdr.compressed_image_cdr(STAMP, frame_id, data, fmt)
            assert b"".join(parts) == want and parts[1] is data
            assert cdr.compressed_image_prefix(STAMP, frame_id, fmt, len(data)) + data == want
        img = np.random.default_rng(1).integers(0, 255, (3, 5, 3), dtype=np.uint8)
        want = bytes(store.serialize_cdr(bgr8_image(f, STAMP, frame_id, img), IMAGE))
        assert b"".join(bytes(p) for p in cdr.bgr8_image_cdr(STAMP, frame_id, img)) == want


def test_restamp() -> None:
    f, store = RosbagsFactory(), typestore()
    from msg_adapters.camera import CameraCalibration, camera_info
    calib = CameraCalibration.from_fov(64, 48)
    a = bytes(store.serialize_cdr(camera_info(f, 1, "camera", calib), "sensor_msgs/msg/CameraInfo"))
    b = bytes(store.serialize_cdr(camera_info(f, STAMP, "camera", calib), "sensor_msgs/msg/CameraInfo"))
    assert cdr.restamp(a, STAMP) == b
    with pytest.raises(AdapterError, match="not a little-endian CDR"):
        cdr.restamp(b"\x00\x00\x00\x00" + bytes(20), 1)


def test_rclpy_reads_the_tracks_and_the_debug_image() -> None:
    """The bytes the node publishes, deserialized by rclpy: every field the encoder sets, and only those."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Image
    from vision_msgs.msg import Detection2DArray
    boxes, scores = np.array([[10.0, 20.0, 30.0, 40.0], [1.5, 2.5, 3.5, 4.5]]), [0.5, 0.25]
    raw = cdr.Detection2DArrayEncoder("cam_front", "car").encode(STAMP, boxes, scores, [7, 123456],
                                                                  positions=[(1.5, -2.0), None])
    msg = deserialize_message(raw, Detection2DArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (*divmod(STAMP, 10**9),
                                                                                     "cam_front")
    assert [d.id for d in msg.detections] == ["7", "123456"]
    for d, (x, y, w, h), score in zip(msg.detections, boxes, scores):
        assert d.header == msg.header and len(d.results) == 1
        assert (d.bbox.center.position.x, d.bbox.center.position.y, d.bbox.size_x, d.bbox.size_y) == \
            (x + w / 2, y + h / 2, w, h) and d.bbox.center.theta == 0.0
        hyp = d.results[0]
        assert (hyp.hypothesis.class_id, hyp.hypothesis.score) == ("car", score)
        assert hyp.pose.pose.orientation.w == 1.0 and not any(hyp.pose.covariance)
    assert [(d.results[0].pose.pose.position.x, d.results[0].pose.pose.position.y, d.results[0].pose.pose.position.z)
            for d in msg.detections] == [(1.5, -2.0, 0.0), (0.0, 0.0, 0.0)]
    img = np.random.default_rng(2).integers(0, 255, (4, 6, 3), dtype=np.uint8)
    out = deserialize_message(b"".join(bytes(p) for p in cdr.bgr8_image_cdr(STAMP, "cam", img)), Image)
    assert (out.height, out.width, out.encoding, out.step, out.header.frame_id) == (4, 6, "bgr8", 18, "cam")
    assert bytes(out.data) == img.tobytes()


def test_a_class_per_detection_byte_identical() -> None:
    """Mixed classes of every length parity, so each Detection2D's padding differs from its neighbour's."""
    f, store = RosbagsFactory(), typestore()
    rng = np.random.default_rng(9)
    enc = cdr.Detection2DArrayEncoder("camera")
    names = ["car", "pedestrian", "cyclist", "p", "truck"]
    for n in (1, 2, 7):
        boxes, scores = rng.uniform(1, 500, (n, 4)), rng.uniform(0, 1, n)
        ids = [str(i) for i in rng.integers(1, 10 ** int(rng.integers(1, 6)), n)]
        classes = [names[int(k)] for k in rng.integers(0, len(names), n)]
        msg = detection_array(f, STAMP, "camera", boxes, scores, ids, "pedestrian")
        for det, cls in zip(msg.detections, classes):
            det.results[0].hypothesis.class_id = cls
        want = bytes(store.serialize_cdr(msg, DETECTION_ARRAY))
        assert enc.encode(STAMP, boxes, scores, ids, class_ids=classes) == want
    with pytest.raises(AdapterError, match="class ids"):
        enc.encode(STAMP, np.ones((2, 4)), [1.0, 1.0], class_ids=["car"])
    with pytest.raises(AdapterError, match="class_id .*NUL"):
        enc.encode(STAMP, np.ones((1, 4)), [1.0], class_ids=["c\x00r"])


def test_encoder_errors() -> None:
    enc = cdr.Detection2DArrayEncoder("camera")
    with pytest.raises(AdapterError, match="non-positive"):
        enc.encode(1, [[1, 1, 0, 1]], [1.0])
    with pytest.raises(AdapterError, match="frame_id .*NUL"):
        cdr.Detection2DArrayEncoder("cam\x00era")
    with pytest.raises(AdapterError, match="class_id .*NUL"):  # up front, before any message
        cdr.Detection2DArrayEncoder("camera", "car\x00")
    with pytest.raises(AdapterError, match="id .*NUL"):
        enc.encode(1, [[1, 1, 1, 1]], [1.0], ["7\x00"])
    with pytest.raises(AdapterError, match="empty"):
        cdr.compressed_image_prefix(1, "camera", "jpeg", 0)
