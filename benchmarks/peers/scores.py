"""Mapping detector scores to [0, 1] for the peers whose thresholds assume probabilities.

ByteTrack multiplies IoU by the score (``fuse_score``) and, like norfair and the IOU tracker, thresholds scores
with values chosen for [0, 1]; the shared detectors do not give [0, 1]:

* **PointRCNN (KITTI)** scores are classification logits (about -1..16): mapped by the logistic function
  ``1 / (1 + exp(-s))``, which turns a logit into the probability the detector was trained to output.
* **ACF (MOT15)** scores are boosted-classifier margins with no probabilistic meaning (about -0.3..127 on the
  shared sequences, 99th percentile 102-115): mapped linearly, ``clip(s / 100, 0, 1)``, the scale fixed from the
  score range before any tracking result was seen (3 % of the shared boxes saturate at 1).

Both maps are fixed functions of one score (no statistics of the sequence, so causal and online), monotonic (a
peer's ranking of its detections is unchanged) and applied in the same way to every peer of a benchmark. The
tracker of this project takes raw detector scores; its thresholds are in detector units.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from benchmarks.peers.common import Frame

__all__ = ["ScoreMap", "ACF_MAP", "POINTRCNN_MAP", "map_frames"]


@dataclass(frozen=True)
class ScoreMap:
    """``kind`` ``linear``: ``clip(s / scale, 0, 1)``; ``logistic``: ``1 / (1 + exp(-s / scale))``."""

    kind: Literal["linear", "logistic"]
    scale: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("linear", "logistic"):
            raise ValueError(f"score map kind {self.kind!r}: not 'linear' or 'logistic'")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"score map scale {self.scale!r}: must be a positive finite number")

    def __call__(self, scores: np.ndarray) -> np.ndarray:
        """The mapped scores, float64 in [0, 1], same shape as ``scores``."""
        s = np.asarray(scores, dtype=np.float64) / self.scale
        if self.kind == "linear":
            return np.clip(s, 0.0, 1.0)
        # written with exp of a non-positive number only, so no overflow for large |s|
        e = np.exp(-np.abs(s))
        return np.where(s >= 0, 1.0 / (1.0 + e), e / (1.0 + e))

    def describe(self) -> str:
        """One line for tables: the formula."""
        if self.kind == "linear":
            return f"clip(score / {self.scale:g}, 0, 1)"
        return "1 / (1 + exp(-score))" if self.scale == 1.0 else f"1 / (1 + exp(-score / {self.scale:g}))"


ACF_MAP = ScoreMap("linear", 100.0)
"""MOT15's public ACF detections."""
POINTRCNN_MAP = ScoreMap("logistic")
"""KITTI's PointRCNN detections (logits)."""


def map_frames(frames: list[Frame], score_map: ScoreMap) -> list[Frame]:
    """The frames with their scores mapped (boxes shared, not copied)."""
    return [(boxes, score_map(scores)) for boxes, scores in frames]
