"""Search-area gating (eq. 4), fusion, Hungarian assignment with infeasible pairs, and the IoU-only pass."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.association import Assignment, assign, by_iou, fuse
from stmot_ros.core.search_area import in_search_area, search_radii


def test_search_radius_grows_with_misses_and_is_capped() -> None:
    r = search_radii(np.array([100.0, 100.0, 100.0]), np.array([0, 2, 50]), base=1.0, growth=0.5, cap=3.0)
    assert np.allclose(r, [100.0, 200.0, 300.0])


def test_in_search_area_boundary_included() -> None:
    tracks = np.array([[0.0, 0.0]])
    dets = np.array([[3.0, 4.0], [3.0, 4.1], [0.0, 0.0]])
    assert in_search_area(tracks, np.array([5.0]), dets).tolist() == [[True, False, True]]


def test_fuse_weighted_mean_and_infeasible() -> None:
    a = np.array([[1.0, 0.0]])
    b = np.array([[0.5, 1.0]])
    out = fuse([(3.0, a), (1.0, b)], np.array([[True, False]]))
    assert np.isclose(out[0, 0], 0.875) and out[0, 1] == -np.inf


def test_hungarian_optimal_not_greedy() -> None:
    # greedy would take (0,0)=0.9 then (1,1)=0.1 (total 1.0); optimal is (0,1)+(1,0) = 0.8 + 0.8
    sim = np.array([[0.9, 0.8], [0.8, 0.1]])
    res = assign(sim, threshold=0.0)
    assert sorted(map(tuple, res.matches.tolist())) == [(0, 1), (1, 0)]
    assert len(res.unmatched_tracks) == 0 and len(res.unmatched_detections) == 0


def test_infeasible_and_below_threshold_never_match() -> None:
    sim = np.array([[-np.inf, 0.2, 0.9], [-np.inf, -np.inf, -np.inf], [0.1, 0.6, -np.inf]])
    res = assign(sim, threshold=0.5)
    assert sorted(map(tuple, res.matches.tolist())) == [(0, 2), (2, 1)]
    assert res.unmatched_tracks.tolist() == [1]
    assert res.unmatched_detections.tolist() == [0]


def test_empty_inputs() -> None:
    res = assign(np.zeros((0, 3)), 0.5)
    assert res.matches.shape == (0, 2) and res.unmatched_detections.tolist() == [0, 1, 2]
    res = assign(np.zeros((2, 0)), 0.5)
    assert res.unmatched_tracks.tolist() == [0, 1]


def test_by_iou_gates_at_the_minimum_overlap() -> None:
    tracks = np.array([[0.0, 0, 10, 10], [50.0, 0, 10, 10]])
    dets = np.array([[5.0, 0, 10, 10], [51.0, 0, 10, 10], [2.0, 0, 10, 10]])  # IoU to track 0: 1/3, -, 2/3
    a = by_iou(tracks, dets, 0.5)
    assert a.matches.tolist() == [[0, 2], [1, 1]] and a.unmatched_detections.tolist() == [0]
    b = by_iou(tracks[:1], dets[:1], 0.4)  # 1/3 under 0.4
    assert not len(b.matches) and b.unmatched_tracks.tolist() == [0]
    c = by_iou(tracks[:1], np.array([[0.0, 0, 10, 5]]), 0.5)  # IoU exactly 0.5 matches
    assert c.matches.tolist() == [[0, 0]]


def test_an_assignment_over_some_tracks_names_them() -> None:
    a = Assignment(np.array([[1, 0]]), np.array([0, 2]), np.array([1]))
    b = a.of_tracks(np.array([4, 7, 9]))
    assert b.matches.tolist() == [[7, 0]] and b.unmatched_tracks.tolist() == [4, 9]
    assert b.unmatched_detections.tolist() == [1]
    empty = Assignment(np.zeros((0, 2), dtype=np.int64), np.array([0]), np.array([], dtype=np.int64))
    assert empty.of_tracks(np.array([3])).unmatched_tracks.tolist() == [3]
