"""People near a standing camera, detected in part: the height-against-foot-row line (beyond the paper).

A camera standing over flat ground sees a standing person's box height grow linearly with the image row of
the feet: ``height = slope * row + intercept`` (zero at the horizon). A detector has a largest box it finds
people in: on the shared MOT15 sequences the public ACF detections of ADL-Rundle-6 (1080 rows) stop at
615 px, while the people nearest the camera stand up to 1077 px tall, so the detector gives their legs, a box
the tracker then follows and reports a person too short (docs/results.md counts them).

:class:`HeightLine` learns the line online from the stream's confident detections (the rows and heights of
the last ``window`` of them whose box lies inside the image: :func:`teaching`) with the Theil-Sen estimator
(``scipy.stats.theilslopes``: the median of the pairwise slopes, and the median intercept under it, which the
short partial boxes and the false detections among them do not pull as they would a least-squares fit).
:func:`raise_short` then gives a box the line's height where the line puts a person taller than both
``min_fraction`` of the image and the tallest box the line was taught by (near the camera, beyond the
detector's largest boxes) and the box is under ``ratio`` of that height: its bottom row and centre column
kept, its width scaled with its height, its top not above the image. Boxes elsewhere are left alone: farther
away the detector finds whole people, and people there who stand shorter than the line (children, people on
steps) must keep their boxes. Keeping the bottom row is right for the legs a detector finds; a box whose
bottom is not the feet (a trunk above a hidden lower body) would be raised above the head, and nothing here
tells the two apart. :func:`near_camera` does both for one frame: the raise, and the teaching by the boxes as
detected (a raised box would teach the line itself).

Costs: one Theil-Sen fit of ``window`` points every :data:`REFIT_EVERY` frames that bring points (about 2 ms
at 400 points; the fit grows as the square of the window, hence its cap of 2000 in the config).
"""
from __future__ import annotations

import numpy as np
from scipy.stats import theilslopes

from stmot_ros.core.detection import ring_put

MIN_POINTS = 50
"""Detections learnt before the line is fitted and used."""

REFIT_EVERY = 5
"""Frames between two fits of the line once it exists (the line changes slowly: a camera's height and tilt)."""

FORGET_AFTER_MOVING = 5
"""Frames in a row the camera moved after which the tracker forgets the line (it may stand somewhere else
next); one frame of jitter does not (ADL-Rundle-6's standing camera has one frame judged moving)."""


class HeightLine:
    """Box height (px) against the image row of the box foot (px), fitted to the last ``window`` detections
    given to :meth:`add`; :attr:`slope` and :attr:`intercept` are None until :data:`MIN_POINTS` were given,
    and while the fit's slope is not positive (no ground seen in perspective)."""

    def __init__(self, window: int) -> None:
        self._points = np.empty((window, 2), dtype=np.float64)  # (foot row, height) px, a ring buffer
        self._count = 0
        self._next = 0
        self._frames_since_fit = 0
        self.slope: float | None = None
        self.intercept: float | None = None
        self.tallest = 0.0  # px: the tallest box of the window at the last fit

    def clear(self) -> None:
        """Forget every point and the line (the camera moved: its view of the ground may be another)."""
        self._count = self._next = self._frames_since_fit = 0
        self.slope = self.intercept = None
        self.tallest = 0.0

    def add(self, foot_rows: np.ndarray, heights: np.ndarray) -> None:
        """One frame's detections (foot rows and heights, px) into the window; refits the line when it has
        none yet and enough points, else every :data:`REFIT_EVERY` calls that bring points."""
        points = np.stack([np.asarray(foot_rows, dtype=np.float64).reshape(-1),
                           np.asarray(heights, dtype=np.float64).reshape(-1)], axis=1)
        if not len(points):
            return
        self._next, self._count = ring_put(self._points, self._next, self._count, points)
        self._frames_since_fit += 1
        if self._count >= MIN_POINTS and (self.slope is None or self._frames_since_fit >= REFIT_EVERY):
            self._fit()

    def _fit(self) -> None:
        self._frames_since_fit = 0
        rows, hs = self._points[:self._count, 0], self._points[:self._count, 1]
        self.tallest = float(hs.max())
        if np.ptp(rows) <= 0.0:
            self.slope = self.intercept = None
            return
        with np.errstate(invalid="ignore"):  # its confidence interval (unused) is NaN on exactly collinear points
            slope, intercept = theilslopes(hs, rows, method="joint")[:2]
        ok = np.isfinite(slope) and np.isfinite(intercept) and slope > 0.0
        self.slope, self.intercept = (float(slope), float(intercept)) if ok else (None, None)

    def heights_at(self, foot_rows: np.ndarray) -> np.ndarray:
        """The line's height (px) at these foot rows; NaN without a line."""
        rows = np.asarray(foot_rows, dtype=np.float64)
        if self.slope is None or self.intercept is None:
            return np.full(rows.shape, np.nan)
        return self.slope * rows + self.intercept


def teaching(boxes_tlwh: np.ndarray, scores: np.ndarray, min_score: float, image_height: float) -> np.ndarray:
    """Which detections teach the line: those scoring ``min_score`` or more that lie inside the image: the foot
    more than 2 px above its lower edge (a box cut by the edge does not show the feet) and the top below its
    upper edge (nor the head)."""
    boxes = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    return (np.asarray(scores) >= min_score) & (boxes[:, 1] + boxes[:, 3] < image_height - 2.0) & \
        (boxes[:, 1] > 0.0)


def raise_short(boxes_tlwh: np.ndarray, line: HeightLine, image_height: float, ratio: float,
                min_fraction: float) -> np.ndarray:
    """(N, 4) tlwh boxes (finite, of positive size) with those under ``ratio`` of the line's height at their
    foot row, where that height is over both ``min_fraction`` of ``image_height`` and the line's
    :attr:`~HeightLine.tallest`, raised to it (to the image's top row at most, and never lowered): bottom row
    and centre column kept, width scaled by the same factor as the height. A new array; the boxes as given
    without a line."""
    out = np.array(boxes_tlwh, dtype=np.float64, copy=True).reshape(-1, 4)
    if not len(out):
        return out
    foot = out[:, 1] + out[:, 3]
    target = line.heights_at(foot)
    with np.errstate(invalid="ignore"):
        height = np.minimum(target, foot)
        short = (target > max(min_fraction * image_height, line.tallest)) & (out[:, 3] < ratio * target) & \
            (height > out[:, 3])
    if not short.any():
        return out
    height = height[short]
    scale = height / out[short, 3]
    centre = out[short, 0] + out[short, 2] / 2.0
    out[short, 2] *= scale
    out[short, 0] = centre - out[short, 2] / 2.0
    out[short, 3] = height
    out[short, 1] = foot[short] - height
    return out


def near_camera(line: HeightLine, boxes_tlwh: np.ndarray, scores: np.ndarray, min_score: float,
                image_height: float, ratio: float, min_fraction: float) -> np.ndarray:
    """One frame on a standing camera: the boxes with the short ones near the camera raised to the line
    (:func:`raise_short`), after which the confident boxes as detected teach it (:func:`teaching`)."""
    raised = raise_short(boxes_tlwh, line, image_height, ratio, min_fraction)
    boxes = np.asarray(boxes_tlwh, dtype=np.float64).reshape(-1, 4)
    teach = teaching(boxes, scores, min_score, image_height)
    line.add(boxes[teach, 1] + boxes[teach, 3], boxes[teach, 3])
    return raised
