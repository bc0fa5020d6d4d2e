"""norfair (Tryolabs, https://github.com/tryolabs/norfair), run from its PyPI release as its MOTChallenge demo
(``demos/motmetrics4norfair``) runs it.

The peer is norfair's own code: each detection becomes a ``norfair.Detection`` of two points, its top-left and
bottom-right corners, both with the detection's score; ``norfair.Tracker`` with IoU distance (1 - IoU of the
boxes), a FilterPy Kalman filter per object and the demo's constants (distance_threshold 0.9,
detection_threshold 0.5, pointwise_hit_counter_max 3, hit_counter_max 8, initialization_delay norfair's default
hit_counter_max // 2) associates them. Reported per frame, as the demo writes them: every object that
``Tracker.update`` returns (initialised and still alive, so also objects coasting without a detection), the box
of its estimate (tlwh pixels), the score of its last detection (mean of its two points).

Not used: the demo's camera-motion compensation (``MotionEstimator``, optical flow on the images), because the
peers are compared on detections alone and KITTI has no images. ``detection_threshold`` is in the units of the
scores given; the demo's 0.5 assumes [0, 1] (:mod:`benchmarks.peers.scores` maps them). norfair's
``detection_threshold`` only keeps low-score corners out of an object's Kalman update: a low-score detection
still creates and sustains objects. ``min_score`` (off by default, as in the demo, whose detections were
filtered by their provider) is the score filter a user puts in front of norfair: detections below it are not
given to the tracker. Estimated boxes without positive width and height are not reported.

norfair is a benchmark dependency: this module imports it only when a tracker is built, so the other peers run
without it (:func:`available`).
"""
from __future__ import annotations

import importlib.util
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from benchmarks.peers.common import Frame, PeerOutput

__all__ = ["NorfairParams", "available", "run", "to_norfair_points", "from_norfair_points"]


@dataclass(frozen=True)
class NorfairParams:
    """``distance_threshold`` maximum 1 - IoU of a match; ``detection_threshold`` a point (corner) with a lower
    score does not update its object; ``hit_counter_max`` frames an object lives on without detections (and its
    hit counter's ceiling); ``initialization_delay`` hits before it is reported (None: hit_counter_max // 2);
    ``pointwise_hit_counter_max`` the same per point; ``distance`` norfair's distance name; ``min_score``
    detections scoring below it are not given to norfair (None: all are)."""

    distance_threshold: float = 0.9
    detection_threshold: float = 0.5
    hit_counter_max: int = 8
    initialization_delay: int | None = None
    pointwise_hit_counter_max: int = 3
    distance: str = "iou"
    min_score: float | None = None


def available() -> bool:
    """True when the norfair package can be imported."""
    return importlib.util.find_spec("norfair") is not None


def to_norfair_points(box: np.ndarray) -> np.ndarray:
    """tlwh (4,) -> norfair's box points [[x1, y1], [x2, y2]] (2, 2)."""
    x, y, w, h = box
    return np.array([[x, y], [x + w, y + h]], dtype=np.float64)


def from_norfair_points(points: np.ndarray) -> np.ndarray:
    """norfair's box points [[x1, y1], [x2, y2]] -> tlwh (4,)."""
    (x1, y1), (x2, y2) = np.asarray(points, dtype=np.float64)
    return np.array([x1, y1, x2 - x1, y2 - y1])


def _tracker(params: NorfairParams) -> Any:
    from norfair import Tracker
    from norfair.filter import FilterPyKalmanFilterFactory

    return Tracker(distance_function=params.distance, distance_threshold=params.distance_threshold,
                   detection_threshold=params.detection_threshold, hit_counter_max=params.hit_counter_max,
                   initialization_delay=params.initialization_delay,
                   pointwise_hit_counter_max=params.pointwise_hit_counter_max,
                   filter_factory=FilterPyKalmanFilterFactory())


def run(frames: Iterable[Frame], params: NorfairParams | None = None) -> list[list[PeerOutput]]:
    """Track a whole sequence of ``(boxes tlwh, scores)`` frames with norfair; one output list per frame."""
    from norfair import Detection

    params = params or NorfairParams()
    tracker = _tracker(params)
    out: list[list[PeerOutput]] = []
    for boxes, scores in frames:
        if params.min_score is not None:
            keep = scores >= params.min_score
            boxes, scores = boxes[keep], scores[keep]
        dets = [Detection(to_norfair_points(b), np.array([s, s], dtype=np.float64))
                for b, s in zip(boxes, scores.tolist())]
        objs = tracker.update(detections=dets)
        frame: list[PeerOutput] = []
        for o in objs:
            box = from_norfair_points(o.estimate)
            if np.isfinite(box).all() and box[2] > 0 and box[3] > 0:
                frame.append(PeerOutput(int(o.id), box, float(np.mean(o.last_detection.scores))))
        out.append(frame)
    return out


def self_check() -> None:
    """Two boxes moving in lines keep two distinct ids once norfair reports them (after its initialisation
    delay of 4 hits)."""
    frames = [(np.array([[10.0 + 3 * t, 10, 20, 40], [200.0 - 3 * t, 12, 20, 40]]), np.array([0.9, 0.8]))
              for t in range(12)]
    outs = run(frames)
    ids = [sorted(o.track_id for o in f) for f in outs]
    assert ids[:4] == [[]] * 4 and all(len(set(i)) == 2 for i in ids[5:]), ids
    print("norfair self-check ok")


if __name__ == "__main__":
    self_check()
