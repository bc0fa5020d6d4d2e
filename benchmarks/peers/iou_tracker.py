"""IOU tracker (Bochinski, Eiselein, Sikora, "High-Speed Tracking-by-Detection Without Using Image
Information", AVSS 2017), written from Algorithm 1 of the paper.

Per frame, detections with score >= ``sigma_l`` are kept. Each active track, in order of creation, takes the
remaining detection with the highest IoU with its last box if that IoU >= ``sigma_iou`` (greedy, no motion
model); a track that gets none is finished. Every unused detection starts a new track. A finished track is
kept only when it is at least ``t_min`` frames long and its best detection score is >= ``sigma_h``.

**Offline finishing rule.** Whether a track is kept is decided when it ends (or at the end of the sequence), so
its boxes can only be reported then: :meth:`IOUTracker.step` returns nothing and :meth:`IOUTracker.finish`
returns the per-frame outputs of the whole sequence. This is how the paper defines the tracker; it is not a
causal/online tracker in that respect (its association is online, its output filtering is not).

Boxes in and out are tlwh pixels; the reported boxes are the detection boxes (no smoothing), the score that of
the detection. ``sigma_l``/``sigma_h`` are in the units of the scores given. Defaults are the values the authors
give for their MOT runs on [0, 1] detector scores (sigma_l 0, sigma_h 0.5, sigma_iou 0.5, t_min 2).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from benchmarks.peers.common import Frame, PeerOutput, iou_matrix


@dataclass(frozen=True)
class IOUParams:
    """``sigma_l`` detection score floor; ``sigma_h`` a kept track needs one detection at least this good;
    ``sigma_iou`` minimum IoU to extend a track; ``t_min`` minimum kept track length in frames."""

    sigma_l: float = 0.0
    sigma_h: float = 0.5
    sigma_iou: float = 0.5
    t_min: int = 2


@dataclass
class _Track:
    start_frame: int
    boxes: list[np.ndarray] = field(default_factory=list)
    scores: list[float] = field(default_factory=list)


class IOUTracker:
    """Greedy IoU linking; call :meth:`step` per frame, then :meth:`finish` for the per-frame outputs."""

    def __init__(self, params: IOUParams | None = None) -> None:
        self.params = params or IOUParams()
        self.active: list[_Track] = []
        self.finished: list[_Track] = []
        self.frame_count = 0

    def _close(self, track: _Track) -> None:
        p = self.params
        if len(track.boxes) >= p.t_min and max(track.scores) >= p.sigma_h:
            self.finished.append(track)

    def step(self, boxes: np.ndarray, scores: np.ndarray) -> None:
        """Process one frame: ``boxes`` (N, 4) tlwh px, ``scores`` (N,) detector units."""
        p = self.params
        self.frame_count += 1
        keep = scores >= p.sigma_l
        boxes, scores = boxes[keep], scores[keep]
        free = np.ones(len(boxes), dtype=bool)
        iou = iou_matrix(np.array([t.boxes[-1] for t in self.active]).reshape(-1, 4), boxes)
        still: list[_Track] = []
        for i, track in enumerate(self.active):
            if free.any():
                row = np.where(free, iou[i], -1.0)
                j = int(np.argmax(row))
                if row[j] >= p.sigma_iou:
                    track.boxes.append(boxes[j])
                    track.scores.append(float(scores[j]))
                    free[j] = False
                    still.append(track)
                    continue
            self._close(track)
        for j in np.flatnonzero(free):
            still.append(_Track(self.frame_count, [boxes[j]], [float(scores[j])]))
        self.active = still

    def finish(self) -> list[list[PeerOutput]]:
        """Close the active tracks and return, per frame 1..frame_count, the outputs of the kept tracks."""
        for track in self.active:
            self._close(track)
        self.active = []
        out: list[list[PeerOutput]] = [[] for _ in range(self.frame_count)]
        for tid, track in enumerate(sorted(self.finished, key=lambda t: t.start_frame), start=1):
            for k, (box, score) in enumerate(zip(track.boxes, track.scores)):
                out[track.start_frame - 1 + k].append(PeerOutput(tid, box, score))
        return out


def run(frames: Iterable[Frame], params: IOUParams | None = None) -> list[list[PeerOutput]]:
    """Track a whole sequence of ``(boxes tlwh, scores)`` frames; one output list per frame."""
    tracker = IOUTracker(params)
    for b, s in frames:
        tracker.step(b, s)
    return tracker.finish()


def self_check() -> None:
    """Two boxes moving in lines keep their ids; a one-frame low-score track and a 1-frame blip are dropped."""
    frames = [(np.array([[10.0 + 3 * t, 10, 20, 40], [200.0 - 3 * t, 12, 20, 40]]), np.array([0.9, 0.6]))
              for t in range(8)]
    frames[3] = (np.vstack([frames[3][0], [[400.0, 300, 20, 40]]]), np.array([0.9, 0.6, 0.95]))  # 1-frame blip
    frames[5] = (np.vstack([frames[5][0], [[500.0, 300, 20, 40]]]), np.array([0.9, 0.6, 0.3]))
    frames[6] = (np.vstack([frames[6][0], [[500.0, 300, 20, 40]]]), np.array([0.9, 0.6, 0.3]))  # low-score pair
    outs = run(frames)
    assert all(sorted((o.track_id, round(float(o.box[1]))) for o in f) == [(1, 10), (2, 12)] for f in outs), outs
    print("iou_tracker self-check ok")


if __name__ == "__main__":
    self_check()
