"""``stmot_node``: a thin rclpy node around the core tracker.

Subscribes (all names relative, remappable; the defaults are the topics ``stmot convert`` and ``stmot synth``
write): ``camera/image_raw`` (sensor_msgs/Image) and ``<camera/image_raw>/compressed``
(sensor_msgs/CompressedImage: the resolved image topic + ``/compressed``, as image_transport names it, so one
remap moves both). With ``image_transport:=auto`` (default) both, until the first image arrives on one of them,
which is kept; ``raw`` or ``compressed`` subscribe to that one only. ``detections``
(vision_msgs/Detection2DArray); ``camera/camera_info`` (sensor_msgs/CameraInfo); ``odom`` (nav_msgs/Odometry).
Publishes: ``tracks`` (vision_msgs/Detection2DArray, the image's header; ``id`` = track id; world position in
  ``results[0].pose`` when calibrated), ``tracks/markers`` (visualization_msgs/MarkerArray, odom frame),
  ``tracks/image`` (sensor_msgs/Image, only with ``publish_debug_image``) and ``/diagnostics`` at
  ``diagnostics_period``.

With ``output_lag`` > 0 the tracks of a frame are published ``output_lag`` frames later, with the frame's own
header (:mod:`stmot_ros.core.fixed_lag`); when no frame arrives for ``flush_timeout`` s the frames held back are
published (counted as ``early_flushes`` when the stream then resumes: those frames had less look-ahead).

Each detection array is paired with the image of the same stamp (or within ``sync_slop``) by
:class:`~stmot_ros.node.sync.StampSynchronizer`; odometry goes into a bounded pose buffer and the ego pose at
the image stamp is interpolated (paper eq. 1); a frame waits up to ``odom_wait`` s for the odometry sample
after its stamp, so that the pose is interpolated between the two samples around it, not extrapolated, and the
first frames wait as long for the first camera_info and odometry (once in vain, frames no longer wait for them).
Frames are processed in stamp order in the subscription callbacks (single-threaded executor); images and
detections are read from their serialized bytes (:mod:`msg_adapters.cdr_reader`), images decoded on arrival.
Message layouts are handled by ``msg_adapters`` only. Bad input never stops the node: it is counted, reported in
/diagnostics and logged (throttled).
"""
from __future__ import annotations

import dataclasses
import gc
import os
import sys
import time
from collections import deque
from typing import Any, Callable, NamedTuple, Sequence, TypeVar

import cv2
import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from msg_adapters.camera import camera_info_calibration
from msg_adapters.cdr import Detection2DArrayEncoder
from msg_adapters.cdr_reader import compressed_image_from_cdr, detection_rows_from_cdr, image_from_cdr
from msg_adapters.common import header_ns
from msg_adapters.diagnostics import diagnostic_array
from msg_adapters.errors import AdapterError
from msg_adapters.factory import RclpyFactory
from msg_adapters.geometry import camera_mount, odometry_pose
from msg_adapters.images import bgr8_image, compressed_image_to_bgr, image_to_bgr
from msg_adapters.markers import track_markers
from msg_adapters.vision import DetectionRows, track_array
from stmot_ros.core.calibration import CameraModel, CalibrationError, EgoPose, PoseBuffer
from stmot_ros.core.config import TrackerConfig, to_mapping
from stmot_ros.core.detection import Detections
from stmot_ros.core.fixed_lag import FixedLagOutput
from stmot_ros.core.tracker import FrameInput, Tracker
from stmot_ros.errors import ConfigError, StmotError
from stmot_ros.node import params
from stmot_ros.node.qos_check import (Endpoint, incompatible_peers, publisher_names, no_publisher_events,
                                      no_subscription_events)
from stmot_ros.node.stats import NodeStats
from stmot_ros.runtime import prefault_heap, reuse_large_buffers, single_threaded_blas
from stmot_ros.node.sync import StampSynchronizer

T = TypeVar("T")
NS = 1_000_000_000
TIME_JUMP_BACK_NS = NS // 2   # a stamp this much older than the last frame means the source restarted (bag loop)
RESTART_GRACE_S = 1.0         # after a restart, newer stamps from before it are stragglers for this long
FLUSH_POLL_S = 0.05           # how often the output-lag flush timeout is checked (steady clock)
QOS_CHECK_S = 1.0             # the graph is searched for incompatible peers at most this often (diagnostics)
WAITING_SAY_S = 1.0           # with no input for this long after start-up, the node says what it waits for
IMAGE_TOPIC = "camera/image_raw"
CAMERA_INFO_TOPIC = "camera/camera_info"


class _Image(NamedTuple):
    """An image as decoded on arrival: its camera frame id, BGR pixels (None when it did not decode) and the
    decoding's duration (s, counted in the frame's processing time)."""

    frame_id: str
    pixels: np.ndarray | None
    decode_s: float


class _Frame(NamedTuple):
    """What publishing a frame's tracks needs: its stamp (ns), camera frame id and (debug image only) image."""

    stamp_ns: int
    frame_id: str
    image: np.ndarray | None


class StmotNode(Node):
    """The tracking node; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("stmot_node", **kwargs)
        self.settings, config = params.declare(self)
        self.tracker = Tracker(config)
        self._lagged: FixedLagOutput[_Frame] = FixedLagOutput.for_config(config)
        self._last_frame_wall = 0.0
        self._flushed = False  # frames were flushed for a pause; counted as early if the stream resumes
        self.stats = NodeStats()
        self._factory = RclpyFactory()
        self._sync: StampSynchronizer[Any, Any] = StampSynchronizer(int(self.settings.sync_slop * NS),
                                                                    self.settings.sync_queue)
        self._poses = PoseBuffer(maxlen=4096)
        self._odom_frame = "odom"
        self._calibration: Any = None
        self._camera: CameraModel | None = None
        self._camera_frame = "camera"
        self._mount: tuple[float, float, float, float] | None = None  # (x, y, height, pitch) from /tf_static
        self._last_frame_ns: int | None = None
        self._published_ids: set[int] = set()
        self._encoders: dict[tuple[str, str], Detection2DArrayEncoder] = {}
        self._waiting: deque[tuple[int, _Image, Any, float]] = deque()  # paired frames waiting for calibration inputs
        self._warned: dict[str, float] = {}
        self._restart: tuple[int, float] | None = None  # (newest stamp since a restart, wall-time deadline)
        self._first_wait_over = False  # a frame waited odom_wait in vain for the first camera_info or odometry
        self._endpoints: list[Endpoint] = []
        self._qos_logged: set[str] = set()
        self._qos_lines: list[str] = []
        self._qos_checked = -float("inf")  # monotonic s
        self._tracks_publishers: list[str] = []  # nodes publishing the tracks topic, as last seen in the graph
        self._duplicate: str | None = None  # the line naming them when there are several
        self.add_on_set_parameters_callback(self._on_set_parameters)

        s = self.settings
        in_qos = QoSProfile(depth=max(10, s.sync_queue), reliability=ReliabilityPolicy.RELIABLE) if s.reliable \
            else qos_profile_sensor_data
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image
        from nav_msgs.msg import Odometry
        from vision_msgs.msg import Detection2DArray
        from visualization_msgs.msg import MarkerArray
        from diagnostic_msgs.msg import DiagnosticArray
        image_topic = self.resolve_topic_name(IMAGE_TOPIC)
        # raw: the bytes, read by msg_adapters.cdr_reader (rclpy's Python objects of a Detection2DArray cost ~0.4 ms
        # per frame, a tenth of a 640x480 frame's processing, for four floats and a score per detection; those of
        # an Image copy its pixels twice, 1.4 ms for 1920x1080)
        self._transport: str | None = None if s.image_transport == "auto" else s.image_transport
        self._image_subs: dict[str, Any] = {}
        if s.image_transport in ("auto", "compressed"):
            self._image_subs["compressed"] = self._subscribe(
                CompressedImage, image_topic + "/compressed", lambda raw: self._on_image(raw, "compressed"), in_qos,
                raw=True)
        if s.image_transport in ("auto", "raw"):
            self._image_subs["raw"] = self._subscribe(Image, image_topic, lambda raw: self._on_image(raw, "raw"),
                                                      in_qos, raw=True)
        self._det_sub = self._subscribe(Detection2DArray, "detections", self._on_detections, in_qos, raw=True)
        self._subscribe(CameraInfo, CAMERA_INFO_TOPIC, self._on_camera_info, in_qos)
        self._subscribe(Odometry, "odom", self._on_odom, in_qos)
        if s.camera_from_tf:
            from rclpy.qos import DurabilityPolicy
            from tf2_msgs.msg import TFMessage
            latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._subscribe(TFMessage, "/tf_static", self._on_tf_static, latched)
        out_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self._pub_tracks = self._advertise(Detection2DArray, "tracks", out_qos)
        self._pub_markers = self._advertise(MarkerArray, "tracks/markers", out_qos)
        self._pub_image = self._advertise(Image, "tracks/image", qos_profile_sensor_data)
        self._pub_diag = self._advertise(DiagnosticArray, "/diagnostics", QoSProfile(depth=10))
        self._diag_timer = self.create_timer(s.diagnostics_period, self._diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._flush_timer = self.create_timer(min(FLUSH_POLL_S, max(s.odom_wait / 4, 0.005)), self._flush_if_idle,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._waiting_timer = self.create_timer(WAITING_SAY_S, self._say_waiting,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"tracking {self._image_topics()} + {self.resolve_topic_name('detections')} -> "
            f"{self._pub_tracks.topic_name} ({'reliable' if s.reliable else 'sensor-data'} QoS, slop {s.sync_slop} s, "
            f"preset {s.preset}, output lag {self.tracker.config.output_lag} frames)")

    def _image_topics(self) -> str:
        """The image topic(s) subscribed, with their transport."""
        return " or ".join(f"{sub.topic_name} ({kind})" for kind, sub in self._image_subs.items())

    def _say_waiting(self) -> None:
        """Once, a second after start-up: what the node still waits for, if nothing came."""
        self._waiting_timer.cancel()
        missing = [what for key, what in (("image", self._image_topics()),
                                          ("detections", self._det_sub.topic_name))
                   if key not in self.stats.rates]
        if missing:
            self.get_logger().info(f"waiting for input on {' and '.join(missing)}")

    def _choose_transport(self, kind: str) -> bool:
        """With ``image_transport:=auto``: keep the transport of the first image (and unsubscribe the other);
        False for an image of the other transport."""
        if self._transport is None:
            self._transport = kind
            for other, sub in list(self._image_subs.items()):
                if other != kind:
                    topic = sub.topic_name
                    self.destroy_subscription(sub)
                    del self._image_subs[other]
                    self._endpoints = [e for e in self._endpoints if e.topic != topic or not e.subscribes]
            self.get_logger().info(f"images on {self._image_subs[kind].topic_name} ({kind})")
        return kind == self._transport

    # The endpoints have no QoS event handlers (60 us of every executor pass); incompatible peers are looked up
    # in the graph by the diagnostics instead (stmot_ros.node.qos_check).
    def _subscribe(self, msg_type: Any, topic: str, callback: Any, qos: QoSProfile, raw: bool = False) -> Any:
        sub = self.create_subscription(msg_type, topic, callback, qos, raw=raw,
                                       event_callbacks=no_subscription_events())
        self._endpoints.append(Endpoint(sub.topic_name, qos, subscribes=True))
        return sub

    def _advertise(self, msg_type: Any, topic: str, qos: QoSProfile) -> Any:
        pub = self.create_publisher(msg_type, topic, qos, event_callbacks=no_publisher_events())
        self._endpoints.append(Endpoint(pub.topic_name, qos, subscribes=False))
        return pub

    # ------------------------------------------------------------------ inputs
    def _read(self, topic: str, read: Callable[[Any], T], msg: Any, drop: str, what: str) -> T | None:
        """Count ``msg`` on ``topic`` and read it; None when AdapterError rejects it (counted as dropped
        ``drop``, WARN "``what`` rejected: ...", throttled)."""
        self.stats.tick(topic, time.monotonic())
        try:
            return read(msg)
        except AdapterError as e:
            self.stats.drop(drop)
            self._warn(drop, f"{what} rejected: {e}")
            return None

    def _on_image(self, raw: bytes, kind: str) -> None:
        t0 = time.perf_counter()
        if self._transport != kind and not self._choose_transport(kind):
            return
        msg = self._read("image", compressed_image_from_cdr if kind == "compressed" else image_from_cdr, raw,
                         "bad_image", "image message")
        if msg is None:
            return
        # decoded now, not when paired: upstream, the detector is still busy with this image, and the decoding
        # overlaps with it (and the message's bytes are let go at once)
        pixels = self._decode(msg, kind)
        self._offer(msg.stamp_ns, _Image(msg.frame_id, pixels, time.perf_counter() - t0), is_image=True)
        self._take_waiting_detections()

    def _take_waiting_detections(self) -> None:
        """Handle the detection arrays that came in while the image was decoded now, as the executor would take
        them (``Subscription.handle.take_message``) but without another pass of it (~0.07 ms per frame)."""
        sub = self._det_sub
        while True:
            try:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
            except InvalidHandle:  # destroyed: the node is shutting down
                return
            if taken is None:
                return
            self._on_detections(taken[0])

    def _on_detections(self, raw: bytes) -> None:
        rows = self._read("detections", detection_rows_from_cdr, raw, "bad_detections", "detections message")
        if rows is not None:
            self._offer(rows[0].stamp_ns, rows, is_image=False)

    def _offer(self, stamp: int, msg: Any, is_image: bool) -> None:
        if self._last_frame_ns is not None and stamp < self._last_frame_ns - TIME_JUMP_BACK_NS:
            self._reset(f"time went backwards ({(self._last_frame_ns - stamp) / NS:.2f} s): the source restarted "
                        "(a looped bag?); tracker reset", stamp)
        elif self._restart is not None:
            newest, until = self._restart
            if time.monotonic() > until:
                self._restart = None
            elif stamp > newest + TIME_JUMP_BACK_NS:
                self.stats.drop("stale_after_reset")  # a straggler of the stream before the restart
                return
            else:
                self._restart = (max(newest, stamp), until)
        pairs = self._sync.add_image(stamp, msg) if is_image else self._sync.add_detections(stamp, msg)
        deadline = time.monotonic() + self.settings.odom_wait
        for stamp_ns, image, det_rows in pairs:
            self._waiting.append((stamp_ns, image, det_rows, deadline))
        self._release()

    def _release(self, force: bool = False) -> None:
        """Process the paired frames in stamp order, each once the odometry has reached its stamp (so that eq. 1
        interpolates), its ``odom_wait`` is over, or calibration cannot apply anyway."""
        while self._waiting:
            stamp_ns, image, det_rows, deadline = self._waiting[0]
            if not force and len(self._waiting) <= self.settings.sync_queue and self._needs_inputs(stamp_ns):
                if time.monotonic() < deadline:
                    return
                if self._missing_first_inputs():  # they did not come in time: the next frames do not wait for them
                    self._first_wait_over = True
                    self.stats.first_inputs_timeouts += 1
                else:
                    self.stats.odom_timeouts += 1
            self._waiting.popleft()
            self._process(stamp_ns, image, det_rows)

    def _missing_first_inputs(self) -> bool:
        """No camera_info or no odometry has come yet."""
        return self._calibration is None or self._poses.span is None

    def _needs_inputs(self, stamp_ns: int) -> bool:
        """Whether a frame should wait for its calibration inputs: the first camera_info and odometry (until one
        wait for them has run out: a stream without them does not wait again), or the odometry after its stamp."""
        if not (self.settings.calibrate and self.settings.odom_wait > 0):
            return False
        if self._missing_first_inputs():
            return not self._first_wait_over
        span = self._poses.span
        return self._camera is not None and span is not None and span[1] < stamp_ns / NS

    def _on_camera_info(self, msg: Any) -> None:
        calib = self._read("camera_info", camera_info_calibration, msg, "bad_camera_info", "camera_info")
        if calib is None:
            return
        self._camera_frame = str(msg.header.frame_id) or self._camera_frame
        if calib != self._calibration:
            self._calibration = calib
            self._camera = self._camera_model(calib)
        if self._waiting:
            self._release()

    def _on_tf_static(self, msg: Any) -> None:
        mount = camera_mount(msg, self._camera_frame)
        if mount is None:
            return
        parent, x, y, z, pitch = mount
        if (x, y, z, pitch) != self._mount:
            self._mount = (x, y, z, pitch)
            self.get_logger().info(f"camera mount from /tf_static ({parent} -> {self._camera_frame}): "
                                   f"height {z:.3f} m, pitch {pitch:.4f} rad, offset ({x:.2f}, {y:.2f}) m")
            if self._calibration is not None:
                self._camera = self._camera_model(self._calibration)

    def _camera_model(self, calib: Any) -> CameraModel | None:
        fx, _, cx, _, fy, cy, *_ = calib.k
        s = self.settings
        x, y, height, pitch = self._mount if (self._mount and s.camera_from_tf) else \
            (0.0, 0.0, s.camera_height, s.camera_pitch)
        try:
            return CameraModel(fx, fy, cx, cy, calib.width, calib.height, height, pitch, x, y)
        except StmotError as e:
            self._warn("camera_model", f"camera model invalid, calibration off: {e}")
            return None

    def _on_odom(self, msg: Any) -> None:
        self.stats.tick("odom", time.monotonic())
        try:
            x, y, yaw = odometry_pose(msg)
            pose = EgoPose(header_ns(msg) / NS, x, y, yaw)
            if not self._poses.add(pose):
                self._poses.clear()
                self._poses.add(pose)
                self._warn("odom_back", "odometry time went backwards: pose buffer cleared")
        except (AdapterError, CalibrationError, ValueError) as e:
            self.stats.drop("bad_odom")
            self._warn("odom", f"odometry rejected: {e}")
            return
        self._odom_frame = str(msg.header.frame_id) or "odom"
        if self._waiting:
            self._release()

    # ------------------------------------------------------------------ one frame
    def _process(self, stamp_ns: int, decoded: _Image, det_rows: tuple[DetectionRows, int]) -> None:
        t0 = time.perf_counter()
        self._last_frame_ns = stamp_ns
        image = decoded.pixels
        if image is None and (self.tracker.config.spatial or self.tracker.config.temporal):
            self.stats.drop("bad_image")
            return
        dets = self._detections(det_rows)
        camera, pose = self._calibration_inputs(stamp_ns)
        self.tracker.step(FrameInput(dets, image, camera, pose))
        if self._flushed:
            self.stats.early_flushes += 1
            self._flushed = False
        frame = _Frame(stamp_ns, decoded.frame_id,
                       image if self.settings.publish_debug_image else None)
        for done, outputs in self._lagged.push(frame, self.tracker.last_snapshots):
            self._publish(done, outputs)
        self._last_frame_wall = time.monotonic()
        self.stats.frames += 1
        self.stats.processing_ms.add(1000.0 * (time.perf_counter() - t0 + decoded.decode_s))

    def _decode(self, msg: Any, kind: str) -> np.ndarray | None:
        try:
            if kind == "compressed":
                return compressed_image_to_bgr(msg)
            return image_to_bgr(msg, copy=False)  # bgr8: a view of the subscription's bytes, which the node owns
        except AdapterError as e:
            self._warn("image", f"image skipped: {e}")
            return None

    def _detections(self, parsed: tuple[DetectionRows, int]) -> Detections:
        rows, bad = parsed
        if bad:
            self.stats.drop("bad_boxes", bad)
            self._warn("boxes", f"{bad} detection(s) with non-finite or non-positive boxes dropped")
        return Detections(rows.boxes, rows.scores)

    def _calibration_inputs(self, stamp_ns: int) -> tuple[CameraModel | None, EgoPose | None]:
        if not self.settings.calibrate:
            return None, None
        if self._camera is None:
            self._warn("no_camera_info", "no camera_info received: world placement and safe distance are off")
            return None, None
        if not len(self._poses):
            self._warn("no_odom", "no odometry received: world placement and safe distance are off")
            return None, None
        t = stamp_ns / NS
        try:
            pose = self._poses.at(t, max_extrapolation=self.settings.max_odom_gap, extrapolate="hold")
        except CalibrationError as e:
            self.stats.drop("odom_gap")
            self._warn("odom_gap", f"no ego pose at {t:.3f} s: {e}")
            return None, None
        return self._camera, pose

    # ------------------------------------------------------------------ outputs
    def _flush_if_idle(self) -> None:
        if self._waiting:
            self._release()
        if len(self._lagged) and time.monotonic() - self._last_frame_wall > self.settings.flush_timeout:
            self.flush()
            self._flushed = True

    def flush(self) -> None:
        """Publish every frame held back by the output lag."""
        for done, outputs in self._lagged.flush():
            self._publish(done, outputs)

    def _tracks_cdr(self, stamp_ns: int, frame_id: str, boxes: np.ndarray, scores: list[float], ids: list[int],
                    positions: list[Any]) -> bytes | Any:
        """The tracks message, serialized by the direct encoder (a tenth of the cost of building it in Python);
        the built message when the encoder cannot take the frame or class id."""
        key = (frame_id, self.settings.class_id)
        try:
            enc = self._encoders.get(key)
            if enc is None:
                if len(self._encoders) > 16:  # frame ids change rarely: keep a few
                    self._encoders.clear()
                enc = self._encoders[key] = Detection2DArrayEncoder(*key)
            return enc.encode(stamp_ns, boxes, scores, ids, positions=positions)
        except AdapterError:
            return track_array(self._factory, stamp_ns, frame_id, boxes, scores, ids, self.settings.class_id,
                               positions)

    def _publish(self, frame: _Frame, outputs: Sequence[Any]) -> None:
        stamp_ns, frame_id, image = frame
        lag = self.get_clock().now().nanoseconds - stamp_ns
        if 0 <= lag < 60 * NS:  # only meaningful when stamps and the node clock share a time base
            self.stats.latency_ms.add(lag / 1e6)
        f = self._factory
        boxes = np.array([o.box for o in outputs]).reshape(-1, 4)
        scores = [o.score for o in outputs]
        ids = [o.track_id for o in outputs]
        positions = [o.world_xy for o in outputs]
        self._pub_tracks.publish(self._tracks_cdr(stamp_ns, frame_id, boxes, scores, ids, positions))
        if self.settings.publish_markers:
            live = {t.track_id for t in self.tracker.live_tracks()} | self._lagged.pending_ids()
            placed = [(o.track_id, o.world_xy) for o in outputs if o.world_xy is not None]
            ended = sorted(self._published_ids - live)
            if placed or ended:
                self._pub_markers.publish(track_markers(f, stamp_ns, self._odom_frame, placed, ended))
            self._published_ids = (self._published_ids | {tid for tid, _ in placed}) & live
        if self.settings.publish_debug_image and image is not None:
            self._pub_image.publish(bgr8_image(f, stamp_ns, frame_id, annotate(image, outputs)))

    # ------------------------------------------------------------------ parameters, diagnostics
    def _on_set_parameters(self, changed: list[Any]) -> SetParametersResult:
        try:
            node_changes, tracker_changes = params.split_changes({p.name: p.value for p in changed})
            settings = params.node_settings({**dataclasses.asdict(self.settings), **node_changes})
            config = self.tracker.config.replace(**tracker_changes) if tracker_changes else self.tracker.config
        except ConfigError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self.settings = settings
        self._sync.slop_ns = int(settings.sync_slop * NS)
        if self._calibration is not None:
            self._camera = self._camera_model(self._calibration)
        if config != self.tracker.config:
            if not self._lagged.follows(config):
                self.flush()
                self._lagged = FixedLagOutput.for_config(config)
            self.tracker.reconfigure(config)
            self.get_logger().info(f"tracker reconfigured: {', '.join(sorted(tracker_changes))}")
        return SetParametersResult(successful=True)

    def _diagnostics(self) -> None:
        now = time.monotonic()
        st, sc = self.stats, self._sync.counters
        values: dict[str, object] = {f"rate_{k}_hz": m.rate(now) for k, m in sorted(st.rates.items())}
        values.update(frames=st.frames, live_tracks=sum(1 for t in self.tracker.live_tracks() if t.is_confirmed),
                      processing_p50_ms=st.processing_ms.p(50), processing_p99_ms=st.processing_ms.p(99),
                      latency_p50_ms=st.latency_ms.p(50), latency_p99_ms=st.latency_ms.p(99),
                      unpaired_images=sc.unpaired_images, unpaired_detections=sc.unpaired_detections,
                      late=sc.late, overflow=sc.overflow, resets=st.resets,
                      output_lag_frames=self._lagged.lag, early_flushes=st.early_flushes,
                      odom_wait_timeouts=st.odom_timeouts, first_inputs_wait_timeouts=st.first_inputs_timeouts,
                      waiting_frames=len(self._waiting),
                      calibrated=self._camera is not None and len(self._poses) > 0)
        values.update({f"dropped_{k}": v for k, v in sorted(st.dropped.items())})
        if now - self._qos_checked >= QOS_CHECK_S:
            self._qos_checked, self._qos_lines = now, incompatible_peers(self, self._endpoints)
            self._tracks_publishers = publisher_names(self, self._pub_tracks.topic_name)
            self._duplicate = None if len(self._tracks_publishers) < 2 else (
                f"{self._pub_tracks.topic_name} has {len(self._tracks_publishers)} publishers "
                f"({', '.join(self._tracks_publishers)}): is the node running twice on ROS_DOMAIN_ID "
                f"{self.context.get_domain_id()}? Its subscribers get every frame's tracks more than once")
            if self._duplicate is not None and self._duplicate not in self._qos_logged:
                self._qos_logged.add(self._duplicate)
                self.get_logger().error(self._duplicate)
            for line in self._qos_lines:
                if line not in self._qos_logged:
                    self._qos_logged.add(line)
                    self.get_logger().warning(line + ": nothing flows between them")
        qos = self._qos_lines
        values["qos_incompatible"] = len(qos)
        values["tracks_publishers"] = len(self._tracks_publishers)
        level, message = self._health(values)
        if qos:  # first, as the likely cause of what else is wrong
            message = "; ".join(qos) + ("" if level == "OK" else f"; {message}")
            level = "ERROR" if level == "ERROR" else "WARN"
        if self._duplicate is not None:
            message, level = self._duplicate + ("" if level == "OK" else f"; {message}"), "ERROR"
        self._pub_diag.publish(diagnostic_array(self._factory, self.get_clock().now().nanoseconds,
                                                "stmot_ros: tracker", self.get_fully_qualified_name(),
                                                level, message, values))

    def _health(self, v: dict[str, object]) -> tuple[str, str]:
        rates = {k: float(x) for k, x in v.items() if k.startswith("rate_")}  # type: ignore[arg-type]
        if not any(rates.values()):
            return "WARN" if self.stats.frames else "OK", "no input" if self.stats.frames else "waiting for input"
        if rates.get("rate_image_hz", 0.0) > 0 and not rates.get("rate_detections_hz"):
            return "ERROR", "images arrive but no detections: check the detections topic"
        if rates.get("rate_detections_hz", 0.0) > 0 and not rates.get("rate_image_hz"):
            return "ERROR", "detections arrive but no images: check the image topic and image_transport"
        problems = []
        p99 = float(v["processing_p99_ms"])  # type: ignore[arg-type]
        if p99 > self.settings.max_processing_ms:
            problems.append(f"processing p99 {p99:.1f} ms > {self.settings.max_processing_ms} ms")
        unpaired = int(v["unpaired_images"]) + int(v["unpaired_detections"])  # type: ignore[call-overload]
        if unpaired:
            problems.append(f"{unpaired} unpaired message(s): stamps of image and detections differ "
                            "(raise sync_slop?)")
        if not v["calibrated"] and self.settings.calibrate:
            problems.append("calibration off (no camera_info or odometry)")
        return ("WARN", "; ".join(problems)) if problems else ("OK", "tracking")

    def _reset(self, reason: str, restart_stamp: int) -> None:
        self._restart = (restart_stamp, time.monotonic() + RESTART_GRACE_S)
        self._release(force=True)  # the frames waiting and held back belong to the stream before the restart
        self.flush()
        self.tracker.reset()
        self._sync.reset()
        self._poses.clear()
        self._published_ids.clear()
        self._last_frame_ns = None
        self.stats.resets += 1
        self.get_logger().warning(reason)

    def _warn(self, key: str, text: str, period: float = 5.0) -> None:
        now = time.monotonic()
        if now - self._warned.get(key, -1e9) >= period:
            self._warned[key] = now
            self.get_logger().warning(text)


def annotate(image: np.ndarray, outputs: Sequence[Any]) -> np.ndarray:
    """A copy of ``image`` with each track's box and id drawn (OpenCV)."""
    out = image.copy()
    for o in outputs:
        x, y, w, h = (int(round(v)) for v in o.box)
        colour = tuple(int(c) for c in np.random.default_rng(o.track_id).integers(64, 256, 3))
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, 2)
        cv2.putText(out, str(o.track_id), (x, max(12, y - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.6, colour, 2)
    return out


def default_dds_profile() -> None:
    """Use the shipped Fast DDS profile (large shared-memory segment) unless the user chose one."""
    from stmot_ros.replay.fastdds import use_shm_profile
    try:
        use_shm_profile()
    except StmotError as e:  # an installed copy without the profile: Fast DDS defaults, said once
        print(f"stmot_node: warning: {e}; using the Fast DDS defaults", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``stmot_node`` / ``stmot node``: ROS arguments (``--ros-args ...``) are passed on."""
    default_dds_profile()
    single_threaded_blas()
    heap_reused = reuse_large_buffers()
    args = list(sys.argv if argv is None else ["stmot_node", *argv])
    rclpy.init(args=args)
    node: StmotNode | None = None
    try:
        node = StmotNode()
        if heap_reused and node.settings.prefault_mb:
            seconds = prefault_heap(node.settings.prefault_mb << 20)
            node.get_logger().debug(f"prefaulted {node.settings.prefault_mb} MB of heap in {seconds:.2f} s")
        # everything made at start-up (modules, message classes, the node) lives as long as the process: keep it out
        # of the cyclic collector, whose full passes over it stalled frames by 20-70 ms (benchmarks/node_latency.py)
        gc.collect()
        gc.freeze()
        rclpy.spin(node)
    except ConfigError as e:
        print(f"stmot_node: error: {e}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if rclpy.ok():  # a clean stop: publish what the output lag still holds
                node.flush()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
