"""Several classes: one :class:`~stmot_ros.core.tracker.Tracker` per class id, ids unique over all of them.

A track keeps the class of the detections that started it, and a detection of one class never extends a track
of another: each class's detections go to that class's own tracker, built from
:meth:`TrackerConfig.for_class <stmot_ros.core.config.TrackerConfig.for_class>` (the ``class_overrides`` of its
class applied). A class's tracker is created with the first detection of the class and stepped on every frame
from then on (with no detections when the class has none, so that its tracks age). Unlabelled detections
(``Detections.labels`` None) are one class of their own, ``None``; with only those, the outputs, ids and
snapshots are exactly those of a single :class:`Tracker`.

With ``class_nms_iou`` below 1, detections of different classes overlapping above that IoU are taken for one
object before the split: the lower-scoring one is dropped (a detector with a model per class may report one
cyclist as a cyclist and as a pedestrian). Only detections at or above their class's ``min_confidence`` and
``min_box_height`` take part; the time it takes counts in the ``clean`` stage.

Ids: each (class, tracker id) pair gets the next free id the first time it is seen, in class order and then in
the tracker's order, and keeps it while the track lives.

Every tracker runs the whole frame loop, so with image features on the image work (colour histograms of its own
detections, and the optical flow of the whole image) is done once per class present in the stream; the camera's
motion from the images (``image_motion_compensation``) is estimated once per frame here, with every class's
detections kept out of it, and given to each class's tracker.
"""
from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator

import numpy as np

from stmot_ros.core.calibration import EgoPose
from stmot_ros.core.camera_motion import CameraMotion, ImageMotion
from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.detection import Detections, cross_class_keep, valid_mask
from stmot_ros.core.track import Track, TrackExit, TrackOutput, TrackSnapshot
from stmot_ros.core.tracker import STAGES, FrameInput, Tracker, camera_motion_of

__all__ = ["MultiClassTracker", "split_by_label"]


def split_by_label(dets: Detections) -> dict[str | None, Detections]:
    """``dets`` grouped by class id, in order of first appearance; unlabelled detections as the one group
    ``None``."""
    if dets.labels is None:
        return {None: dets}
    groups: dict[str | None, Detections] = {}
    labels = np.asarray(dets.labels, dtype=object)
    for label in dict.fromkeys(labels.tolist()):
        rows = np.flatnonzero(labels == label)
        groups[label] = dets.select(rows)
    return groups


class MultiClassTracker:
    """The :class:`Tracker` interface over several classes. Not thread-safe; one instance per camera stream."""

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self._trackers: dict[str | None, Tracker] = {}
        # stage time of the trackers a reset dropped, and of the cross-class suppression
        self._spent = {s: 0.0 for s in STAGES}
        self.reset()

    def reset(self) -> None:
        """Forget every class, track and statistic (e.g. when time jumps backwards)."""
        for tracker in self._trackers.values():
            for s in STAGES:
                self._spent[s] += tracker.stage_seconds[s]
        self._trackers = {}
        self._camera_motion = ImageMotion(self.config.image_motion_width)
        self._prev_pose: EgoPose | None = None  # the last frame's ego pose (with a camera model), for the above
        self._ids: dict[tuple[str | None, int], int] = {}
        self._next_id = 1
        self.frame_count = 0
        self.exits: list[TrackExit] = []
        self.last_snapshots: list[TrackSnapshot] = []

    def reconfigure(self, config: TrackerConfig) -> None:
        """Switch every class's tracker to ``config`` (its class's overrides applied); see
        :meth:`Tracker.reconfigure`."""
        if config.image_motion_width != self.config.image_motion_width:
            self._camera_motion = ImageMotion(config.image_motion_width)
        self.config = config
        for label, tracker in self._trackers.items():
            tracker.reconfigure(config.for_class(label))
            self._forget_removed(label, tracker)  # a reset restarts the tracker's own ids at 1

    @property
    def stage_seconds(self) -> dict[str, float]:
        """Wall time per stage (s), summed over the classes' trackers."""
        return {s: self._spent[s] + sum(t.stage_seconds[s] for t in self._trackers.values()) for s in STAGES}

    @property
    def classes(self) -> list[str | None]:
        """The class ids seen so far, in order of first appearance."""
        return list(self._trackers)

    def step(self, frame: FrameInput, learn: bool = True) -> list[TrackOutput]:
        """Process one frame; returns the confirmed tracks associated in it, each with its class id.
        ``learn=False``: see :meth:`Tracker.step`."""
        self.frame_count += 1
        groups = split_by_label(frame.detections)
        for label in groups:
            if label not in self._trackers:
                self._trackers[label] = Tracker(self.config.for_class(label))
        if self.config.class_nms_iou < 1.0 and len(groups) > 1:
            t0 = time.perf_counter()
            groups = self._suppress_across_classes(frame.detections, groups)
            self._spent["clean"] += time.perf_counter() - t0  # part of the detection clean-up
        t0 = time.perf_counter()  # once for every class: one camera
        before = self._prev_pose
        self._prev_pose = frame.ego_pose if frame.camera is not None else None  # as each class's tracker keeps it
        motion = camera_motion_of(self.config, frame, self._camera_motion, before)
        if self.config.image_motion_compensation:  # off, no class's tracker estimates one either (class-wide)
            # given to every class's tracker, None as "no motion": none of them estimates one of its own
            frame = dataclasses.replace(frame, camera_motion=motion or CameraMotion(None))
        self._spent["predict"] += time.perf_counter() - t0
        outputs: list[TrackOutput] = []
        self.exits, self.last_snapshots = [], []
        for label, tracker in self._trackers.items():
            dets = groups.get(label)
            reported = tracker.step(dataclasses.replace(frame, detections=Detections.empty() if dets is None
                                                        else dets), learn)
            self.last_snapshots += [dataclasses.replace(s, track_id=self._id(label, s.track_id), label=label)
                                    for s in tracker.last_snapshots]
            self.exits += [dataclasses.replace(e, track_id=self._id(label, e.track_id), label=label)
                           for e in tracker.exits]
            outputs += [dataclasses.replace(o, track_id=self._id(label, o.track_id), label=label) for o in reported]
            self._forget_removed(label, tracker)
        return outputs

    def learn(self) -> None:
        """Apply the last frame's learning of every class (see :meth:`Tracker.learn`)."""
        for tracker in self._trackers.values():
            tracker.learn()

    def _suppress_across_classes(self, dets: Detections,
                                 groups: dict[str | None, Detections]) -> dict[str | None, Detections]:
        """The groups after cross-class suppression (:func:`~stmot_ros.core.detection.cross_class_keep` at
        ``class_nms_iou``) among the detections that pass their class's ``min_confidence`` and
        ``min_box_height`` (a detection that its class's own NMS drops later still takes part); a class whose
        detections are all dropped has none in this frame."""
        labels = np.asarray(dets.labels, dtype=object)
        configs = [self._trackers[label].config for label in labels.tolist()]
        min_conf = np.array([c.min_confidence for c in configs])
        min_height = np.array([c.min_box_height for c in configs])
        eligible = valid_mask(dets) & (dets.scores >= min_conf) & (dets.boxes[:, 3] >= min_height)
        keep = cross_class_keep(dets.boxes, dets.scores, labels, self.config.class_nms_iou, eligible)
        return groups if keep.all() else split_by_label(dets.select(keep))

    def _forget_removed(self, label: str | None, tracker: Tracker) -> None:
        """Drop the ids of ``label``'s tracks that ``tracker`` no longer has: they are never seen again, and
        a new track that gets the same tracker id gets a new id."""
        alive = {t.track_id for t in tracker.tracks}
        for key in [k for k in self._ids if k[0] == label and k[1] not in alive]:
            del self._ids[key]

    def _id(self, label: str | None, local: int) -> int:
        key = (label, local)
        if key not in self._ids:
            self._ids[key] = self._next_id
            self._next_id += 1
        return self._ids[key]

    @property
    def tracks(self) -> list[Track]:
        """Every class's live tracks (with their trackers' own ids)."""
        return [t for tracker in self._trackers.values() for t in tracker.tracks]

    def live_tracks(self) -> Iterator[Track]:
        """Tracks not yet removed (tentative and confirmed), of every class."""
        return iter(self.tracks)
