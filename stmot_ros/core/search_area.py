"""Step 4, search area (paper eq. 4): a detection is a candidate for a track only inside a circle.

The circle is centred on the track's Kalman-predicted box centre; its radius grows with N, the number of frames
the track has gone unassociated: ``radius = min(base + growth * N, cap)``. The paper gives the radius in pixels
without values; here base, growth and cap are in units of the predicted box height, so the same setting serves
a 60-pixel pedestrian far away and a 600-pixel one close by (pixels = units * height). The cap is a reading:
the paper's radius grows with N without bound (docs/fidelity.md).
"""
from __future__ import annotations

import numpy as np


def search_radii(heights: np.ndarray, misses: np.ndarray, base: float, growth: float,
                 cap: float) -> np.ndarray:
    """Radii in pixels (N,) for predicted box heights (N,) pixels and unassociated-frame counts (N,)."""
    return np.minimum(base + growth * misses, cap) * heights


def in_search_area(track_centres: np.ndarray, radii: np.ndarray, det_centres: np.ndarray) -> np.ndarray:
    """Eq. 4: (N, M) bool, True where detection m's centre lies within track n's circle (boundary included).

    ``track_centres`` (N, 2) and ``det_centres`` (M, 2) are pixel (x, y); ``radii`` (N,) pixels.
    """
    d2 = ((track_centres[:, None, :] - det_centres[None, :, :]) ** 2).sum(axis=2)
    return d2 <= (radii[:, None] ** 2)
