"""stmot_ros.kitti.dataset: finding and reading KITTI tracking sequences."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from stmot_ros.errors import StmotError
from stmot_ros.kitti.dataset import (FALLBACK_IMAGE_SIZE, IMAGE_SIZES, KittiSequence, choose_detector,
                                     find_kitti_sequences, is_kitti_root, read_detection_file, read_labels,
                                     resolve_image_size)
from stmot_ros.kitti.errors import KittiError

from .conftest import label_line, write_tiny_kitti

# README of the shared data: frames and image size per sequence
README = {"0000": (154, 1242, 375), "0002": (233, 1242, 375), "0003": (144, 1242, 375), "0004": (314, 1242, 375),
          "0005": (297, 1242, 375), "0007": (800, 1242, 375), "0009": (803, 1242, 375), "0011": (373, 1242, 375),
          "0017": (145, 1224, 370), "0020": (837, 1241, 376)}


def test_kitti_error_is_a_stmot_error() -> None:
    assert issubclass(KittiError, StmotError)


def test_tiny_folder_is_read(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    assert is_kitti_root(root)
    (seq,) = find_kitti_sequences(root)
    assert isinstance(seq, KittiSequence)
    assert (seq.name, seq.num_frames, seq.detector) == ("0001", 4, "pointrcnn")
    assert (seq.fx, seq.fy, seq.cx, seq.cy) == (721.5377, 721.5377, 609.5593, 172.854)
    assert seq.p2.shape == (3, 4) and seq.p2[0, 3] == pytest.approx(44.85728)
    np.testing.assert_allclose(seq.intrinsics, [[721.5377, 0, 609.5593], [0, 721.5377, 172.854], [0, 0, 1]])
    assert seq.calibration["R_rect"].shape == (3, 3)  # keys without a colon are read too
    assert seq.poses.shape == (4, 3, 4) and seq.poses[3, 2, 3] == 3.0
    # detections: tlwh, raw logit scores, lowercase classes, the zero-width box dropped and counted
    d0 = seq.detections[0]
    assert len(seq.detections) == 4 and len(d0) == 3 and len(seq.detections[2]) == 0
    assert seq.dropped_detections == 1
    order = np.argsort(d0.scores)
    np.testing.assert_array_equal(d0.scores[order], [-0.5, 3.25, 8.5])
    np.testing.assert_array_equal(d0.classes[order], ["car", "pedestrian", "car"])
    np.testing.assert_array_equal(d0.boxes[order], [[300, 50, 10, 40], [400, 120, 30, 80], [100, 100, 100, 80]])
    cars = d0.of_class("car")
    assert len(cars) == 2 and sorted(cars.scores) == [-0.5, 8.5]
    assert seq.detection_counts() == {"car": 2, "pedestrian": 1, "cyclist": 0}
    # ground truth rows
    lab = seq.labels
    assert len(lab) == 8 and lab.num_tracks("car") == 1 and lab.num_tracks("Pedestrian") == 0
    np.testing.assert_array_equal(lab.boxes[lab.frames == 2][0], [120, 100, 100, 80])
    assert set(lab.track_ids[lab.types == "DontCare"]) == {-1}
    assert lab.lines[0] == 1 and lab.dimensions[0].tolist() == [1.5, 1.6, 3.9]
    assert lab.locations[0].tolist() == [1.0, 1.6, 20.0] and lab.rotation_y[0] == -1.57
    assert seq.label_file == root / "label_02" / "0001.txt"


def test_frame_mapping_is_one_based_for_the_tracker() -> None:
    assert KittiSequence.tracker_frame(0) == 1 and KittiSequence.kitti_frame(1) == 0


def test_frames_from_labels_without_poses(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path, frames=3)
    shutil.rmtree(root / "poses")
    (seq,) = find_kitti_sequences(root)
    assert seq.num_frames == 3 and seq.poses is None


@pytest.mark.parametrize("remove, needle", [
    ("calib", "calib: calibration folder not found"),
    ("label_02/0001.txt", "label_02/0001.txt: file not found"),
    ("poses/0001.txt", "poses/0001.txt: file not found"),
    ("det/pointrcnn/Car/0001.txt", "Car/0001.txt: detection file of sequence 0001 not found"),
])
def test_missing_files_are_named(tmp_path: Path, remove: str, needle: str) -> None:
    root = write_tiny_kitti(tmp_path)
    p = root / remove
    shutil.rmtree(p) if p.is_dir() else p.unlink()
    with pytest.raises(KittiError, match=needle):
        find_kitti_sequences(root)


def test_missing_root_and_sequence_are_named(tmp_path: Path) -> None:
    with pytest.raises(KittiError, match="nowhere: KITTI tracking folder not found"):
        find_kitti_sequences(tmp_path / "nowhere")
    root = write_tiny_kitti(tmp_path)
    with pytest.raises(KittiError, match=r"no sequence 0042 \(there: 0001\)"):
        find_kitti_sequences(root, ["0001", "0042"])


def test_detector_choice(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    assert choose_detector(root) == "pointrcnn"
    shutil.copytree(root / "det/pointrcnn", root / "det/other")
    with pytest.raises(KittiError, match=r"several detector folders \(other, pointrcnn\); choose one"):
        find_kitti_sequences(root)
    assert find_kitti_sequences(root, detector="other")[0].detector == "other"
    with pytest.raises(KittiError, match="det/nope: detector folder not found"):
        find_kitti_sequences(root, detector="nope")
    assert find_kitti_sequences(root, with_detections=False)[0].detections is None


@pytest.mark.parametrize("line, needle", [
    ("0 1 Car 0 0 -1.5 1 2 3 4", "0001.txt:2: label row has 10 columns"),
    (label_line(0, 3, "Bus", (1, 2, 3, 4)), "0001.txt:2: unknown type 'Bus'"),
    (label_line(9, 3, "Car", (1, 2, 3, 4)), r"0001.txt:2: frame 9 outside the sequence's frames 0..3"),
    (label_line(0, 7, "Car", (1, 2, 3, 4)), "0001.txt:2: track id 7 appears twice in frame 0 \\(also line 1\\)"),
    (label_line(0, 3, "Car", (5, 2, 3, 4)), "0001.txt:2: box .* has x2 < x1"),
    (label_line(0, 3, "Car", (1, 2, 3, 4)).replace("1.6 20.0", "nan 20.0"), "0001.txt:2: label value 'nan'"),
])
def test_bad_label_lines_are_named(tmp_path: Path, line: str, needle: str) -> None:
    f = tmp_path / "0001.txt"
    f.write_text(label_line(0, 7, "Car", (1, 2, 3, 4)) + "\n" + line + "\n")
    with pytest.raises(KittiError, match=needle):
        read_labels(f, num_frames=4)


@pytest.mark.parametrize("line, needle", [
    ("0,2,1,2,3", "0001.txt:2: detection row has 5 columns"),
    ("0,2,1,2,3,x,1", "0001.txt:2: detection value 'x' is not a number"),
    ("0,1,1,2,3,4,1", r"0001.txt:2: type is not that of the class folder \(car\)"),
    ("0,5,1,2,3,4,1", "0001.txt:2: type is not 1"),
    ("-1,2,1,2,3,4,1", "0001.txt:2: frame is < 0"),
    ("4,2,1,2,3,4,1", "0001.txt:2: frame is >= the sequence's 4 frames"),
    ("0,2,5,2,3,4,1", "0001.txt:2: box has x2 < x1"),
])
def test_bad_detection_lines_are_named(tmp_path: Path, line: str, needle: str) -> None:
    f = tmp_path / "0001.txt"
    f.write_text("0,2,1,2,3,4,1\n" + line + "\n")
    with pytest.raises(KittiError, match=needle):
        read_detection_file(f, "car", num_frames=4)


def test_bad_pose_and_calib_are_named(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    (root / "poses/0001.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n2 0 0 0 0 1 0 0 0 0 1 0\n")
    with pytest.raises(KittiError, match="poses/0001.txt:2: pose rotation is not a rotation matrix"):
        find_kitti_sequences(root)
    (root / "poses/0001.txt").write_text("1 0 0 0 0 1 0 0 0 0 1\n")
    with pytest.raises(KittiError, match="poses/0001.txt:1: pose has 11 numbers"):
        find_kitti_sequences(root)
    (root / "calib/0001.txt").write_text("P0: 1 0 0 0 0 1 0 0 0 0 1 0\n")
    with pytest.raises(KittiError, match="calib/0001.txt: no P2"):
        find_kitti_sequences(root)


def test_image_size_order_of_sources() -> None:
    p2 = np.zeros((3, 4))
    p2[0, 0] = 707.0493
    assert resolve_image_size("0017", p2) == (1224, 370, "table")
    assert resolve_image_size("0017", p2, (640, 480)) == (640, 480, "given")
    assert resolve_image_size("0099", p2) == (1224, 370, "calib")  # the 2011_09_28 recording day
    p2[0, 0] = 700.0
    assert resolve_image_size("0099", p2) == (*FALLBACK_IMAGE_SIZE, "fallback")
    with pytest.raises(KittiError, match="must be two positive integers"):
        resolve_image_size("0099", p2, (0, 480))


def test_image_size_can_be_passed_per_sequence(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    seq = find_kitti_sequences(root, image_size={"0001": (800, 600)})[0]
    assert (seq.width, seq.height, seq.image_size_source) == (800, 600, "given")
    seq = find_kitti_sequences(root, image_size=(320, 240))[0]
    assert (seq.width, seq.height) == (320, 240)
    seq = find_kitti_sequences(root)[0]  # 0001 is not in the table; its P2 is that of 2011_09_26
    assert (seq.width, seq.height, seq.image_size_source) == (1242, 375, "calib")


def test_shared_kitti(kitti: Path) -> None:
    seqs = find_kitti_sequences(kitti)
    assert [s.name for s in seqs] == sorted(README)
    for s in seqs:
        frames, w, h = README[s.name]
        assert (s.num_frames, s.width, s.height, s.image_size_source) == (frames, w, h, "table"), s.name
        # the P2 lookup agrees with the table wherever both know the size
        assert resolve_image_size("none", s.p2)[:2] == (w, h), s.name
        assert IMAGE_SIZES[s.name] == (w, h)
        assert s.poses.shape == (frames, 3, 4) and np.allclose(s.poses[0], np.eye(4)[:3])
        assert len(s.detections) == frames and s.labels.frames.max() == frames - 1
        # labelled objects stay inside the image (KITTI clips them to [0, w-1] x [0, h-1]; DontCare may not)
        objects = s.labels.boxes[s.labels.types != "DontCare"]
        assert (objects[:, 0] + objects[:, 2]).max() <= w - 1 and (objects[:, 1] + objects[:, 3]).max() <= h - 1
    counts = {c: sum(s.detection_counts()[c] for s in seqs) for c in ("car", "pedestrian", "cyclist")}
    # wc -l det/pointrcnn/<Class>/*.txt: 28022 cars, one of them of zero width; 6648 pedestrians, 2467 cyclists
    assert counts == {"car": 28021, "pedestrian": 6648, "cyclist": 2467}
    assert sum(s.dropped_detections for s in seqs) == 1
    assert sum(len(s.labels) for s in seqs) == 31985
    scores = np.concatenate([d.scores for s in seqs for d in s.detections])
    assert scores.min() < 0 < 10 < scores.max()  # logits kept raw, not probabilities
    s17 = seqs[[s.name for s in seqs].index("0017")]
    assert s17.labels.num_tracks("car") == 0 and s17.labels.num_tracks("pedestrian") == 9


def test_shared_kitti_selected_sequences(kitti: Path) -> None:
    seqs = find_kitti_sequences(kitti, ["0017", "0003"], with_detections=False)
    assert [s.name for s in seqs] == ["0017", "0003"] and seqs[0].detections is None
