"""Step 1, detection clean-up: confidence filter, non-maximum suppression, adaptive score thresholds
(:func:`clean` applies them in the tracker's order).

Boxes are float64 arrays (N, 4) in tlwh = (x_left, y_top, width, height), pixels.

The adaptive threshold goes beyond the paper. Detector scores have no common scale (ACF scores on MOT15 span
-0.3..127 and their meaning differs per sequence), so a fixed threshold tuned on one stream loses badly on
another. :class:`ScoreQuantiles` keeps the last ``window`` scores of the stream and turns quantiles of them into
the "high" (may start and extend tracks) and "low" (discard below) thresholds; it only ever looks at scores that
have already arrived, so the tracker stays online.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

if TYPE_CHECKING:  # the config only as a type: this module loads without yaml and OpenCV
    from stmot_ros.core.config import TrackerConfig


@dataclass(frozen=True, eq=False)
class Detections:
    """Detections of one frame: ``boxes`` (N, 4) tlwh pixels, ``scores`` (N,) detector units, and ``labels``
    (N,) str class ids (a numpy object array), or None when the detector gives no class (one class)."""

    boxes: np.ndarray
    scores: np.ndarray
    labels: np.ndarray | None = None

    @staticmethod
    def empty() -> Detections:
        return Detections(np.zeros((0, 4)), np.zeros(0))

    def __len__(self) -> int:
        return len(self.scores)

    def select(self, mask_or_index: np.ndarray) -> Detections:
        labels = None if self.labels is None else self.labels[mask_or_index]
        return Detections(self.boxes[mask_or_index], self.scores[mask_or_index], labels)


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
    over = (iou_matrix(boxes_tlwh[order], boxes_tlwh[order]) > iou_threshold).tolist()
    suppressed = [False] * len(order)
    keep: list[int] = []
    for i, row in enumerate(over):  # plain Python: a frame has tens of boxes, numpy calls would cost more
        if suppressed[i]:
            continue
        keep.append(i)
        for j in range(i + 1, len(row)):
            if row[j]:
                suppressed[j] = True
    return order[keep]


def cross_class_keep(boxes_tlwh: np.ndarray, scores: np.ndarray, labels: np.ndarray, iou_threshold: float,
                     eligible: np.ndarray) -> np.ndarray:
    """Boolean mask of the detections that cross-class suppression keeps.

    Greedy, highest score first over the ``eligible`` detections: a detection is dropped when a kept detection of
    another class with a higher score (ties: the earlier) overlaps it with IoU above ``iou_threshold``. Detections
    of one class never suppress each other here (each class has its own NMS), and detections not ``eligible``
    (e.g. below their class's confidence threshold) neither suppress nor are suppressed. ``iou_threshold >= 1``
    keeps everything.
    """
    keep = np.ones(len(scores), dtype=bool)
    idx = np.flatnonzero(eligible)
    if iou_threshold >= 1.0 or len(idx) <= 1:
        return keep
    order = idx[np.argsort(-scores[idx], kind="stable")]
    over = iou_matrix(boxes_tlwh[order], boxes_tlwh[order]) > iou_threshold
    over &= labels[order][:, None] != labels[order][None, :]
    suppressed = np.zeros(len(order), dtype=bool)
    for i in range(len(order)):
        if not suppressed[i]:
            suppressed[i + 1:] |= over[i, i + 1:]
    keep[order[suppressed]] = False
    return keep


def scale_widths(boxes_tlwh: np.ndarray, scale: float) -> np.ndarray:
    """(N, 4) tlwh boxes with their widths multiplied by ``scale`` about their centres (a new array)."""
    out = np.array(boxes_tlwh, dtype=np.float64, copy=True)
    out[:, 0] += out[:, 2] * (1.0 - scale) / 2.0
    out[:, 2] *= scale
    return out


def valid_mask(dets: Detections, min_height: float = 0.0) -> np.ndarray:
    """Boolean mask of detections with finite values, positive size and height >= ``min_height``."""
    b = dets.boxes
    finite = np.isfinite(b).all(axis=1) & np.isfinite(dets.scores)
    with np.errstate(invalid="ignore"):
        return finite & (b[:, 2] > 0) & (b[:, 3] > 0) & (b[:, 3] >= min_height)


def ring_put(ring: np.ndarray, next_: int, count: int, values: np.ndarray) -> tuple[int, int]:
    """Write ``values`` (rows along axis 0) into the ring buffer ``ring`` at ``next_`` (overwriting the oldest;
    only the last ``len(ring)`` when there are more); returns the new (next, count) for ``count`` valid rows."""
    n, w = len(values), len(ring)
    if n >= w:
        ring[:] = values[-w:]
        return 0, w
    end = next_ + n
    if end <= w:
        ring[next_:end] = values
    else:
        split = w - next_
        ring[next_:] = values[:split]
        ring[:n - split] = values[split:]
    return end % w, min(count + n, w)


class ScoreQuantiles:
    """Running quantiles of the last ``window`` detection scores of one stream (see the module docstring).

    Scores live in a fixed ring buffer; quantiles are cached until the next :meth:`add`, so asking for several
    per frame costs one sort of at most ``window`` values.
    """

    def __init__(self, window: int) -> None:
        self._ring = np.empty(window, dtype=np.float64)
        self._count = 0   # valid entries (<= window)
        self._next = 0    # where the next score goes
        self._sorted: np.ndarray | None = None
        self._cache: dict[float, float] = {}

    def add(self, scores: np.ndarray) -> None:
        if not len(scores):
            return
        self._next, self._count = ring_put(self._ring, self._next, self._count, scores)
        self._sorted = None
        self._cache.clear()

    def reset(self) -> None:
        self._count = self._next = 0
        self._sorted = None
        self._cache.clear()

    def quantile(self, q: float) -> float:
        """Quantile ``q`` of the recent scores (linear interpolation); -inf before any score was seen."""
        if not self._count:
            return -np.inf
        cached = self._cache.get(q)
        if cached is None:
            if self._sorted is None:
                self._sorted = np.sort(self._ring[:self._count])
            srt = self._sorted
            pos = q * (len(srt) - 1)
            lo = int(pos)
            hi = min(lo + 1, len(srt) - 1)
            cached = self._cache[q] = float(srt[lo] + (pos - lo) * (srt[hi] - srt[lo]))
        return cached

    def thresholds(self, low_q: float, high_q: float, floor: float) -> tuple[float, float]:
        """(low, high) score thresholds; both ``floor`` until any score has been seen."""
        if not self._count:
            return floor, floor
        return max(self.quantile(low_q), floor), max(self.quantile(high_q), floor)


def clean(raw: Detections, scores: ScoreQuantiles, cfg: TrackerConfig,
          adjust: Callable[[Detections], Detections] | None = None) -> tuple[Detections, np.ndarray]:
    """Step 1 on one frame: the detections kept and which of them are "high" (may start tracks and enter the
    first association pass; the rest only extend confirmed tracks in the second).

    Invalid boxes and those under ``min_confidence`` go first; the widths are rescaled by ``box_width_scale``;
    the remaining scores join the stream statistics ``scores`` (which also drive early confirmation and the
    report floor); then the low threshold drops some, ``adjust`` (when given) may change the boxes of the rest
    (the tracker's near-camera heights, :mod:`height_line`), NMS at ``nms_iou`` drops more, and the high
    threshold flags the high ones. With ``adaptive_confidence`` the thresholds are the stream's ``low_score_quantile`` and
    ``high_score_quantile``, floored at ``min_confidence``; without, both are ``min_confidence``; the high one
    is raised to ``high_confidence`` where that is larger.
    """
    keep = valid_mask(raw, cfg.min_box_height) & (raw.scores >= cfg.min_confidence)
    dets = raw if keep.all() else raw.select(keep)
    if cfg.box_width_scale != 1.0:
        dets = Detections(scale_widths(dets.boxes, cfg.box_width_scale), dets.scores, dets.labels)
    scores.add(dets.scores)
    if cfg.adaptive_confidence:
        low, high = scores.thresholds(cfg.low_score_quantile, cfg.high_score_quantile, cfg.min_confidence)
    else:
        low = high = cfg.min_confidence
    dets = dets.select(dets.scores >= low)
    if adjust is not None:
        dets = adjust(dets)
    dets = dets.select(nms(dets.boxes, dets.scores, cfg.nms_iou))
    return dets, dets.scores >= max(high, cfg.high_confidence)
