"""ByteTrack association (Zhang et al., "ByteTrack: Multi-Object Tracking by Associating Every Detection Box",
ECCV 2022), written from the paper's Algorithm 1 and checked step by step against the authors' release
(``yolox/tracker/byte_tracker.py`` and ``matching.py`` of ifzhang/ByteTrack).

Kalman filter as in DeepSORT: state [cx, cy, a, h, vcx, vcy, va, vh] (centre px, aspect w/h, height px),
constant velocity, noise proportional to the box height (position weight 1/20, velocity 1/160). Per frame:
1. split detections into high (score > ``track_thresh``) and low (``low_thresh`` < score < ``track_thresh``;
   a score equal to ``track_thresh`` is in neither, as in the release);
2. predict every track (a lost track's height velocity is zeroed);
3. first association: confirmed + lost tracks vs high detections, cost 1 - IoU, or with ``fuse_score``
   1 - IoU * score (the release's ``fuse_score``, on unless its ``mot20`` flag is set, so on in its MOT17
   setting); matches with cost <= ``match_thresh``; matched lost tracks are re-activated with their old id;
4. second association: the still unmatched *tracked* tracks vs low detections, cost 1 - IoU (never fused)
   <= ``second_match_thresh`` (0.5); tracks still unmatched become lost;
5. unconfirmed (one-frame-old) tracks vs the remaining high detections, cost as in step 3 (fused with
   ``fuse_score``) <= ``unconfirmed_match_thresh`` (0.7); unmatched unconfirmed tracks are deleted;
6. remaining high detections with score >= ``new_track_thresh`` start unconfirmed tracks (confirmed at once in
   the first frame); lost tracks older than ``track_buffer * frame_rate / 30`` frames are deleted; a lost track
   overlapping a tracked one with IoU > 0.85 is a duplicate and the younger of the two is dropped.
Reported: confirmed tracks updated this frame, box = Kalman posterior box (tlwh pixels), score = the detection's;
boxes of area <= ``min_box_area`` px^2 or with width / height > ``max_aspect`` are left out of the output (not
out of the tracker), as the release's MOT evaluation does (its MOT17 setting: 100 px^2 and 1.6, a pedestrian
prior; both off by default here). No appearance.

Score thresholds are in the units of the scores given; ``fuse_score`` needs scores in [0, 1], so a benchmark
maps its detector's scores first (:mod:`benchmarks.peers.scores`). The defaults are the release's MOT17
evaluation setting (``tools/track.py``): track_thresh 0.6, match_thresh 0.9, track_buffer 30, fuse_score on
(``mot20`` off); low 0.1, new track = track_thresh + 0.1, second 0.5 and unconfirmed 0.7 are fixed there.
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
    """Score thresholds in the units of the scores given; ``*_match_thresh`` are maximum costs (1 - IoU, or
    1 - IoU * score where ``fuse_score`` applies); ``track_buffer`` frames at 30 fps a lost track is kept (scaled
    by ``frame_rate`` / 30); ``min_box_area`` px^2 and ``max_aspect`` (w / h) filter the output only."""

    track_thresh: float = 0.6
    low_thresh: float = 0.1
    new_track_thresh: float = 0.7
    match_thresh: float = 0.9
    fuse_score: bool = True
    second_match_thresh: float = 0.5
    unconfirmed_match_thresh: float = 0.7
    track_buffer: int = 30
    frame_rate: float = 30.0
    min_box_area: float = 0.0
    max_aspect: float = float("inf")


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


def association_cost(iou: np.ndarray, scores: np.ndarray, fuse_score: bool) -> np.ndarray:
    """Cost of (track, detection) pairs from their IoU (tracks x detections): 1 - IoU, or with ``fuse_score``
    1 - IoU * score of the detection (column), as the release's ``matching.fuse_score``."""
    return 1.0 - (iou * scores[None, :] if fuse_score else iou)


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
               thresh: float, fuse: bool) -> tuple[list[_Track], np.ndarray]:
        """Update ``tracks`` matched to detections ``idx`` (cost :func:`association_cost`); returns (unmatched
        tracks, unmatched det indices)."""
        cost = association_cost(iou_matrix(_boxes(tracks), boxes[idx]), scores[idx], fuse)
        matches, ut, ud = assign(cost, thresh)
        for t, d in matches:
            tracks[t].update(boxes[idx[d]], float(scores[idx[d]]), self.frame_count)
        return [tracks[t] for t in ut], idx[ud]

    def step(self, boxes: np.ndarray, scores: np.ndarray) -> list[PeerOutput]:
        """Process one frame: ``boxes`` (N, 4) tlwh px, ``scores`` (N,); returns the tracks reported in it."""
        p = self.params
        self.frame_count += 1
        high = np.flatnonzero(scores > p.track_thresh)
        low = np.flatnonzero((scores > p.low_thresh) & (scores < p.track_thresh))
        unconfirmed = [t for t in self.tracked if not t.confirmed]
        pool = [t for t in self.tracked if t.confirmed] + self.lost
        for t in pool + unconfirmed:
            t.predict()
        left, high_left = self._match(pool, boxes, scores, high, p.match_thresh, p.fuse_score)
        left_tracked = [t for t in left if t.state == _Track.TRACKED]
        still_lost = [t for t in left if t.state == _Track.LOST]
        newly_lost, _ = self._match(left_tracked, boxes, scores, low, p.second_match_thresh, False)
        _, high_left = self._match(unconfirmed, boxes, scores, high_left, p.unconfirmed_match_thresh, p.fuse_score)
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
        out = [PeerOutput(t.id, t.tlwh, t.score) for t in self.tracked if t.confirmed]
        return [o for o in out if o.box[2] * o.box[3] > p.min_box_area and o.box[2] / o.box[3] <= p.max_aspect]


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
