"""MOT15 regression: the default (online) and near-online presets stay above measured floors.

Floors are the values measured when the presets were chosen (docs and README, "Results") minus 1.5 points, so a
change that costs accuracy fails here; raise them when the tracker gets better.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.core.config import preset
from stmot_ros.evaluation import evaluate
from stmot_ros.mot15 import MOTSequence, read_mot_file
from stmot_ros.runner import track_sequence

# measured 2026-12-18, with the camera motion from the images, the per-association and standing-camera
# report limits, the standing camera's steadier size (std_measurement_size_still) and its height line
# (`stmot track ../shared/mot15 -o r --preset P && stmot eval --gt ../shared/mot15 --results r`):
# (preset, sequence) -> MOTA, IDF1, HOTA
MEASURED = {
    ("default", "TUD-Campus"): (54.9, 66.0, 44.0),
    ("default", "TUD-Stadtmitte"): (60.9, 74.6, 46.6),
    ("default", "ADL-Rundle-6"): (43.8, 50.3, 37.0),
    ("near-online", "TUD-Campus"): (54.0, 64.9, 44.1),
    ("near-online", "TUD-Stadtmitte"): (63.8, 77.0, 49.1),
}
MARGIN = 1.5


@pytest.mark.parametrize("preset_name,name", sorted(MEASURED))
def test_preset_floor(mot15: Path, preset_name: str, name: str) -> None:
    seq = MOTSequence.open(mot15 / name)
    run = track_sequence(seq, preset(preset_name))
    gt = read_mot_file(seq.info.path / "gt" / "gt.txt", "gt", seq.info.length)
    scores = evaluate({name: (gt, seq.info.length)}, {name: run.rows}).sequences[name]
    mota, idf1, hota = MEASURED[preset_name, name]
    assert scores["MOTA"] >= mota - MARGIN, scores
    assert scores["IDF1"] >= idf1 - MARGIN, scores
    assert scores["HOTA"] >= hota - MARGIN, scores


def test_paper_preset_keeps_its_measured_figures(mot15: Path) -> None:
    """The paper's steps taken literally (docs/fidelity.md): MOTA 36.4, IDF1 42.0 on TUD-Stadtmitte (the paper
    reports MOTA 27.9 on the MOT15 test set)."""
    name = "TUD-Stadtmitte"
    seq = MOTSequence.open(mot15 / name)
    run = track_sequence(seq, preset("paper"))
    gt = read_mot_file(seq.info.path / "gt" / "gt.txt", "gt", seq.info.length)
    scores = evaluate({name: (gt, seq.info.length)}, {name: run.rows}).sequences[name]
    assert scores["MOTA"] >= 36.4 - MARGIN and scores["IDF1"] >= 42.0 - MARGIN, scores
