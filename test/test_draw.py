"""stmot_ros.draw: stable per-id colours and boxes drawn where they belong."""
from __future__ import annotations

import numpy as np

from stmot_ros.draw import draw_tracks, track_colour


def test_track_colour_is_stable_per_id_and_differs_between_ids() -> None:
    assert track_colour(7) == track_colour(7)
    assert track_colour(7) != track_colour(8)
    assert all(64 <= c < 256 for c in track_colour(123))


def test_draw_tracks_draws_the_box_in_the_tracks_colour_and_leaves_the_input_alone() -> None:
    image = np.zeros((40, 60, 3), np.uint8)
    out = draw_tracks(image, [(3, np.array([10.0, 12.0, 20.0, 15.0]))], thickness=1)
    assert not image.any(), "the input image is not drawn on"
    assert tuple(out[12, 20]) == track_colour(3)   # top edge of the box
    assert tuple(out[27, 30]) == track_colour(3)   # bottom edge (y + h)
    assert not out[20, 20].any()                   # inside the box: untouched
