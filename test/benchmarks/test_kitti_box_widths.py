"""benchmarks/kitti_box_widths.py on a tiny KITTI folder written by hand: which pairs are matched, and the ratio."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks import kitti_box_widths
from stmot_ros.kitti.dataset import find_kitti_sequences
from test.kitti.conftest import label_line, write_tiny_kitti


def test_a_pedestrian_detected_half_again_as_wide_gives_a_width_ratio_of_1_5(tmp_path: Path) -> None:
    root = write_tiny_kitti(tmp_path)
    labels = root / "label_02" / "0001.txt"  # a pedestrian labelled 20 px wide under the 30 px detection (IoU 2/3)
    labels.write_text(labels.read_text() + label_line(0, 8, "Pedestrian", (405, 120, 425, 200)) + "\n")
    seq, = find_kitti_sequences(root)
    (det, lab, _), = kitti_box_widths.matched_pairs(seq, "pedestrian", 1.0)
    assert det.tolist() == [400.0, 120.0, 30.0, 80.0] and lab.tolist() == [405.0, 120.0, 20.0, 80.0]
    assert kitti_box_widths.ratio([det[2] / lab[2]]) == pytest.approx(1.5)
    assert kitti_box_widths.matched_pairs(seq, "pedestrian", 4.0) == []  # the detection scores 3.25
    # the car detection of frame 0 matches the Car label exactly; the low-scoring one matches nothing
    (det, lab, _), = kitti_box_widths.matched_pairs(seq, "car", -1.0)
    np.testing.assert_allclose(det, lab)
