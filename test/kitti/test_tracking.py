"""stmot_ros.kitti.tracking: the tracker over a KITTI sequence, one tracker per class."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from stmot_ros.core.config import preset
from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.errors import KittiError
from stmot_ros.kitti.evaluate import evaluate_kitti_folder
from stmot_ros.kitti.results import write_kitti_results
from stmot_ros.kitti.tracking import kitti_camera, kitti_ego_poses, track_kitti_sequence

from .conftest import write_tiny_kitti


def tiny(tmp_path: Path, frames: int = 8):
    """The tiny folder with one car (bottom at row 180) and one pedestrian (bottom at row 200) in every frame."""
    root = write_tiny_kitti(tmp_path, frames=frames)
    (root / "det/pointrcnn/Car/0001.txt").write_text(
        "".join(f"{f},2,{100 + 10 * f},100,{200 + 10 * f},180,8.0\n" for f in range(frames)))
    (root / "det/pointrcnn/Pedestrian/0001.txt").write_text(
        "".join(f"{f},1,{400 + 5 * f},120,{430 + 5 * f},200,5.0\n" for f in range(frames)))
    return find_kitti_sequences(root)[0]


def test_one_tracker_per_class_zero_based_frames_unique_ids(tmp_path: Path) -> None:
    seq = tiny(tmp_path)
    t = track_kitti_sequence(seq, preset("default"), calibrate=False)
    car, ped = t.select(t.classes == "car"), t.select(t.classes == "pedestrian")
    assert car.frames.tolist() == list(range(8)) and ped.frames.tolist() == list(range(8))
    assert len(set(car.ids)) == 1 and len(set(ped.ids)) == 1 and set(car.ids) != set(ped.ids)
    np.testing.assert_allclose(car.boxes[0], [100, 100, 100, 80], atol=1e-6)
    write_kitti_results(tmp_path / "out" / "0001.txt", t)  # the writer takes them as they are


def test_calibrated_frames_apply_the_safe_distance(tmp_path: Path) -> None:
    seq = tiny(tmp_path)
    cam = kitti_camera(seq)
    assert (cam.fx, cam.cy, cam.width, cam.height, cam.mount_height, cam.pitch) == (
        721.5377, 172.854, 1242, 375, 1.65, 0.0)
    poses = kitti_ego_poses(seq)
    assert [round(p.x, 9) for p in poses] == list(range(8)) and poses[3].t == pytest.approx(0.3)
    # ground distance = fy * 1.65 / (bottom row - cy): the car 166.6 m away, the pedestrian 43.9 m
    cfg = preset("default")
    assert 721.5377 * 1.65 / (180 - 172.854) > cfg.safe_distance > 721.5377 * 1.65 / (200 - 172.854)
    t = track_kitti_sequence(seq, cfg, calibrate=True)
    assert set(t.classes.tolist()) == {"pedestrian"}


def test_errors(tmp_path: Path) -> None:
    seq = tiny(tmp_path)
    with pytest.raises(KittiError, match="class\\(es\\) van"):
        track_kitti_sequence(seq, preset("default"), classes=("car", "van"))
    bare = find_kitti_sequences(seq.root, with_detections=False)[0]
    with pytest.raises(KittiError, match="no detections"):
        track_kitti_sequence(bare, preset("default"))


def test_shared_kitti_track_then_score(kitti: Path, tmp_path: Path) -> None:
    (seq,) = find_kitti_sequences(kitti, ["0000"])
    write_kitti_results(tmp_path / "0000.txt", track_kitti_sequence(seq, preset("vehicle")))
    report = evaluate_kitti_folder(kitti, tmp_path, sequences=["0000"])
    car = report.classes["car"].combined
    # the detections alone, each its own track, give car HOTA 13.4 and AssA 4.2 on 0000 (test_evaluate.py)
    assert car["HOTA"] > 30.0 and car["AssA"] > 30.0, car
