"""The ``vehicle`` preset on generated driving scenes stays above measured floors (offline, with calibration), and
the ``default`` preset without calibration gets the camera's motion from the images.

Ground truth is limited to the 50 m safe distance (``gt_max_distance=50``): the full tracker eliminates what lies
beyond it by design. Floors are the measured values minus 3 points (docs/synth.md, "The `vehicle` preset").
"""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.cli import main
from stmot_ros.core.config import TrackerConfig, preset
from stmot_ros.evaluation import evaluate
from stmot_ros.mot15 import MOTSequence, read_mot_file
from stmot_ros.runner import track_sequence

# measured 2026-12-17, 8 s at 640x360, seed 0: (MOTA, IDF1). Since the preset took its KITTI settings (be42c57:
# 80 m safe distance, size priors, NMS 0.6, per-class pedestrian confirmation) clean MOTA is 3.6 lower and IDF1
# 2.6 higher on the same scene than the 85.0 / 85.6 measured before.
MEASURED = {"clean": (82.1, 88.6), "default": (66.5, 77.1)}
MARGIN = 3.0


def _scores(tmp: Path, synth_preset: str, ego: bool = True, cfg: TrackerConfig | None = None,
            calibrate: bool = True) -> dict[str, float]:
    out = tmp / synth_preset
    if not out.exists():
        assert main(["synth", "-o", str(out), "--preset", synth_preset, "--duration", "8", "--size", "640x360",
                     "--set", "gt_max_distance=50", "-q"]) == 0
    seq = MOTSequence.open(tmp / f"{synth_preset}_mot")
    run = track_sequence(seq, cfg or preset("vehicle").replace(ego_motion_compensation=ego), calibrate=calibrate)
    gt = read_mot_file(seq.info.path / "gt" / "gt.txt", "gt", seq.info.length)
    return evaluate({"s": (gt, seq.info.length)}, {"s": run.rows}).sequences["s"]


@pytest.mark.parametrize("synth_preset", ["clean", "default"])
def test_vehicle_preset_floor(tmp_path_factory: pytest.TempPathFactory, synth_preset: str) -> None:
    scores = _scores(tmp_path_factory.getbasetemp() / "synth_tracking", synth_preset)
    mota, idf1 = MEASURED[synth_preset]
    assert scores["MOTA"] >= mota - MARGIN, scores
    assert scores["IDF1"] >= idf1 - MARGIN, scores


# measured 2026-12-18, the same 8 s default-noise scene without its calibration: the `default` preset with the
# camera motion from the images, (MOTA, IDF1); without it 28.6 / 48.1 (docs/synth.md, "Without odometry")
WITHOUT_ODOMETRY = (42.3, 57.9)


@pytest.mark.parametrize("compensate", [True, False])
def test_default_preset_without_odometry_follows_the_camera_from_the_images(
        tmp_path_factory: pytest.TempPathFactory, compensate: bool) -> None:
    scores = _scores(tmp_path_factory.getbasetemp() / "synth_tracking", "default", calibrate=False,
                     cfg=preset("default").replace(image_motion_compensation=compensate))
    mota, idf1 = WITHOUT_ODOMETRY
    assert (scores["MOTA"] >= mota - MARGIN and scores["IDF1"] >= idf1 - MARGIN) is compensate, scores
