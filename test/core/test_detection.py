"""IoU, NMS, validity and the adaptive score thresholds, on hand-computed boxes."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.detection import (Detections, ScoreQuantiles, clean, cross_class_keep, iou_matrix, nms,
                                      ring_put, scale_widths, valid_mask)


def test_iou_hand_computed() -> None:
    a = np.array([[0.0, 0.0, 10.0, 10.0]])
    b = np.array([[5.0, 0.0, 10.0, 10.0], [20.0, 20.0, 5.0, 5.0], [0.0, 0.0, 10.0, 10.0]])
    assert np.allclose(iou_matrix(a, b), [[50.0 / 150.0, 0.0, 1.0]])
    assert iou_matrix(a, np.zeros((0, 4))).shape == (1, 0)


def test_nms_keeps_highest_and_non_overlapping() -> None:
    boxes = np.array([[0.0, 0, 10, 10], [1.0, 0, 10, 10], [50.0, 50, 10, 10], [2.0, 0, 10, 10]])
    scores = np.array([0.5, 0.9, 0.3, 0.1])
    keep = nms(boxes, scores, 0.5)
    assert keep.tolist() == [1, 2]
    assert sorted(nms(boxes, scores, 1.0).tolist()) == [0, 1, 2, 3]


def test_nms_threshold_is_strict() -> None:
    boxes = np.array([[0.0, 0, 10, 10], [5.0, 0, 10, 10]])  # IoU 1/3
    assert len(nms(boxes, np.array([1.0, 0.5]), 1.0 / 3.0)) == 2
    assert len(nms(boxes, np.array([1.0, 0.5]), 0.3)) == 1


def test_cross_class_keep_drops_the_lower_score_of_another_class() -> None:
    # 0 and 1 overlap at IoU 90/110 (x shifted by 1 of 10), 0 and 2 at 80/120 (by 2); 3 stands apart
    boxes = np.array([[0.0, 0, 10, 10], [1.0, 0, 10, 10], [2.0, 0, 10, 10], [50.0, 0, 10, 10]])
    labels = np.array(["cyclist", "pedestrian", "pedestrian", "pedestrian"], dtype=object)
    scores = np.array([5.0, 4.0, 3.0, 1.0])
    everyone = np.ones(4, dtype=bool)
    # the cyclist (highest) suppresses both pedestrians over it; pedestrians never suppress each other here
    assert cross_class_keep(boxes, scores, labels, 0.5, everyone).tolist() == [True, False, False, True]
    # at 0.7 (above 80/120) the farther pedestrian stays
    assert cross_class_keep(boxes, scores, labels, 0.7, everyone).tolist() == [True, False, True, True]
    # the cyclist scoring lowest: the first pedestrian suppresses it, and the second pedestrian stays
    assert cross_class_keep(boxes, np.array([1.0, 4.0, 3.0, 1.0]), labels, 0.5, everyone).tolist() == \
        [False, True, True, True]
    # a detection that is not eligible (below its class's threshold) neither suppresses nor is suppressed
    assert cross_class_keep(boxes, scores, labels, 0.5, np.array([False, True, True, True])).tolist() == \
        [True, True, True, True]
    # ties keep the earlier box; 1 keeps everything; the threshold is strict (IoU 9/11 is not above 9/11)
    assert cross_class_keep(boxes[:2], np.array([2.0, 2.0]), labels[:2], 0.5, everyone[:2]).tolist() == [True, False]
    assert cross_class_keep(boxes, scores, labels, 1.0, everyone).all()
    assert cross_class_keep(boxes[:2], scores[:2], labels[:2], 9 / 11, everyone[:2]).all()


def test_valid_mask_rejects_nan_and_non_positive() -> None:
    d = Detections(np.array([[0, 0, 5, 5], [0, 0, 0, 5], [np.nan, 0, 5, 5], [0, 0, 5, -1], [0, 0, 5, 3]],
                            dtype=float), np.array([1.0, 1, 1, 1, np.inf]))
    assert valid_mask(d).tolist() == [True, False, False, False, False]
    assert valid_mask(Detections(np.array([[0, 0, 5, 5.0]]), np.array([1.0])), min_height=6).tolist() == [False]


def test_score_quantiles() -> None:
    q = ScoreQuantiles(window=4)
    assert q.thresholds(0.1, 0.5, floor=-1.0) == (-1.0, -1.0)
    q.add(np.array([10.0, 20.0, 30.0, 40.0, 50.0]))  # window keeps 20..50
    low, high = q.thresholds(0.0, 0.5, floor=-1.0)
    assert low == 20.0 and high == 35.0
    assert q.thresholds(0.0, 0.5, floor=30.0) == (30.0, 35.0)


def test_scale_widths_keeps_the_centre_and_the_height() -> None:
    boxes = np.array([[10.0, 20.0, 40.0, 80.0], [0.0, 0.0, 3.0, 5.0]])
    out = scale_widths(boxes, 0.5)
    assert out.tolist() == [[20.0, 20.0, 20.0, 80.0], [0.75, 0.0, 1.5, 5.0]]
    assert boxes[0, 0] == 10.0  # the input is left as it was
    assert scale_widths(boxes, 2.0)[0].tolist() == [-10.0, 20.0, 80.0, 80.0]


def _frame() -> Detections:
    # 0 and 1 overlap at IoU 8/12 (x shifted by 2 of 10); 2 has no width; 3 scores under the minimum; 4 apart
    boxes = np.array([[0.0, 0, 10, 10], [2.0, 0, 10, 10], [30.0, 0, 0, 10], [60.0, 0, 10, 10],
                      [90.0, 0, 10, 10]])
    return Detections(boxes, np.array([5.0, 6.0, 9.0, 0.5, 2.0]))


def test_clean_with_fixed_thresholds_drops_invalid_low_and_suppressed() -> None:
    # quantiles that would drop the score-2 box and flag only 6 if they were used
    cfg = TrackerConfig(adaptive_confidence=False, min_confidence=1.0, high_confidence=3.0, nms_iou=0.5,
                        low_score_quantile=0.5, high_score_quantile=1.0)
    scores = ScoreQuantiles(10)
    dets, high = clean(_frame(), scores, cfg)
    assert dets.boxes[:, 0].tolist() == [2.0, 90.0]   # 1 suppresses 0; 2 invalid; 3 under the minimum
    assert high.tolist() == [True, False]              # 6 >= 3, 2 < 3
    assert scores.quantile(0.0) == 2.0 and scores.quantile(1.0) == 6.0  # the valid, confident ones: 5, 6, 2


def test_clean_narrows_boxes_before_the_nms() -> None:
    # at width 0.5 the two boxes are 5 wide 2 apart: IoU 3/7 < 0.5, so both stay
    cfg = TrackerConfig(adaptive_confidence=False, min_confidence=1.0, nms_iou=0.5, box_width_scale=0.5)
    dets, _ = clean(_frame(), ScoreQuantiles(10), cfg)
    assert np.allclose(dets.boxes[:, 0], [4.5, 2.5, 92.5]) and np.allclose(dets.boxes[:, 2], 5.0)


def test_clean_with_adaptive_thresholds_takes_the_stream_quantiles() -> None:
    cfg = TrackerConfig(adaptive_confidence=True, min_confidence=1.0, low_score_quantile=0.5,
                        high_score_quantile=1.0, nms_iou=1.0)
    scores = ScoreQuantiles(10)
    dets, high = clean(_frame(), scores, cfg)
    # the stream holds 5, 6, 2: low = median 5, high = max 6
    assert dict(zip(dets.scores.tolist(), high.tolist())) == {5.0: False, 6.0: True}
    # the next frame's thresholds include its own scores: 5, 6, 2, 3, 4 -> low = median 4, high 6
    dets, high = clean(Detections(np.array([[0.0, 0, 10, 10], [20.0, 0, 10, 10]]), np.array([3.0, 4.0])),
                       scores, cfg)
    assert dets.scores.tolist() == [4.0] and high.tolist() == [False]


def test_clean_keeps_a_score_at_the_minimum_and_a_box_at_the_minimum_height() -> None:
    boxes = np.array([[0.0, 0, 10, 10], [30.0, 0, 10, 4], [60.0, 0, 10, 10], [90.0, 0, 10, 5]])
    raw = Detections(boxes, np.array([1.0, 5.0, 0.99, 2.0]))
    cfg = TrackerConfig(adaptive_confidence=False, min_confidence=1.0, min_box_height=5.0)
    dets, _ = clean(raw, ScoreQuantiles(10), cfg)
    assert sorted(dets.boxes[:, 0].tolist()) == [0.0, 90.0]  # 4 px is under 5; 0.99 under 1


def test_clean_floors_the_quantiles_at_a_negative_minimum() -> None:
    boxes = np.array([[0.0, 0, 10, 10], [30.0, 0, 10, 10], [60.0, 0, 10, 10]])
    cfg = TrackerConfig(adaptive_confidence=True, min_confidence=-1.0, low_score_quantile=0.0,
                        high_score_quantile=0.5)
    dets, high = clean(Detections(boxes, np.array([-0.5, -0.2, 0.3])), ScoreQuantiles(10), cfg)
    # low = the lowest score -0.5 (above the floor -1), high = the median -0.2
    assert dict(zip(dets.scores.tolist(), high.tolist())) == {-0.5: False, -0.2: True, 0.3: True}


def test_clean_adjusts_the_kept_boxes_between_the_low_threshold_and_the_nms() -> None:
    cfg = TrackerConfig(adaptive_confidence=True, min_confidence=1.0, low_score_quantile=0.5,
                        high_score_quantile=1.0, nms_iou=0.5)
    seen = []

    def move(dets: Detections) -> Detections:  # box 0 (score 5) moved off box 1: the NMS keeps both
        seen.append(dets.scores.tolist())
        boxes = dets.boxes.copy()
        boxes[dets.scores == 5.0] = [50.0, 0.0, 10.0, 10.0]
        return Detections(boxes, dets.scores, dets.labels)

    dets, _ = clean(_frame(), ScoreQuantiles(10), cfg, adjust=move)
    assert seen == [[5.0, 6.0]]  # the stream's median 5 dropped score 2 first
    assert sorted(dets.boxes[:, 0].tolist()) == [2.0, 50.0]


def test_ring_put_wraps_and_keeps_the_newest_rows() -> None:
    ring = np.zeros((4, 2))
    nxt, count = ring_put(ring, 0, 0, np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]))
    assert (nxt, count) == (3, 3)
    nxt, count = ring_put(ring, nxt, count, np.array([[4.0, 4.0], [5.0, 5.0]]))  # wraps: 5 over the oldest
    assert (nxt, count) == (1, 4) and ring[:, 0].tolist() == [5.0, 2.0, 3.0, 4.0]
    nxt, count = ring_put(ring, nxt, count, np.arange(12.0).reshape(6, 2))  # more than fit: the last 4
    assert (nxt, count) == (0, 4) and ring[:, 0].tolist() == [4.0, 6.0, 8.0, 10.0]
