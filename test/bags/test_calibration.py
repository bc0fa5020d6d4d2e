"""Camera model of a bag: camera_calibration YAML or the documented default."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from stmot_ros.bags import BagError
from stmot_ros.bags.calibration import camera_for, load_camera_yaml


def test_default_is_an_ideal_60_degree_camera() -> None:
    c = camera_for(640, 480)
    f = 320 / math.tan(math.radians(30))
    assert c.k == pytest.approx((f, 0, 320, 0, f, 240, 0, 0, 1)) and c.d == (0.0,) * 5
    assert c.distortion_model == "plumb_bob" and c.p == pytest.approx((f, 0, 320, 0, 0, f, 240, 0, 0, 0, 1, 0))
    assert camera_for(640, 480, hfov_deg=90).k[0] == pytest.approx(320)


def test_yaml_errors_name_file_and_field(tmp_path: Path) -> None:
    f = tmp_path / "cam.yaml"
    for text, message in (("image_width: [\n", "not valid YAML"),
                          ("- 1\n", "expected a YAML mapping"),
                          ("image_width: 64\nimage_height: 48\n", "missing field camera_matrix"),
                          ("image_width: 0\nimage_height: 48\ncamera_matrix: {data: []}\n", "image_width: 0"),
                          ("image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 3, cols: 3, data: "
                           "[0, 0, 1, 0, 1, 1, 0, 0, 1]}\n", "fx=0.0 and fy=1.0 must be > 0"),
                          ("image_width: 64\nimage_height: 48\ncamera_matrix: {rows: 3, cols: 3, data: "
                           "[1, 0, 1, 0, 1, 1, 0, 0, 1]}\nprojection_matrix: {rows: 3, cols: 4, data: [1]}\n",
                           "projection_matrix.data: 1 values, expected 12")):
        f.write_text(text)
        with pytest.raises(BagError, match=rf"cam\.yaml: .*{message.replace('[', '.').replace(']', '.')}"):
            load_camera_yaml(f)
    with pytest.raises(BagError, match="--hfov"):
        camera_for(64, 48, hfov_deg=0)
