"""One frame through the tracker and the output lag, in the node (no ROS imports).

:class:`TrackingPipeline` runs the tracker (:class:`~stmot_ros.core.multiclass.MultiClassTracker`: one tracker
per class id of the detections, ids unique over all; unlabelled detections are of the class_id) on each frame the
assembler hands over, with the camera model and ego pose of its stamp, and passes each frame's tracks on
(``publish``) once the output lag lets it go (:mod:`stmot_ros.core.fixed_lag`: at once when ``output_lag`` is
0, that many frames later otherwise, with the frame's own stamp). When no frame comes for ``flush_timeout`` s
the frames held back go out; a stream that then resumes counts an early flush (those frames had less
look-ahead). A frame without an image (the node runs without images) is tracked without the image features, in
the frame of its detection array's header. The tracks that left the safe-distance circle in a frame go to
``publish_exits`` at once (the track has ended: the output lag has nothing to amend), so with a lag they come
before the held-back frames that still report them. The tracker learns from a frame (its appearance models'
update, :meth:`~stmot_ros.core.tracker.Tracker.learn`) after the frame's tracks are published: in a lockstep
replay, while the next frame is on its way.
"""
from __future__ import annotations

import time
from typing import Any, Callable, NamedTuple, Protocol, Sequence

import numpy as np

from stmot_ros.core.calibration import CameraModel, EgoPose
from stmot_ros.core.config import TrackerConfig
from stmot_ros.core.detection import Detections
from stmot_ros.core.fixed_lag import FixedLagOutput
from stmot_ros.core.multiclass import MultiClassTracker
from stmot_ros.core.track import TrackExit
from stmot_ros.core.tracker import FrameInput
from stmot_ros.node.inputs import DecodedImage, ParsedDetections
from stmot_ros.node.stats import NodeStats


class FrameMeta(NamedTuple):
    """What publishing a frame's tracks needs: its stamp (ns), camera frame id and (debug image only) image."""

    stamp_ns: int
    frame_id: str
    image: np.ndarray | None


class DetectionInputs(Protocol):
    """The tracker's detections of a frame (:class:`stmot_ros.node.inputs.InputReader`)."""

    def tracker_detections(self, parsed: ParsedDetections) -> Detections: ...


class CalibrationInputs(Protocol):
    """The camera model and ego pose at a stamp (:class:`stmot_ros.node.calibration.CalibrationState`)."""

    def inputs(self, stamp_ns: int) -> tuple[CameraModel | None, EgoPose | None]: ...


Publish = Callable[[FrameMeta, Sequence[Any], Callable[[], set[int]]], None]
PublishExits = Callable[[FrameMeta, Sequence[TrackExit]], None]


class TrackingPipeline:
    """The tracker and its output lag; see the module docstring.

    ``publish(frame, outputs, live_ids)`` gets each frame's :class:`~stmot_ros.core.fixed_lag.TrackOutput` list
    and a function giving the ids of the tracks still alive (those not yet reported included)."""

    def __init__(self, config: TrackerConfig, detections: DetectionInputs, calibration: CalibrationInputs,
                 stats: NodeStats, publish: Publish, keep_image: Callable[[], bool],
                 clock: Callable[[], float] = time.monotonic, publish_exits: PublishExits | None = None) -> None:
        """``keep_image()``: whether a frame's image goes on with its tracks (for the debug image); ``clock``:
        monotonic s, for the flush timeout; ``publish_exits(frame, exits)``: a frame's safe-distance exits."""
        self.tracker = MultiClassTracker(config)
        self._lagged: FixedLagOutput[FrameMeta] = FixedLagOutput.for_config(config)
        self._detections, self._calibration, self._stats = detections, calibration, stats
        self._publish, self._keep_image, self._clock = publish, keep_image, clock
        self._publish_exits = publish_exits
        self._last_frame = 0.0  # clock s
        self._flushed = False  # frames were flushed for a pause; counted as early if the stream resumes

    @property
    def config(self) -> TrackerConfig:
        return self.tracker.config

    @property
    def lag(self) -> int:
        """Frames the output is held back."""
        return self._lagged.lag

    def process(self, stamp_ns: int, image: DecodedImage | None, parsed: ParsedDetections) -> None:
        """Track one frame (``image`` None: the node runs without images) and publish what the output lag
        releases. A frame whose image did not decode is dropped (``bad_image``) when the tracker's features need
        the pixels."""
        t0 = time.perf_counter()
        pixels = None if image is None else image.pixels
        cfg = self.tracker.config
        if image is not None and pixels is None and (cfg.spatial or cfg.temporal):
            self._stats.drop("bad_image")
            return
        dets = self._detections.tracker_detections(parsed)
        camera, pose = self._calibration.inputs(stamp_ns)
        self.tracker.step(FrameInput(dets, pixels, camera, pose), learn=False)
        if self._flushed:
            self._stats.early_flushes += 1
            self._flushed = False
        frame_id = parsed.rows.frame_id if image is None else image.frame_id
        frame = FrameMeta(stamp_ns, frame_id, pixels if self._keep_image() else None)
        if self.tracker.exits and self._publish_exits is not None:
            self._publish_exits(frame, self.tracker.exits)
        for done, outputs in self._lagged.push(frame, self.tracker.last_snapshots):
            self._publish(done, outputs, self.live_ids)
        self.tracker.learn()  # after publishing: the tracks do not wait for the appearance models' update
        self._last_frame = self._clock()
        self._stats.processed(1000.0 * (time.perf_counter() - t0 + (0.0 if image is None else image.decode_s)))

    def live_ids(self) -> set[int]:
        """Ids of the tracks alive in the tracker (its snapshots after the last frame: ids unique over the
        classes) or held back by the output lag."""
        return {s.track_id for s in self.tracker.last_snapshots} | self._lagged.pending_ids()

    def confirmed_tracks(self) -> int:
        """Confirmed tracks alive in the tracker after the last frame."""
        return sum(1 for s in self.tracker.last_snapshots if s.confirmed)

    def flush(self) -> None:
        """Publish every frame held back by the output lag."""
        for done, outputs in self._lagged.flush():
            self._publish(done, outputs, self.live_ids)

    def flush_if_idle(self, flush_timeout: float) -> None:
        """Flush when frames are held back and none came for ``flush_timeout`` s."""
        if len(self._lagged) and self._clock() - self._last_frame > flush_timeout:
            self.flush()
            self._flushed = True

    def reconfigure(self, config: TrackerConfig) -> None:
        """Switch the tracker to ``config`` (keeping the tracks where it can); a new output lag publishes the
        frames the old one held back first."""
        if config == self.tracker.config:
            return
        if not self._lagged.follows(config):
            self.flush()
            self._lagged = FixedLagOutput.for_config(config)
        self.tracker.reconfigure(config)

    def reset(self) -> None:
        """The source restarted: publish what is held back, then forget every track."""
        self.flush()
        self.tracker.reset()
