"""The run's clock and camera, and what a finished run reports (the bag itself: test_bag.py)."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from stmot_ros.bags.conversion import frame_stamp_ns
from stmot_ros.synth import SynthResult, camera_model, frame_stamps, generate, preset


def test_frames_are_stamped_on_the_convert_clock() -> None:
    o = preset("default", duration=0.3, fps=10.0, start_ns=1_000)
    assert frame_stamps(o) == [1_000, 100_001_000, 200_001_000]
    assert frame_stamps(o) == [frame_stamp_ns(1_000, k, 10.0) for k in (1, 2, 3)]


def test_the_camera_is_the_ideal_pinhole_of_the_options() -> None:
    cam = camera_model(preset("default", width=640, height=360, hfov_deg=90.0, pitch_deg=3.0))
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == pytest.approx((320.0, 320.0, 320.0, 180.0))
    assert (cam.width, cam.height, cam.mount_height) == (640, 360, 1.5)
    assert cam.pitch == pytest.approx(math.radians(3.0))


def test_result_fps_is_frames_per_second_of_wall_time() -> None:
    res = SynthResult("s", Path("b"), Path("m"), 40, {}, 0, 0, 2.0)
    assert res.fps == 20.0
    assert SynthResult("s", Path("b"), Path("m"), 40, {}, 0, 0, 0.0).fps == math.inf


def test_a_short_run_without_images_counts_its_rows(tmp_path: Path) -> None:
    res = generate(preset("clean", duration=0.5, images=False), tmp_path / "r")
    assert (res.bag, res.mot_dir, res.frames) == (tmp_path / "r", tmp_path / "r_mot", 10)
    gt = (res.mot_dir / "gt" / "gt.txt").read_text().splitlines()
    det = (res.mot_dir / "det" / "det.txt").read_text().splitlines()
    assert (res.gt_rows, res.det_rows) == (len(gt), len(det)) and res.gt_rows > 0
    assert res.topics["/camera/camera_info"] == 10 and "/camera/image_raw/compressed" not in res.topics
    assert any("no images" in note for note in res.notes)
