"""Search-area gating (eq. 4), fusion, and Hungarian assignment with infeasible pairs."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.association import assign, fuse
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
