"""MOT15 regression: the default preset on TUD-Campus and TUD-Stadtmitte stays above measured floors.

Floors are the values measured when the defaults were chosen (README, "Results") minus 1.5 points, so a
change that costs accuracy fails here; raise them when the tracker gets better.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from stmot_ros.core.config import preset
from stmot_ros.evaluation import evaluate
from stmot_ros.mot15 import MOTSequence, read_mot_file
from stmot_ros.runner import track_sequence

# measured 2026-12-13 with the default preset: MOTA, IDF1, HOTA
MEASURED = {
    "TUD-Campus": (52.9, 64.0, 43.1),
    "TUD-Stadtmitte": (60.6, 74.4, 46.3),
}
MARGIN = 1.5


@pytest.mark.parametrize("name", sorted(MEASURED))
def test_default_preset_floor(mot15: Path, name: str) -> None:
    seq = MOTSequence.open(mot15 / name)
    run = track_sequence(seq, preset("default"))
    gt = read_mot_file(seq.info.path / "gt" / "gt.txt", "gt", seq.info.length)
    scores = evaluate({name: (gt, seq.info.length)}, {name: run.rows}).sequences[name]
    mota, idf1, hota = MEASURED[name]
    assert scores["MOTA"] >= mota - MARGIN, scores
    assert scores["IDF1"] >= idf1 - MARGIN, scores
    assert scores["HOTA"] >= hota - MARGIN, scores


def test_paper_preset_runs_and_beats_the_papers_mota(mot15: Path) -> None:
    """The paper reports MOTA 27.9 (MOT15 test set); its preset here must at least track sensibly."""
    name = "TUD-Stadtmitte"
    seq = MOTSequence.open(mot15 / name)
    run = track_sequence(seq, preset("paper"))
    gt = read_mot_file(seq.info.path / "gt" / "gt.txt", "gt", seq.info.length)
    scores = evaluate({name: (gt, seq.info.length)}, {name: run.rows}).sequences[name]
    assert scores["MOTA"] >= 45.0, scores
