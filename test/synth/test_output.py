"""Writing a run: the per-frame messages, the MOTChallenge folder (written aside, then moved into place)."""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from msg_adapters.camera import CameraCalibration
from msg_adapters.cdr import Detection2DArrayEncoder
from msg_adapters.factory import RosbagsFactory
from msg_adapters.geometry import odometry_pose
from msg_adapters.vision import detection_array_rows
from stmot_ros.mot15 import read_mot_file
from stmot_ros.synth.errors import SynthError
from stmot_ros.synth.output import MotFolder, check_targets, encode_detections, encode_odometry, frame_json


def test_detections_carry_classes_ids_and_world_positions() -> None:
    f = RosbagsFactory()
    raw = encode_detections(Detection2DArrayEncoder("camera"), 5_000, np.array([[10.0, 20.0, 4.0, 8.0], [0.0, 0.0, 2.0, 2.0]]), np.array([0.9, 1.0]),
                            ("car", "pedestrian"), ["7", "8"], np.array([[12.5, -3.0], [1.0, 2.0]]))
    msg = f.store.deserialize_cdr(raw, "vision_msgs/msg/Detection2DArray")
    rows = detection_array_rows(msg)
    assert rows.stamp_ns == 5_000 and rows.frame_id == "camera"
    np.testing.assert_allclose(rows.boxes, [[10.0, 20.0, 4.0, 8.0], [0.0, 0.0, 2.0, 2.0]])
    assert rows.class_ids == ("car", "pedestrian") and rows.ids == ("7", "8")
    p = msg.detections[0].results[0].pose.pose.position
    assert (p.x, p.y, p.z) == (12.5, -3.0, 0.0)


def test_odometry_pose_round_trips() -> None:
    f = RosbagsFactory()
    raw = encode_odometry(f, 1, np.array([1.0, -2.0, 0.5]), np.array([3.0, 0.0, 0.1]))
    msg = f.store.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
    assert odometry_pose(msg) == pytest.approx((1.0, -2.0, 0.5))
    assert (msg.twist.twist.linear.x, msg.twist.twist.angular.z) == (3.0, 0.1)


def _folder(tmp_path: Path) -> MotFolder:
    return MotFolder(tmp_path / "run_mot", images=False, scene_header={"format": "test"})


def test_mot_folder_appears_only_when_published_and_reads_back(tmp_path: Path) -> None:
    mot = _folder(tmp_path)
    assert not mot.target.exists()
    mot.add_frame(1, np.array([[1.0, 2.0, 3.0, 4.0]]), np.array([0.75]), np.array([9]), np.array([[5.0, 6.0, 7.0, 8.0]]),
                  np.array([[1.5, -2.5]]), {"frame": 1}, ("car",))
    mot.add_frame(2, np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros((0, 2)),
                  {"frame": 2}, ())
    mot.finish("run", 10.0, 2, 64, 48, np.array([[0.0, 1.0, 2.0, 0.5]]), CameraCalibration.from_fov(64, 48, 60.0))
    mot.publish(overwrite=False)
    target = tmp_path / "run_mot"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run_mot"]       # nothing temporary left
    assert (target / "det" / "det.txt").read_text() == "1,-1,1.00,2.00,3.00,4.00,0.7500,-1,-1,-1\n"
    assert (target / "det" / "classes.txt").read_text() == "car\n"  # the class of each det.txt row
    assert (target / "gt" / "gt.txt").read_text() == "1,9,5.00,6.00,7.00,8.00,1,1.500,-2.500,0\n"
    assert (target / "odom.csv").read_text() == "t,x,y,yaw\n0.000000000,1.000000,2.000000,0.500000000\n"
    assert (target / "scene.json").read_text() == '{"format":"test","frames":[{"frame":1},{"frame":2}]}\n'
    assert not (target / "img1").exists()   # images=False
    assert "frameRate=10\nseqLength=2\nimWidth=64\nimHeight=48" in (target / "seqinfo.ini").read_text()
    assert len(read_mot_file(target / "gt" / "gt.txt", "gt", 2)) == 1


def test_abort_leaves_nothing_and_targets_are_checked(tmp_path: Path) -> None:
    mot = _folder(tmp_path)
    mot.abort()
    assert list(tmp_path.iterdir()) == []
    other = tmp_path / "run_mot"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(SynthError, match="exists"):
        check_targets(tmp_path / "run", other, overwrite=False)
    with pytest.raises(SynthError, match="not a synth output"):
        check_targets(tmp_path / "run", other, overwrite=True)
    check_targets(tmp_path / "run", tmp_path / "empty_mot", overwrite=False)   # absent: fine


def test_frame_json_rounds_and_marks_boxes_outside_the_image() -> None:
    truth = SimpleNamespace(frame=3, stamp_ns=7, t=0.123456789012, ego=(1.0, 2.0, 0.1234567891234), speed=9.87654321,
                            yaw_rate=0.0, ids=np.array([4]), kinds=("car",), world=np.array([[1.23456789, 2.0]]),
                            near=np.array([[1.0, 2.0]]), distance=np.array([12.345678]),
                            boxes=np.array([[np.nan] * 4]), boxes_full=np.array([[1.23456, 2.0, 3.0, 4.0]]),
                            visibility=np.array([0.0]))
    js = frame_json(truth, np.array([4, -1]))
    assert (js["t"], js["ego"][2], js["speed"]) == (0.123456789, 0.123456789, 9.876543)
    assert js["world"] == [[1.234568, 2.0]] and js["distance"] == [12.3457]
    assert js["box"] == [None] and js["box_full"] == [[1.235, 2.0, 3.0, 4.0]] and js["det_sources"] == [4, -1]
