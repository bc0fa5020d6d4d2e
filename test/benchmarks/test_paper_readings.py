"""benchmarks/paper_readings.py: each swapped reading does what its row says, and is undone after its run."""
from __future__ import annotations

import math
from unittest import mock

import numpy as np

from benchmarks import paper_readings as pr
from stmot_ros.core import multiclass, similarity, tracker as tracker_module
from stmot_ros.core.config import preset
from stmot_ros.core.detection import Detections
from stmot_ros.core.tracker import FrameInput
from test.core.test_tracker import _scene


def test_the_first_row_is_the_preset_and_each_other_changes_one_reading() -> None:
    paper = preset("paper")
    rows = pr.rows(paper)
    assert rows[0] == ("paper preset as shipped", paper, {})
    assert len({name for name, _, _ in rows}) == len(rows)
    assert all(cfg != paper or swaps for _, cfg, swaps in rows[1:])


def test_eq6_alternatives_on_identical_and_disjoint_histograms() -> None:
    same, other = np.array([[0.5, 0.5, 0.0]]), np.array([[0.0, 0.0, 1.0]])
    assert pr._log_bhattacharyya(same, same, 0.5)[0, 0] == 1.0
    assert pr._log_bhattacharyya(same, other, 0.5)[0, 0] < 1e-100  # -ln 0: infinitely far
    assert pr._with_prefactor(same, same, 0.5)[0, 0] == 1.0 / (math.sqrt(2 * math.pi) * 0.5)


def test_swaps_apply_inside_the_run_only() -> None:
    with pr.swapped(tracker_class=pr.ZeroStartFlow, bhattacharyya=pr._log_bhattacharyya):
        assert multiclass.Tracker is pr.ZeroStartFlow
        assert similarity.bhattacharyya_similarity is pr._log_bhattacharyya
    assert multiclass.Tracker is tracker_module.Tracker
    assert similarity.bhattacharyya_similarity is pr.PLAIN_BHATTACHARYYA


def test_the_swapped_trackers_track_and_compare_in_their_own_way() -> None:
    """Two crossing objects: both trackers keep two tracks; ILDA has a projection for the projected tracker to
    compare in; the zero-start tracker runs Horn-Schunck from zero where the others start from the last flow."""
    cfg = preset("paper").replace(min_confidence=0.0, min_hits=1, association_rule="gate", match_threshold=0.3)
    projected, zero = pr.ProjectedLDA(cfg), pr.ZeroStartFlow(cfg)
    for img, boxes in _scene(8):
        dets = Detections(boxes, np.full(len(boxes), 50.0))
        for tracker in (projected, zero):
            tracker.step(FrameInput(dets, img))
    assert len(projected.tracks) == 2 and len(zero.tracks) == 2
    assert projected._ilda.projection is not None
    img, boxes = _scene(9)[8]
    with mock.patch.object(tracker_module, "horn_schunck", wraps=tracker_module.horn_schunck) as hs:
        zero.step(FrameInput(Detections(boxes, np.full(len(boxes), 50.0)), img))
        projected.step(FrameInput(Detections(boxes, np.full(len(boxes), 50.0)), img))
    assert hs.call_args_list[0].kwargs["init"] is None  # zero start
    assert hs.call_args_list[1].kwargs["init"] is not None  # the shipped reading: warm start
