"""Drawing tracks on images (OpenCV): one colour per track id, the same in the node's debug image and the demo.

No ROS imports: the node (``tracks/image``) and :mod:`stmot_ros.demo` (``demo.mp4``) both call it.
"""
from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np


def track_colour(track_id: int) -> tuple[int, int, int]:
    """A BGR colour for ``track_id``, the same in every process and run (seeded by the id), never too dark."""
    b, g, r = (int(c) for c in np.random.default_rng(int(track_id)).integers(64, 256, 3))
    return b, g, r


def draw_tracks(image: np.ndarray, tracks: Iterable[tuple[int, np.ndarray]], thickness: int = 2) -> np.ndarray:
    """A copy of ``image`` (BGR) with each (track id, tlwh box in pixels) drawn as its box and its id."""
    out = image.copy()
    for track_id, box in tracks:
        x, y, w, h = (int(round(float(v))) for v in box)
        colour = track_colour(track_id)
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, thickness)
        cv2.putText(out, str(track_id), (x, max(12, y - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, thickness)
    return out
