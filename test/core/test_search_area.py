"""Eq. 4 search circles: radii in box heights that grow with the misses, and the inside test, by hand."""
from __future__ import annotations

import numpy as np

from stmot_ros.core.search_area import in_search_area, search_radii


def test_radius_grows_with_misses_up_to_the_cap_in_box_heights() -> None:
    heights = np.array([10.0, 20.0, 20.0, 40.0])
    misses = np.array([0, 2, 4, 100])
    # base 1.5 + 0.25 per miss, capped at 3 (box heights): 1.5, 2.0, 2.5, 3.0 heights
    np.testing.assert_allclose(search_radii(heights, misses, 1.5, 0.25, 3.0), [15.0, 40.0, 50.0, 120.0])


def test_inside_is_distance_to_the_centre_at_most_the_radius_boundary_included() -> None:
    tracks = np.array([[0.0, 0.0], [100.0, 100.0]])
    radii = np.array([5.0, 1.0])
    dets = np.array([[3.0, 4.0],       # distance 5 from track 0: on its circle
                     [3.0, 4.01],      # just outside
                     [100.0, 101.0]])  # on track 1's circle, far from track 0
    inside = in_search_area(tracks, radii, dets)
    assert inside.shape == (2, 3) and inside.dtype == bool
    assert inside.tolist() == [[True, False, False], [False, False, True]]


def test_no_tracks_or_no_detections_give_empty_masks() -> None:
    assert in_search_area(np.zeros((0, 2)), np.zeros(0), np.zeros((3, 2))).shape == (0, 3)
    assert in_search_area(np.zeros((2, 2)), np.ones(2), np.zeros((0, 2))).shape == (2, 0)
