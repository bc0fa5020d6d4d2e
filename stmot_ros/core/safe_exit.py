"""Eq. 1 at the end of a track: which confirmed tracks left the safe-distance circle this frame, and where.

A confirmed track that neither association pass matched is matched by IoU (at least ``min_iou``) to the
detections the safe-distance circle eliminated this frame, among those within ``exit_gate`` metres of its last
world position inside (a far object overlapping in the image is not the same object). For a matched track the
crossing of the circle (time, odom point and image box) is interpolated linearly between that last position
inside and the detection outside, to where its distance crosses the safe distance.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from stmot_ros.core.association import assign
from stmot_ros.core.calibration import CalibrationError, EgoPose, crossing_fraction
from stmot_ros.core.detection import iou_matrix
from stmot_ros.core.track import Track, TrackExit


def leaving(tracks: Sequence[Track], candidates: np.ndarray, predicted: np.ndarray, outside_boxes: np.ndarray,
            outside_world: np.ndarray, pose: EgoPose, exit_gate: float, min_iou: float,
            safe_distance: float) -> list[tuple[int, TrackExit]]:
    """(index into ``tracks``, exit) of each candidate track that left the circle.

    ``candidates`` (K,) indices of the unmatched confirmed tracks that have a world position and its pose,
    ``predicted`` (K, 4) their predicted tlwh boxes; ``outside_boxes`` (L, 4) tlwh and ``outside_world``
    (L, 2) m the eliminated detections placed on the ground; ``pose`` the frame's ego pose. When the two
    positions have one stamp, or do not bracket the circle (the safe distance changed between them), the
    crossing is taken as the position outside, at the frame's stamp.
    """
    if not len(candidates) or not len(outside_boxes):
        return []
    iou = iou_matrix(predicted, outside_boxes)
    last = np.stack([tracks[i].world_xy for i in candidates])  # type: ignore[misc]
    near = np.hypot(*(last[:, None, :] - outside_world[None, :, :]).transpose(2, 0, 1)) <= exit_gate
    ok = near & (iou >= min_iou)
    res = assign(np.where(ok, iou, -np.inf), min_iou)
    out: list[tuple[int, TrackExit]] = []
    for ti, di in res.matches.tolist():
        i = int(candidates[ti])
        t = tracks[i]
        assert t.world_pose is not None and t.world_xy is not None
        inside_box = t.world_box if t.world_box is not None else t.last_box
        try:
            s = crossing_fraction(t.world_xy, outside_world[di], t.world_pose, pose, safe_distance) \
                if pose.t > t.world_pose.t else 1.0
        except CalibrationError:  # not bracketed: the safe distance changed since the position inside
            s = 1.0
        span = pose.t - t.world_pose.t
        out.append((i, TrackExit(t.track_id, t.world_pose.t + s * span,
                                 t.world_xy + s * (outside_world[di] - t.world_xy),
                                 inside_box + s * (outside_boxes[di] - inside_box), outside_world[di], t.score,
                                 ended_after_s=(1.0 - s) * span)))
    return out
