"""CameraCalibration, CameraInfo and the camera_calibration YAML layout."""
from __future__ import annotations

import math

import pytest
import yaml

from msg_adapters.camera import (
    CAMERA_INFO,
    CameraCalibration,
    calibration_from_yaml,
    calibration_to_yaml,
    camera_info,
    camera_info_calibration,
)
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RosbagsFactory
from msg_adapters.typestore import typestore

# as camera_calibration's cameracalibrator writes it
OST = """
image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [430.2, 0, 306.6, 0, 430.9, 227.2, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.337, 0.117, 0.0007, -0.0002, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [356.2, 0, 303.3, 0, 0, 387.6, 226.8, 0, 0, 0, 1, 0]
"""


def test_yaml_round_trip_and_camera_info() -> None:
    calib = calibration_from_yaml(yaml.safe_load(OST))
    assert calib.camera_name == "narrow_stereo" and calib.k[0] == 430.2 and calib.p[0] == 356.2
    assert calibration_from_yaml(calibration_to_yaml(calib)) == calib
    f = RosbagsFactory()
    msg = camera_info(f, 9, "camera", calib)
    back = typestore().deserialize_cdr(typestore().serialize_cdr(msg, CAMERA_INFO), CAMERA_INFO)
    got = camera_info_calibration(back)
    assert (got.width, got.height, got.k, got.d, got.r, got.p, got.distortion_model) == \
        (calib.width, calib.height, calib.k, calib.d, calib.r, calib.p, calib.distortion_model)
    assert back.header.frame_id == "camera" and back.binning_x == 0 and back.roi.width == 0


def test_from_fov_and_defaults() -> None:
    c = CameraCalibration.from_fov(1920, 1080, 90.0)
    assert c.k == pytest.approx((960, 0, 960, 0, 960, 540, 0, 0, 1))
    assert c.p == pytest.approx((960, 0, 960, 0, 0, 960, 540, 0, 0, 0, 1, 0))
    assert c.d == (0,) * 5 and c.r == (1, 0, 0, 0, 1, 0, 0, 0, 1)
    minimal = calibration_from_yaml({"image_width": 4, "image_height": 2, "camera_matrix":
                                     {"data": [2, 0, 2, 0, 2, 1, 0, 0, 1]}, "distortion_model": "rational_polynomial"})
    assert minimal.d == (0,) * 8 and minimal.r == (1, 0, 0, 0, 1, 0, 0, 0, 1)
    assert CameraCalibration.from_fov(640, 480).k[0] == pytest.approx(320 / math.tan(math.radians(30)))
    with pytest.raises(AdapterError, match="hfov"):
        CameraCalibration.from_fov(640, 480, 180)


@pytest.mark.parametrize("change, message", [
    ({"image_width": "640"}, "image_width: '640'"),
    ({"camera_matrix": [1, 2]}, "camera_matrix: expected a mapping"),
    ({"camera_matrix": {"rows": 2, "cols": 3, "data": [1] * 6}}, "camera_matrix.rows: 2"),
    ({"distortion_coefficients": {"rows": 1, "data": ["a"]}}, "distortion_coefficients.data: expected numbers"),
    ({"rectification_matrix": {"data": [1, 0, 0]}}, "rectification_matrix.data: 3 values, expected 9"),
    ({"distortion_model": ""}, "distortion_model"),
])
def test_bad_yaml(change: dict, message: str) -> None:
    doc = yaml.safe_load(OST)
    doc.update(change)
    with pytest.raises(AdapterError, match=message.replace("[", r"\[").replace(".", r"\.")):
        calibration_from_yaml(doc)
