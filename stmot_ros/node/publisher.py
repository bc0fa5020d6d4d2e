"""What the node publishes for each frame: tracks, their markers, the debug image (no DDS needed).

:class:`TrackPublisher` turns a frame's track outputs into

* the ``tracks`` message, CDR bytes from :class:`msg_adapters.cdr.Detection2DArrayEncoder` (the image's header,
  ``id`` = track id, ``results[0]`` = (class id, score), the world position in ``results[0].pose`` when
  calibrated), one encoder per (frame id, ``class_id``); the class id of a track is its own (the class of its
  detections), the ``class_id`` parameter for a track of unlabelled detections (or of detections without one
  in an array where others have one);
* ``tracks/markers`` (with ``publish_markers``): a marker per placed track in the odometry frame, and a DELETE
  marker for each track published before that is no longer alive;
* ``tracks/image`` (with ``publish_debug_image``): the image with the tracks drawn (:func:`stmot_ros.draw.draw_tracks`),
  CDR bytes of a bgr8 ``sensor_msgs/Image``;
* ``tracks/exits``, one message per track that left the safe-distance circle (:meth:`TrackPublisher.publish_exits`):
  a Detection2DArray of one detection, stamped with the interpolated crossing time (the stamp of the frame that
  ended the track less ``ended_after_s``), holding the box there, the track's id, class and last score, and the
  crossing point (odometry frame) in ``results[0].pose``;

and hands each to its sink (the node's publishers' ``publish``). It also records each frame's latency: the
node clock (``now_ns``) minus the frame's stamp.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from msg_adapters.cdr import Detection2DArrayEncoder, bgr8_image_cdr
from msg_adapters.common import NS_PER_S
from msg_adapters.factory import MessageFactory
from msg_adapters.markers import track_markers
from stmot_ros.core.track import TrackExit
from stmot_ros.draw import draw_tracks
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.tracking import FrameMeta

MAX_ENCODERS = 16          # encoders kept, one per (frame id, class id): frame ids change rarely
MAX_LATENCY_NS = 60 * NS_PER_S  # a larger lag means that stamps and the node clock are not of one time base


class TrackPublisher:
    """Encodes and hands over a frame's outputs; see the module docstring. ``settings`` is read at each frame."""

    def __init__(self, settings: NodeSettings, factory: MessageFactory, stats: NodeStats, now_ns: Callable[[], int],
                 odom_frame: Callable[[], str], tracks: Callable[[bytes], None], markers: Callable[[Any], None],
                 image: Callable[[bytes], None], exits: Callable[[bytes], None] | None = None) -> None:
        """``factory`` builds the MarkerArray; ``now_ns()``: the node clock (ns); ``odom_frame()``: the frame the
        markers are in; ``tracks``, ``markers``, ``image``, ``exits``: the sinks of the four messages."""
        self.settings = settings
        self._factory, self._stats, self._now_ns, self._odom_frame = factory, stats, now_ns, odom_frame
        self._tracks, self._markers, self._image, self._exits = tracks, markers, image, exits
        self._encoders: dict[tuple[str, str], Detection2DArrayEncoder] = {}
        self._published_ids: set[int] = set()  # tracks with a marker out, to be deleted when they end

    def publish(self, frame: FrameMeta, outputs: Sequence[Any], live_ids: Callable[[], set[int]]) -> None:
        """Publish a frame's outputs (:class:`~stmot_ros.core.fixed_lag.TrackOutput`: ``track_id``, ``box`` tlwh
        px, ``score``, ``world_xy`` m or None, ``label`` class id or None); ``live_ids()`` gives the ids of the
        tracks still alive."""
        stamp_ns, frame_id, image = frame
        lag = self._now_ns() - stamp_ns
        if 0 <= lag < MAX_LATENCY_NS:
            self._stats.latency_ms.add(lag / 1e6)
        s = self.settings
        boxes = np.array([o.box for o in outputs]).reshape(-1, 4)
        labels = [o.label for o in outputs]
        classes = [label or s.class_id for label in labels] if any(labels) else None
        self._tracks(self.encoder(frame_id).encode(stamp_ns, boxes, [o.score for o in outputs],
                                                   [o.track_id for o in outputs],
                                                   positions=[o.world_xy for o in outputs], class_ids=classes))
        if s.publish_markers:
            live = live_ids()
            placed = [(o.track_id, o.world_xy) for o in outputs if o.world_xy is not None]
            ended = sorted(self._published_ids - live)
            if placed or ended:
                self._markers(track_markers(self._factory, stamp_ns, self._odom_frame(), placed, ended))
            self._published_ids = (self._published_ids | {tid for tid, _ in placed}) & live
        if s.publish_debug_image and image is not None:
            drawn = draw_tracks(image, [(o.track_id, o.box) for o in outputs])
            self._image(b"".join(bgr8_image_cdr(stamp_ns, frame_id, drawn)))

    def publish_exits(self, frame: FrameMeta, exits: Sequence[TrackExit]) -> None:
        """One ``tracks/exits`` message per exit (see the module docstring), in the frame's camera frame."""
        if self._exits is None:
            return
        enc = self.encoder(frame.frame_id)
        for e in exits:
            stamp_ns = frame.stamp_ns - round(e.ended_after_s * NS_PER_S)  # exact: the frame's stamp less a span
            self._exits(enc.encode(stamp_ns, np.reshape(e.box, (1, 4)), [e.score], [e.track_id],
                                   positions=[e.world_xy], class_ids=[e.label or self.settings.class_id]))

    def encoder(self, frame_id: str) -> Detection2DArrayEncoder:
        """The tracks encoder of ``frame_id`` and the current ``class_id`` (AdapterError for a string with NUL,
        which the image reader and the parameter check keep from coming here)."""
        key = (frame_id, self.settings.class_id)
        enc = self._encoders.get(key)
        if enc is None:
            if len(self._encoders) >= MAX_ENCODERS:
                self._encoders.clear()
            enc = self._encoders[key] = Detection2DArrayEncoder(*key)
        return enc

    def reset(self) -> None:
        """The source restarted: no marker is out any more."""
        self._published_ids.clear()
