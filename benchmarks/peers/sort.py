"""SORT -- Simple Online and Realtime Tracking (Bewley, Ge, Ott, Ramos, Upcroft, ICIP 2016), from the paper.

Each track is a Kalman filter on x = [u, v, s, r, u', v', s']: box centre (u, v) px, area s = w*h px^2, aspect
r = w/h (constant: no velocity), constant velocity on u, v, s. Per frame: predict every track, match detections
to predicted boxes by Hungarian assignment on IoU (pairs with IoU < ``iou_threshold`` rejected), update the
matched filters, start a track for each unmatched detection, delete tracks unmatched for more than ``max_age``
frames. Output rule of the authors' release: a track is reported in a frame when it was updated in that frame
and (``hit_streak >= min_hits`` or ``frame_count <= min_hits``), where hit_streak counts consecutive updated
frames after its birth frame; the reported box is the Kalman (posterior) state box, the score that of the
matched detection. Boxes in and out are tlwh pixels. Defaults are the published ones (max_age 1, min_hits 3,
IoU 0.3, every detection used); ``score_threshold`` (in the units of the scores given) is an addition for
the grid, off by default.
Noise constants are the published defaults: R = diag(1, 1, 10, 10), P0 = diag(10, 10, 10, 10, 1e4, 1e4, 1e4),
Q = diag(1, 1, 1, 1, 1e-2, 1e-2, 1e-4).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from scipy.optimize import linear_sum_assignment

from benchmarks.peers.common import Frame, PeerOutput, iou_matrix

_F = np.eye(7)
_F[0, 4] = _F[1, 5] = _F[2, 6] = 1.0
_H = np.eye(4, 7)
_R = np.diag([1.0, 1.0, 10.0, 10.0])
_P0 = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])
_Q = np.diag([1.0, 1.0, 1.0, 1.0, 1e-2, 1e-2, 1e-4])


@dataclass(frozen=True)
class SortParams:
    """``max_age`` frames a track may go unmatched; ``min_hits`` consecutive updates before it is reported;
    ``iou_threshold`` minimum IoU of a match; ``score_threshold`` detections below it dropped."""

    max_age: int = 1
    min_hits: int = 3
    iou_threshold: float = 0.3
    score_threshold: float = -np.inf


def tlwh_to_z(box: np.ndarray) -> np.ndarray:
    """tlwh (4,) -> measurement [u, v, s, r]."""
    x, y, w, h = box
    return np.array([x + w / 2.0, y + h / 2.0, w * h, w / h])


def x_to_tlwh(x: np.ndarray) -> np.ndarray:
    """State (7,) -> tlwh (4,); NaN when area or aspect is not positive."""
    s, r = x[2], x[3]
    if not (s > 0 and r > 0):
        return np.full(4, np.nan)
    w = np.sqrt(s * r)
    h = s / w
    return np.array([x[0] - w / 2.0, x[1] - h / 2.0, w, h])


class _Track:
    def __init__(self, track_id: int, box: np.ndarray, score: float) -> None:
        self.id, self.score = track_id, score
        self.x = np.zeros(7)
        self.x[:4] = tlwh_to_z(box)
        self.P = _P0.copy()
        self.time_since_update = 0
        self.hits = 0
        self.hit_streak = 0

    def predict(self) -> np.ndarray:
        if self.x[2] + self.x[6] <= 0:  # keep the area positive
            self.x[6] = 0.0
        self.x = _F @ self.x
        self.P = _F @ self.P @ _F.T + _Q
        if self.time_since_update > 0:
            self.hit_streak = 0
        self.time_since_update += 1
        return x_to_tlwh(self.x)

    def update(self, box: np.ndarray, score: float) -> None:
        y = tlwh_to_z(box) - _H @ self.x
        S = _H @ self.P @ _H.T + _R
        K = np.linalg.solve(S, _H @ self.P).T  # P H^T S^-1 (S symmetric)
        self.x = self.x + K @ y
        self.P = (np.eye(7) - K @ _H) @ self.P
        self.score = score
        self.time_since_update = 0
        self.hits += 1
        self.hit_streak += 1


class Sort:
    """Online SORT tracker; :meth:`step` once per frame with tlwh pixel boxes and detector scores."""

    def __init__(self, params: SortParams | None = None) -> None:
        self.params = params or SortParams()
        self.tracks: list[_Track] = []
        self.frame_count = 0
        self._next_id = 1

    def step(self, boxes: np.ndarray, scores: np.ndarray) -> list[PeerOutput]:
        """Process one frame: ``boxes`` (N, 4) tlwh px, ``scores`` (N,); returns the tracks reported in it."""
        p = self.params
        self.frame_count += 1
        keep = scores >= p.score_threshold
        boxes, scores = boxes[keep], scores[keep]
        predicted = [t.predict() for t in self.tracks]
        ok = [bool(np.isfinite(b).all()) for b in predicted]
        self.tracks = [t for t, good in zip(self.tracks, ok) if good]
        pred = np.array([b for b, good in zip(predicted, ok) if good]).reshape(-1, 4)
        iou = iou_matrix(boxes, pred)
        # maximise total IoU (Hungarian), then reject pairs below the threshold, as in the paper
        matches, unmatched, _ = _hungarian_iou(iou, p.iou_threshold)
        for d, t in matches:
            self.tracks[t].update(boxes[d], float(scores[d]))
        for d in unmatched:
            self.tracks.append(_Track(self._next_id, boxes[d], float(scores[d])))
            self._next_id += 1
        out = [PeerOutput(t.id, x_to_tlwh(t.x), t.score) for t in self.tracks
               if t.time_since_update == 0 and (t.hit_streak >= p.min_hits or self.frame_count <= p.min_hits)]
        self.tracks = [t for t in self.tracks if t.time_since_update <= p.max_age]
        return out


def _hungarian_iou(iou: np.ndarray, threshold: float) -> tuple[list[tuple[int, int]], list[int], list[int]]:
    """Max-IoU assignment of detections (rows) to tracks (cols); matches with IoU < threshold are dropped."""
    n, m = iou.shape
    matches: list[tuple[int, int]] = []
    if n and m:
        rows, cols = linear_sum_assignment(-iou)
        matches = [(int(r), int(c)) for r, c in zip(rows, cols) if iou[r, c] >= threshold]
    md = {d for d, _ in matches}
    mt = {t for _, t in matches}
    return matches, [d for d in range(n) if d not in md], [t for t in range(m) if t not in mt]


def run(frames: Iterable[Frame], params: SortParams | None = None) -> list[list[PeerOutput]]:
    """Track a whole sequence of ``(boxes tlwh, scores)`` frames; one output list per frame."""
    tracker = Sort(params)
    return [tracker.step(b, s) for b, s in frames]


def self_check() -> None:
    """Two boxes moving apart in straight lines keep ids 1 and 2 in every frame; a track whose detection stops
    for a frame survives (max_age 1) but is only reported again after min_hits new consecutive updates."""
    frames = [(np.array([[10.0 + 5 * t, 10, 20, 40], [200.0 - 5 * t, 12, 20, 40]]), np.ones(2)) for t in range(12)]
    outs = run(frames)
    assert all(sorted(o.track_id for o in f) == [1, 2] for f in outs), [[o.track_id for o in f] for f in outs]
    last = {o.track_id: o.box for o in outs[-1]}
    assert abs(last[1][0] - 65.0) < 1.0 and abs(last[2][0] - 145.0) < 1.0, last
    gap = frames[:6] + [(frames[6][0][:1], frames[6][1][:1])] + frames[7:]
    ids = [sorted(o.track_id for o in f) for f in run(gap)]
    assert ids[6:9] == [[1]] * 3 and ids[9:] == [[1, 2]] * 3, ids  # streak 1, 2 after the gap, 3 -> reported
    print("sort self-check ok")


if __name__ == "__main__":
    self_check()
