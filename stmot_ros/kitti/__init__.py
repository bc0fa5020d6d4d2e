"""KITTI tracking in and out: reading a KITTI tracking folder, writing and reading KITTI tracking results,
scoring them with TrackEval's ``Kitti2DBox``, and turning the camera poses into REP 103 odometry.

Modules (imported on demand; nothing happens at import): :mod:`.dataset` (sequences, labels, calibration,
poses, public detections), :mod:`.results` (result files), :mod:`.evaluate` (TrackEval scoring),
:mod:`.geometry` (camera axes -> vehicle axes, poses -> odometry with velocities), :mod:`.tracking`
(the tracker over a sequence, one per class), :mod:`.errors`.
See ``docs/kitti.md``.
"""
from __future__ import annotations
