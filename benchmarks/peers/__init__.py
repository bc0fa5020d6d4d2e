"""Re-implementations of well-known online trackers, written from their papers, for side-by-side benchmarks.

Every peer consumes per-frame detections ``(boxes (N, 4) float64 tlwh pixels, scores (N,) detector units)`` and
produces per-frame lists of :class:`~benchmarks.peers.common.PeerOutput` ``(track_id, box (4,) tlwh, score)``.
Score thresholds are in the detector's units (no normalisation happens inside a peer).

* :mod:`.sort`        -- SORT (Bewley et al., ICIP 2016)
* :mod:`.iou_tracker` -- IOU tracker (Bochinski et al., AVSS 2017); offline finishing rule, see its docstring
* :mod:`.bytetrack`   -- ByteTrack association (Zhang et al., ECCV 2022)

None of this code is copied from the authors' repositories; it follows the published algorithms.
Run ``python -m benchmarks.peers.<name>`` (from the repo root) for each module's tiny self-check.
"""
from __future__ import annotations
