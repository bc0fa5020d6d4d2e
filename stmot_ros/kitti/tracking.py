"""Running the tracker over a KITTI sequence: every class at once, KITTI results out.

The detections of :data:`~stmot_ros.kitti.dataset.KITTI_CLASSES` go, labelled with their class, to one
:class:`~stmot_ros.core.multiclass.MultiClassTracker`: each class is tracked by its own tracker (its
``class_overrides`` applied) and ids are unique over the sequence. Frames: KITTI frame k is the tracker's frame
k + 1 (the output lag stage is keyed by it) and is written back as k. There are no images, so the spatial and
temporal features are skipped on every frame (:class:`~stmot_ros.core.tracker.FrameInput`).

With ``calibrate``, every frame carries the camera (P2's fx, fy, cx, cy, the image size, 1.65 m above the
road, no pitch) and the base's ego pose from the poses (:func:`stmot_ros.kitti.geometry.odometry_from_poses`,
stamp k / 10 s), so the tracker places detections on the road, applies the safe distance and compensates the
ego motion; without poses the frames go uncalibrated.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from stmot_ros.core.calibration import CameraModel, EgoPose
from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.fixed_lag import FixedLagOutput
from stmot_ros.core.multiclass import MultiClassTracker
from stmot_ros.core.track import TrackExit, TrackOutput
from stmot_ros.core.tracker import FrameInput
from stmot_ros.kitti.dataset import KITTI_CLASSES, KittiSequence
from stmot_ros.kitti.errors import KittiError
from stmot_ros.kitti.geometry import CAMERA_HEIGHT, odometry_from_poses
from stmot_ros.kitti.results import KittiTracks


def kitti_camera(seq: KittiSequence, camera_height: float = CAMERA_HEIGHT) -> CameraModel:
    """The tracker's camera model of camera 2: P2's intrinsics, the image size, ``camera_height`` m, no pitch."""
    return CameraModel.from_k(seq.intrinsics.ravel(), seq.width, seq.height, camera_height, 0.0)


def kitti_ego_poses(seq: KittiSequence, camera_height: float = CAMERA_HEIGHT) -> list[EgoPose] | None:
    """The base's ego pose at every frame (stamp = frame / frame rate s), or None without poses."""
    if seq.poses is None:
        return None
    odo = odometry_from_poses(seq.poses, seq.frame_rate, camera_height)
    return [EgoPose(float(t), float(x), float(y), float(yaw))
            for t, x, y, yaw in odo.odom_rows().tolist()]


def track_kitti_sequence(seq: KittiSequence, cfg: TrackerConfig, *, classes: tuple[str, ...] = KITTI_CLASSES,
                         calibrate: bool = True, on_frame: Callable[[int], None] | None = None,
                         exits: list[tuple[int, TrackExit]] | None = None) -> KittiTracks:
    """Track every class of ``classes`` over ``seq``; ``on_frame(kitti_frame)`` after each frame; ``exits``, when
    given, gets the (KITTI frame, exit) of each track that left the safe-distance circle.
    KittiError when the sequence has no detections or a class is unknown."""
    if seq.detections is None:
        raise KittiError(f"sequence {seq.name} of {seq.root}: no detections (no det/ folder) to track")
    unknown = [c for c in classes if c not in KITTI_CLASSES]
    if unknown:
        raise KittiError(f"class(es) {', '.join(unknown)}: not one of {', '.join(KITTI_CLASSES)}")
    camera = kitti_camera(seq) if calibrate else None
    poses = kitti_ego_poses(seq) if calibrate else None
    tracker = MultiClassTracker(cfg)
    lagged: FixedLagOutput[int] = FixedLagOutput.for_config(cfg)
    rows: dict[str, list[tuple[float, ...]]] = {c: [] for c in classes}

    def add(due: list[tuple[int, list[TrackOutput]]]) -> None:
        for frame, outputs in due:
            for o in outputs:
                rows[str(o.label)].append((frame, o.track_id, *o.box, o.score))

    for k in seq.frames():
        pose = poses[k] if poses is not None else None
        tracker.step(FrameInput(seq.detections[k].labelled(classes), None, camera if pose else None, pose))
        add(lagged.push(seq.tracker_frame(k), tracker.last_snapshots))
        if exits is not None:
            exits += [(k, e) for e in tracker.exits]
        if on_frame is not None:
            on_frame(k)
    add(lagged.flush())
    return KittiTracks.concat([KittiTracks.from_mot_rows(np.array(r, dtype=np.float64).reshape(-1, 7), c)
                               for c, r in rows.items()])
