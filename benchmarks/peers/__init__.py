"""Peer trackers for side-by-side benchmarks (``benchmarks/peers.py`` on MOT15, ``benchmarks/peers_kitti.py`` on
KITTI).

Every peer consumes per-frame detections ``(boxes (N, 4) float64 tlwh pixels, scores (N,))`` and produces
per-frame lists of :class:`~benchmarks.peers.common.PeerOutput` ``(track_id, box (4,) tlwh, score)``. Score
thresholds are in the units of the scores given; no normalisation happens inside a peer: the benchmarks map the
detector's scores to [0, 1] first, the same map for every peer (:mod:`.scores`).

* :mod:`.sort`         -- SORT (Bewley et al., ICIP 2016), re-implemented
* :mod:`.iou_tracker`  -- IOU tracker (Bochinski et al., AVSS 2017), re-implemented; **offline** (it decides
  whether to keep a track when the track ends, see its docstring)
* :mod:`.bytetrack`    -- ByteTrack association (Zhang et al., ECCV 2022), re-implemented, with the release's
  score fusion
* :mod:`.norfair_peer` -- norfair (Tryolabs), its own PyPI package run as its MOTChallenge demo runs it
* :mod:`.registry`     -- how each peer is run, its defaults and its grid per data set
* :mod:`.scores`       -- the score maps to [0, 1]

The re-implementations follow the published algorithms and were checked against the authors' releases; none
of their code is copied. Run ``python -m benchmarks.peers.<name>`` (from the repo root) for each module's tiny
self-check.
"""
from __future__ import annotations
