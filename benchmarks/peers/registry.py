"""The peers of the benchmarks: how each is run, its defaults and its grid, per data set.

Every score threshold here is in [0, 1]: the benchmarks map the detector's scores first
(:mod:`benchmarks.peers.scores`), the same map for every peer. Grids hold about 25 settings over each peer's
main knobs; their score levels differ by data set (MOT15's mapped ACF scores: median 0.34, 88 % below 0.75;
KITTI's logistic PointRCNN scores: all at least 0.30, median 0.94), everything else is shared. The best setting
per metric is picked on the scored sequences themselves, so a peer's best rows are an optimistic bound for it.
"""
from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from benchmarks.peers import bytetrack, iou_tracker, norfair_peer, sort
from benchmarks.peers.common import Frame, PeerOutput

__all__ = ["Peer", "peers", "label", "best_per_metric", "SCORE_LEVELS"]

Dataset = Literal["mot15", "kitti"]
RunFn = Callable[[list[Frame], dict[str, Any], float], list[list[PeerOutput]]]
SCORE_LEVELS: dict[str, tuple[float, ...]] = {"mot15": (0.1, 0.2, 0.3, 0.4, 0.5),
                                             "kitti": (0.4, 0.5, 0.7, 0.9, 0.98)}
"""Per data set, the five score thresholds (mapped scores) a grid tries for a peer's main score knob."""
BYTE_TRACK_THRESH: dict[str, tuple[float, ...]] = {"mot15": (0.1, 0.2, 0.3, 0.4, 0.5),
                                                  "kitti": (0.4, 0.5, 0.6, 0.7, 0.8)}
"""ByteTrack's ``track_thresh`` levels: below 0.9, since the release starts tracks only at track_thresh + 0.1
and no [0, 1] score reaches 1.0."""


@dataclass(frozen=True)
class Peer:
    """A peer: ``run(frames, settings, frame_rate)`` on mapped scores, its ``defaults``, its ``grid``; ``online``
    False when it decides what to report only after later frames (labelled "offline" in every table)."""

    name: str
    run: RunFn
    defaults: dict[str, Any]
    grid: list[dict[str, Any]] = field(default_factory=list)
    online: bool = True

    @property
    def title(self) -> str:
        """The name as tables print it: "IOU tracker (offline)" for an offline peer."""
        return self.name if self.online else f"{self.name} (offline)"


def _sort(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    s = dict(s)
    if s.get("score_threshold") is None:
        s["score_threshold"] = -np.inf
    return sort.run(frames, sort.SortParams(**s))


def _iou(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    return iou_tracker.run(frames, iou_tracker.IOUParams(**s))


def _byte(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    # the release fixes the new-track threshold at track_thresh + 0.1 (its det_thresh)
    return bytetrack.run(frames, bytetrack.ByteParams(**s, new_track_thresh=s["track_thresh"] + 0.1,
                                                      frame_rate=frame_rate))


def _norfair(frames: list[Frame], s: dict[str, Any], frame_rate: float) -> list[list[PeerOutput]]:
    return norfair_peer.run(frames, norfair_peer.NorfairParams(**s))


def peers(dataset: Dataset, *, with_norfair: bool = True) -> list[Peer]:
    """The peers of ``dataset`` with defaults and grids: MOT15 SORT, IOU tracker (offline), ByteTrack, norfair;
    KITTI the same without the IOU tracker. norfair only when ``with_norfair`` and it is installed."""
    levels = SCORE_LEVELS[dataset]
    sort_grid = [{"score_threshold": st, "max_age": ma, "min_hits": mh, "iou_threshold": it}
                 for st, (ma, mh, it) in itertools.product((None, *levels[:4]),
                                                           [(1, 3, 0.3), (3, 2, 0.2), (5, 1, 0.3), (5, 3, 0.3),
                                                            (3, 1, 0.2)])]
    byte_grid = [{"track_thresh": tt, "match_thresh": mt, "fuse_score": fs, "track_buffer": tb}
                 for tt, (mt, fs, tb) in itertools.product(BYTE_TRACK_THRESH[dataset],
                                                           [(0.9, True, 30), (0.8, True, 30), (0.7, True, 30),
                                                            (0.8, False, 30), (0.9, True, 60)])]
    # one score knob: detections below it are not given to norfair, nor are corners below it used in updates
    norfair_grid = [{"min_score": s, "detection_threshold": s or 0.0, "distance_threshold": d,
                     "hit_counter_max": h}
                    for s, (d, h) in itertools.product((None, *levels), [(0.9, 8), (0.7, 8), (0.7, 4), (0.7, 15)])]
    iou_grid = [{"sigma_l": sl, "sigma_h": sh, "sigma_iou": si, "t_min": tm}
                for (sl, sh), si, tm in itertools.product([(0.0, 0.3), (0.0, 0.5), (0.0, 0.7), (0.1, 0.5),
                                                           (0.2, 0.6)], [0.3, 0.5], [2, 5])]
    byte_defaults: dict[str, Any] = {"track_thresh": 0.6, "match_thresh": 0.9, "fuse_score": True,
                                     "track_buffer": 30}
    if dataset == "mot15":  # the release's MOT17 evaluation drops small and wide boxes (a pedestrian prior)
        byte_defaults |= {"min_box_area": 100.0, "max_aspect": 1.6}
    out = [Peer("SORT", _sort, {"score_threshold": None, "max_age": 1, "min_hits": 3, "iou_threshold": 0.3},
                sort_grid)]
    if dataset == "mot15":
        out.append(Peer("IOU tracker", _iou, {"sigma_l": 0.0, "sigma_h": 0.5, "sigma_iou": 0.5, "t_min": 2},
                        iou_grid, online=False))
    out.append(Peer("ByteTrack", _byte, byte_defaults, byte_grid))
    if with_norfair and norfair_peer.available():
        out.append(Peer("norfair", _norfair, {"detection_threshold": 0.5, "distance_threshold": 0.9,
                                              "hit_counter_max": 8, "pointwise_hit_counter_max": 3},
                        norfair_grid))
    return out


_SHORT = {"score_threshold": "score>=", "iou_threshold": "iou", "max_age": "age", "min_hits": "hits",
          "sigma_l": "σl", "sigma_h": "σh", "sigma_iou": "σiou", "t_min": "tmin", "track_thresh": "high",
          "match_thresh": "match", "fuse_score": "fuse", "track_buffer": "buffer", "min_box_area": "area>",
          "max_aspect": "w/h<=", "detection_threshold": "det>=", "distance_threshold": "dist",
          "hit_counter_max": "hits_max", "pointwise_hit_counter_max": "point_hits", "min_score": "score>="}


def label(settings: dict[str, Any]) -> str:
    """Compact ``key=value`` text of a setting (None shown as ``off``, booleans as on/off)."""
    parts = []
    for k, v in settings.items():
        if v is None or isinstance(v, bool):
            text = "on" if v else "off"
        else:
            text = f"{v:g}" if isinstance(v, float) else str(v)
        key = _SHORT.get(k, k)
        parts.append(f"{key}{'' if key.endswith(('=', '>')) else '='}{text}")
    return " ".join(parts) or "defaults"


def best_per_metric(rows: list[dict[str, Any]], metric: str,
                    scores: Callable[[dict[str, Any]], dict[str, Any]]) -> dict[str, Any]:
    """The row whose ``scores(row)[metric]`` is highest (the first of equals, so grid order breaks ties)."""
    return max(rows, key=lambda r: scores(r)[metric])
