"""The same adapters build rclpy messages; rclpy serializes them to the bytes rosbags writes."""
from __future__ import annotations

import numpy as np
import pytest

from msg_adapters.camera import CameraCalibration, camera_info, camera_info_calibration
from msg_adapters.factory import RclpyFactory, RosbagsFactory
from msg_adapters.geometry import odometry, odometry_pose, tf_message, transform_stamped
from msg_adapters.images import bgr8_image, compressed_image, compressed_image_bytes, image_to_bgr
from msg_adapters.typestore import typestore

serialization = pytest.importorskip("rclpy.serialization")
pytest.importorskip("sensor_msgs.msg")
pytest.importorskip("nav_msgs.msg")

STAMP = 1_420_070_400_040_000_000


def same_bytes(rclpy_msg: object, rosbags_msg: object, msgtype: str) -> None:
    """Both flavours describe the same message: rclpy reads rosbags' bytes back as the rclpy message, and
    rosbags reads rclpy's bytes back to the same bytes. (The raw bytes may differ in alignment padding,
    which Fast-CDR does not zero.)"""
    ours = bytes(typestore().serialize_cdr(rosbags_msg, msgtype))
    theirs = serialization.serialize_message(rclpy_msg)
    assert serialization.deserialize_message(ours, type(rclpy_msg)) == rclpy_msg
    assert len(theirs) == len(ours)
    again = typestore().serialize_cdr(typestore().deserialize_cdr(theirs, msgtype), msgtype)
    assert bytes(again) == ours


def test_sensor_msgs_and_odometry() -> None:
    rc, rb = RclpyFactory(), RosbagsFactory()
    calib = CameraCalibration.from_fov(640, 480)
    a, b = camera_info(rc, STAMP, "camera", calib), camera_info(rb, STAMP, "camera", calib)
    same_bytes(a, b, "sensor_msgs/msg/CameraInfo")
    assert camera_info_calibration(a) == camera_info_calibration(b)
    data = bytes(range(200))
    a, b = compressed_image(rc, STAMP, "camera", data), compressed_image(rb, STAMP, "camera", data)
    same_bytes(a, b, "sensor_msgs/msg/CompressedImage")
    assert compressed_image_bytes(a) == data
    img = np.random.default_rng(0).integers(0, 255, (6, 4, 3), dtype=np.uint8)
    a, b = bgr8_image(rc, STAMP, "camera", img), bgr8_image(rb, STAMP, "camera", img)
    same_bytes(a, b, "sensor_msgs/msg/Image")
    assert np.array_equal(image_to_bgr(a), img)
    a = odometry(rc, STAMP, "odom", "base_link", 1.0, 2.0, 0.3, 0.5, 0.0, 0.1)
    b = odometry(rb, STAMP, "odom", "base_link", 1.0, 2.0, 0.3, 0.5, 0.0, 0.1)
    same_bytes(a, b, "nav_msgs/msg/Odometry")
    assert odometry_pose(a) == pytest.approx((1.0, 2.0, 0.3))


def test_tf() -> None:
    pytest.importorskip("tf2_msgs.msg")
    rc, rb = RclpyFactory(), RosbagsFactory()
    msgs = [tf_message(f, [transform_stamped(f, STAMP, "base_link", "camera", (0, 0, 1.5), (-0.5, 0.5, -0.5, 0.5))])
            for f in (rc, rb)]
    same_bytes(*msgs, "tf2_msgs/msg/TFMessage")


def test_vision_msgs() -> None:
    pytest.importorskip("vision_msgs.msg")
    from msg_adapters.cdr import Detection2DArrayEncoder
    from msg_adapters.vision import detection_array, detection_array_rows
    rc, rb = RclpyFactory(), RosbagsFactory()
    boxes, scores, ids = np.array([[1.0, 2.0, 3.0, 4.0], [5, 6, 7, 8]]), np.array([0.5, 0.25]), ["3", ""]
    a = detection_array(rc, STAMP, "camera", boxes, scores, ids)
    same_bytes(a, detection_array(rb, STAMP, "camera", boxes, scores, ids), "vision_msgs/msg/Detection2DArray")
    fast = Detection2DArrayEncoder("camera").encode(STAMP, boxes, scores, ids)
    assert serialization.deserialize_message(fast, type(a)) == a
    rows = detection_array_rows(a)
    np.testing.assert_allclose(rows.boxes, boxes)
    assert rows.ids == ("3", "")
