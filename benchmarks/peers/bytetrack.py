"""ByteTrack association (Zhang et al., "ByteTrack: Multi-Object Tracking by Associating Every Detection Box",
ECCV 2022), written from the paper's Algorithm 1 and implementation details.

Kalman filter as in DeepSORT: state [cx, cy, a, h, vcx, vcy, va, vh] (centre px, aspect w/h, height px),
constant velocity, noise proportional to the box height (position weight 1/20, velocity 1/160). Per frame:
1. split detections into high (score > ``track_thresh``) and low (``low_thresh`` < score <= ``track_thresh``);
2. predict every track (a lost track's height velocity is zeroed);
3. first association: confirmed + lost tracks vs high detections, cost 1 - IoU, matches with cost <=
   ``match_thresh`` (0.8, i.e. IoU >= 0.2); matched lost tracks are re-activated with their old id;
4. second association: the still unmatched *tracked* tracks vs low detections, cost <= ``second_match_thresh``
   (0.5); tracks still unmatched become lost;
5. unconfirmed (one-frame-old) tracks vs the remaining high detections, cost <= ``unconfirmed_match_thresh``
   (0.7); unmatched unconfirmed tracks are deleted;
6. remaining high detections with score >= ``new_track_thresh`` start unconfirmed tracks (confirmed at once in
   the first frame); lost tracks older than ``track_buffer * frame_rate / 30`` frames are deleted; a lost track
   overlapping a tracked one with IoU > 0.85 is a duplicate and the younger of the two is dropped.
Reported: confirmed tracks updated this frame, box = Kalman posterior box (tlwh pixels), score = the detection's.
IoU only (no score fusion, no appearance), no minimum box area, as the paper's MOT17 setting. Scores and all
score thresholds are in detector units; defaults are the paper's values for [0, 1] scores (track_thresh 0.6,
low 0.1, new track = track_thresh + 0.1).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from benchmarks.peers.common import Frame, PeerOutput, assign, iou_matrix

_WP, _WV = 1.0 / 20.0, 1.0 / 160.0
_F = np.eye(8)
_F[:4, 4:] = np.eye(4)
_H = np.eye(4, 8)


@dataclass(frozen=True)
class ByteParams:
    """Score thresholds in detector units; ``*_match_thresh`` are maximum 1 - IoU costs; ``track_buffer`` frames
    at 30 fps a lost track is kept (scaled by ``frame_rate`` / 30)."""

    track_thresh: float = 0.6
    low_thresh: float = 0.1
    new_track_thresh: float = 0.7
    match_thresh: float = 0.8
    second_match_thresh: float = 0.5
    unconfirmed_match_thresh: float = 0.7
    track_buffer: int = 30
    frame_rate: float = 30.0


def _xyah(box: np.ndarray) -> np.ndarray:
    x, y, w, h = box
    return np.array([x + w / 2.0, y + h / 2.0, w / h, h])


class _Track:
    TRACKED, LOST = 0, 1

    def __init__(self, track_id: int, box: np.ndarray, score: float, frame: int, confirmed: bool) -> None:
        z = _xyah(box)
        self.id, self.score, self.start, self.end = track_id, score, frame, frame
        self.mean = np.concatenate([z, np.zeros(4)])
        h = z[3]
        std = np.array([2 * _WP * h, 2 * _WP * h, 1e-2, 2 * _WP * h, 10 * _WV * h, 10 * _WV * h, 1e-5, 10 * _WV * h])
        self.cov = np.diag(std ** 2)
        self.state, self.confirmed = _Track.TRACKED, confirmed

    def predict(self) -> None:
        if self.state != _Track.TRACKED:
            self.mean[7] = 0.0
        h = self.mean[3]
        q = np.array([_WP * h, _WP * h, 1e-2, _WP * h, _WV * h, _WV * h, 1e-5, _WV * h]) ** 2
        self.mean = _F @ self.mean
        self.cov = _F @ self.cov @ _F.T + np.diag(q)

    def update(self, box: np.ndarray, score: float, frame: int) -> None:
        h = self.mean[3]
        r = np.array([_WP * h, _WP * h, 1e-1, _WP * h]) ** 2
        S = _H @ self.cov @ _H.T + np.diag(r)
        K = np.linalg.solve(S, _H @ self.cov).T
        self.mean = self.mean + K @ (_xyah(box) - _H @ self.mean)
        self.cov = self.cov - K @ S @ K.T
        self.score, self.end = score, frame
        self.state, self.confirmed = _Track.TRACKED, True

    @property
    def tlwh(self) -> np.ndarray:
        cx, cy, a, h = self.mean[:4]
        w = a * h
        return np.array([cx - w / 2.0, cy - h / 2.0, w, h])


def _boxes(tracks: list[_Track]) -> np.ndarray:
    return np.array([t.tlwh for t in tracks]).reshape(-1, 4)


class ByteTrack:
    """Online ByteTrack; :meth:`step` once per frame with tlwh pixel boxes and detector scores."""

    def __init__(self, params: ByteParams | None = None) -> None:
        self.params = params or ByteParams()
        self.tracked: list[_Track] = []  # state TRACKED, confirmed or not
        self.lost: list[_Track] = []
        self.frame_count = 0
        self._next_id = 1

    def _match(self, tracks: list[_Track], boxes: np.ndarray, scores: np.ndarray, idx: np.ndarray,
               thresh: float) -> tuple[list[_Track], np.ndarray]:
        """Update ``tracks`` matched to detections ``idx``; returns (unmatched tracks, unmatched det indices)."""
        cost = 1.0 - iou_matrix(_boxes(tracks), boxes[idx])
        matches, ut, ud = assign(cost, thresh)
        for t, d in matches:
            tracks[t].update(boxes[idx[d]], float(scores[idx[d]]), self.frame_count)
        return [tracks[t] for t in ut], idx[ud]

    def step(self, boxes: np.ndarray, scores: np.ndarray) -> list[PeerOutput]:
        """Process one frame: ``boxes`` (N, 4) tlwh px, ``scores`` (N,); returns the tracks reported in it."""
        p = self.params
        self.frame_count += 1
        high = np.flatnonzero(scores > p.track_thresh)
        low = np.flatnonzero((scores > p.low_thresh) & (scores <= p.track_thresh))
        unconfirmed = [t for t in self.tracked if not t.confirmed]
        pool = [t for t in self.tracked if t.confirmed] + self.lost
        for t in pool + unconfirmed:
            t.predict()
        left, high_left = self._match(pool, boxes, scores, high, p.match_thresh)
        left_tracked = [t for t in left if t.state == _Track.TRACKED]
        still_lost = [t for t in left if t.state == _Track.LOST]
        newly_lost, _ = self._match(left_tracked, boxes, scores, low, p.second_match_thresh)
        _, high_left = self._match(unconfirmed, boxes, scores, high_left, p.unconfirmed_match_thresh)
        for t in newly_lost:
            t.state = _Track.LOST
        # tracked now: matched confirmed/lost tracks and matched unconfirmed ones (unmatched unconfirmed die)
        tracked = [t for t in pool + unconfirmed if t.state == _Track.TRACKED and t.end == self.frame_count]
        for d in high_left:
            if scores[d] >= p.new_track_thresh:
                tracked.append(_Track(self._next_id, boxes[d], float(scores[d]), self.frame_count,
                                      confirmed=self.frame_count == 1))
                self._next_id += 1
        max_lost = int(p.frame_rate / 30.0 * p.track_buffer)
        lost = [t for t in newly_lost + still_lost if self.frame_count - t.end <= max_lost]
        self.tracked, self.lost = _remove_duplicates(tracked, lost, self.frame_count)
        return [PeerOutput(t.id, t.tlwh, t.score) for t in self.tracked if t.confirmed]


def _remove_duplicates(tracked: list[_Track], lost: list[_Track], frame: int) -> tuple[list[_Track], list[_Track]]:
    """Drop the younger of each (tracked, lost) pair with IoU > 0.85."""
    iou = iou_matrix(_boxes(tracked), _boxes(lost))
    drop_t, drop_l = set(), set()
    for i, j in zip(*np.nonzero(iou > 0.85)):
        if frame - tracked[i].start > frame - lost[j].start:
            drop_l.add(j)
        else:
            drop_t.add(i)
    return ([t for i, t in enumerate(tracked) if i not in drop_t], [t for j, t in enumerate(lost) if j not in drop_l])


def run(frames: Iterable[Frame], params: ByteParams | None = None) -> list[list[PeerOutput]]:
    """Track a whole sequence of ``(boxes tlwh, scores)`` frames; one output list per frame."""
    tracker = ByteTrack(params)
    return [tracker.step(b, s) for b, s in frames]


def self_check() -> None:
    """Two boxes moving in lines keep their ids; one recovered through a low-score frame and through a
    5-frame gap (lost, then re-activated with its old id)."""
    def frame(t: int) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[10.0 + 4 * t, 10, 20, 40], [300.0 - 4 * t, 12, 20, 40]]), np.array([0.9, 0.8])

    frames = [frame(t) for t in range(20)]
    frames[5] = (frames[5][0], np.array([0.9, 0.3]))       # low score: second association keeps it
    for t in range(10, 15):
        frames[t] = (frames[t][0][:1], frames[t][1][:1])  # second object missing for 5 frames
    outs = run(frames)
    ids = [sorted(o.track_id for o in f) for f in outs]
    assert ids[:10] == [[1, 2]] * 10 and ids[10:15] == [[1]] * 5 and ids[15:] == [[1, 2]] * 5, ids
    print("bytetrack self-check ok")


if __name__ == "__main__":
    self_check()
