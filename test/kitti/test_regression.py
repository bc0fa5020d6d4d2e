"""KITTI regression: the ``vehicle`` preset with the PointRCNN settings stays above measured floors.

The floors are the combined Kitti2DBox HOTA, MOTA and IDF1 of car and pedestrian over the ten shared sequences
(docs/kitti.md, "Tracking results") minus 1 point, so a change that costs accuracy on real driving fails here
(losing the cross-class suppression does: pedestrian HOTA 52.8 without it, 55.3 with it; so does losing the
pedestrian box-width correction: 42.9; the low-score extension is worth 0.2 car and 0.3 pedestrian HOTA, inside
the margin, and is shown by test/core/test_tracker.py); raise them when the tracker gets better.
"""
from __future__ import annotations

from pathlib import Path

from stmot_ros.core.config import load_config
from stmot_ros.kitti.dataset import find_kitti_sequences
from stmot_ros.kitti.evaluate import evaluate_kitti_folder
from stmot_ros.kitti.results import write_kitti_results
from stmot_ros.kitti.tracking import track_kitti_sequence

REPO = Path(__file__).resolve().parents[2]
# measured 2026-12-18 (`stmot track ../shared/kitti -o r --preset vehicle --config config/kitti_pointrcnn.yaml &&
# stmot eval --gt ../shared/kitti --results r`): class -> HOTA, MOTA, IDF1
MEASURED = {"car": (73.1, 78.2, 87.0), "pedestrian": (55.3, 60.2, 75.9)}
MARGIN = 1.0


def test_vehicle_preset_floor_on_the_shared_kitti_sequences(kitti: Path, tmp_path: Path) -> None:
    cfg = load_config(REPO / "config" / "kitti_pointrcnn.yaml", base="vehicle")
    seqs = find_kitti_sequences(kitti)
    for seq in seqs:
        write_kitti_results(tmp_path / f"{seq.name}.txt", track_kitti_sequence(seq, cfg))
    report = evaluate_kitti_folder(kitti, tmp_path, sequences=[s.name for s in seqs])
    for cls, floors in MEASURED.items():
        scores = report.classes[cls].combined
        for metric, floor in zip(("HOTA", "MOTA", "IDF1"), floors):
            assert scores[metric] >= floor - MARGIN, (cls, metric, scores)
