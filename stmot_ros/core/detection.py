"""Step 1, detection clean-up: confidence filter, non-maximum suppression, adaptive score thresholds.

Boxes are float64 arrays (N, 4) in tlwh = (x_left, y_top, width, height), pixels.

The adaptive threshold goes beyond the paper. Detector scores have no common scale (ACF scores on MOT15 span
-0.3..127 and their meaning differs per sequence), so a fixed threshold tuned on one stream loses badly on
another. :class:`ScoreQuantiles` keeps the last ``window`` scores of the stream and turns quantiles of them into
the "high" (may start and extend tracks) and "low" (discard below) thresholds; it only ever looks at scores that
have already arrived, so the tracker stays online.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Detections:
    """Detections of one frame: ``boxes`` (N, 4) tlwh pixels, ``scores`` (N,) detector units."""

    boxes: np.ndarray
    scores: np.ndarray

    @staticmethod
    def empty() -> Detections:
        return Detections(np.zeros((0, 4)), np.zeros(0))

    def __len__(self) -> int:
        return len(self.scores)

    def select(self, mask_or_index: np.ndarray) -> Detections:
        return Detections(self.boxes[mask_or_index], self.scores[mask_or_index])


def tlwh_to_tlbr(boxes: np.ndarray) -> np.ndarray:
    """(N, 4) tlwh -> (N, 4) (x1, y1, x2, y2)."""
    out = np.array(boxes, dtype=np.float64, copy=True)
    out[:, 2:] += out[:, :2]
    return out


def iou_matrix(a_tlwh: np.ndarray, b_tlwh: np.ndarray) -> np.ndarray:
    """Intersection over union of every box of ``a`` with every box of ``b``: (N, M) in [0, 1].

    Pairs whose union is empty (both boxes of zero area) get 0.
    """
    if len(a_tlwh) == 0 or len(b_tlwh) == 0:
        return np.zeros((len(a_tlwh), len(b_tlwh)))
    ax1, ay1 = a_tlwh[:, 0:1], a_tlwh[:, 1:2]
    ax2, ay2 = ax1 + a_tlwh[:, 2:3], ay1 + a_tlwh[:, 3:4]
    bx1, by1 = b_tlwh[:, 0], b_tlwh[:, 1]
    bx2, by2 = bx1 + b_tlwh[:, 2], by1 + b_tlwh[:, 3]
    iw = np.minimum(ax2, bx2) - np.maximum(ax1, bx1)
    ih = np.minimum(ay2, by2) - np.maximum(ay1, by1)
    np.clip(iw, 0.0, None, out=iw)
    np.clip(ih, 0.0, None, out=ih)
    inter = iw * ih
    union = (a_tlwh[:, 2:3] * a_tlwh[:, 3:4]) + (b_tlwh[:, 2] * b_tlwh[:, 3]) - inter
    return inter / np.maximum(union, np.finfo(np.float64).tiny)


def nms(boxes_tlwh: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Greedy non-maximum suppression: indices of the kept boxes, highest score first.

    A box is suppressed when its IoU with a kept, higher-scoring box exceeds ``iou_threshold``; ties in score
    keep the earlier box. ``iou_threshold >= 1`` keeps everything.
    """
    order = np.argsort(-scores, kind="stable")
    if iou_threshold >= 1.0 or len(order) <= 1:
        return order
    ious = iou_matrix(boxes_tlwh[order], boxes_tlwh[order])
    keep: list[int] = []
    suppressed = np.zeros(len(order), dtype=bool)
    for i in range(len(order)):
        if suppressed[i]:
            continue
        keep.append(i)
        suppressed |= ious[i] > iou_threshold
    return order[np.array(keep, dtype=np.int64)]


def valid_mask(dets: Detections, min_height: float = 0.0) -> np.ndarray:
    """Boolean mask of detections with finite values, positive size and height >= ``min_height``."""
    b = dets.boxes
    finite = np.isfinite(b).all(axis=1) & np.isfinite(dets.scores)
    with np.errstate(invalid="ignore"):
        return finite & (b[:, 2] > 0) & (b[:, 3] > 0) & (b[:, 3] >= min_height)


class ScoreQuantiles:
    """Running quantiles of the last ``window`` detection scores of one stream (see the module docstring).

    Quantiles are cached until the next :meth:`add`, so asking for several per frame costs one sort.
    """

    def __init__(self, window: int) -> None:
        self._scores: deque[float] = deque(maxlen=window)
        self._sorted: np.ndarray | None = None
        self._cache: dict[float, float] = {}

    def add(self, scores: np.ndarray) -> None:
        if len(scores):
            self._scores.extend(scores.tolist())
            self._sorted = None
            self._cache.clear()

    def reset(self) -> None:
        self._scores.clear()
        self._sorted = None
        self._cache.clear()

    def quantile(self, q: float) -> float:
        """Quantile ``q`` of the recent scores (linear interpolation); -inf before any score was seen."""
        if not self._scores:
            return -np.inf
        if q not in self._cache:
            if self._sorted is None:
                self._sorted = np.sort(np.fromiter(self._scores, dtype=np.float64, count=len(self._scores)))
            pos = q * (len(self._sorted) - 1)
            lo = int(np.floor(pos))
            hi = min(lo + 1, len(self._sorted) - 1)
            self._cache[q] = float(self._sorted[lo] + (pos - lo) * (self._sorted[hi] - self._sorted[lo]))
        return self._cache[q]

    def thresholds(self, low_q: float, high_q: float, floor: float) -> tuple[float, float]:
        """(low, high) score thresholds; both ``floor`` until any score has been seen."""
        if not self._scores:
            return floor, floor
        return max(self.quantile(low_q), floor), max(self.quantile(high_q), floor)
