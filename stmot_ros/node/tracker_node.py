"""The rclpy node ``stmot_node``: the tracker's parts wired to topics, timers and parameters.

Subscribes (all names relative, remappable; the defaults are the topics ``stmot convert`` and ``stmot synth``
write): ``camera/image_raw`` (sensor_msgs/Image) and ``<camera/image_raw>/compressed``
(sensor_msgs/CompressedImage: the resolved image topic + ``/compressed``, as image_transport names it, so one
remap moves both). With ``image_transport:=auto`` (default) both, until the first image arrives on one of them,
which is kept; ``raw`` or ``compressed`` subscribe to that one only; with no images (``use_images``, see
:func:`~stmot_ros.node.params.uses_images`) neither, and each detection array is a frame of its own. ``detections``
(vision_msgs/Detection2DArray); ``camera/camera_info`` (sensor_msgs/CameraInfo); ``odom`` (nav_msgs/Odometry);
``/tf_static`` (with ``camera_from_tf``). Publishes: ``tracks`` (vision_msgs/Detection2DArray), ``tracks/markers``
(visualization_msgs/MarkerArray), ``tracks/image`` (sensor_msgs/Image, with ``publish_debug_image``),
``tracks/exits`` (vision_msgs/Detection2DArray, one per track that left the safe-distance circle) and
``/diagnostics`` every ``diagnostics_period``.

The parts, each without DDS:

* :class:`~stmot_ros.node.inputs.InputReader` - images and detections read from their bytes, images decoded,
  the frames that waited too long let go (overload);
* :class:`~stmot_ros.node.calibration.CalibrationState` - camera_info + mount -> camera model, odometry -> poses;
* :class:`~stmot_ros.node.assembler.FrameAssembler` - pairing, the odometry wait, restarts;
* :class:`~stmot_ros.node.tracking.TrackingPipeline` - tracker and output lag;
* :class:`~stmot_ros.node.publisher.TrackPublisher` - tracks, markers and debug image;
* :mod:`~stmot_ros.node.health` and :class:`~stmot_ros.node.qos_check.GraphWatch` - the diagnostics;
* :mod:`~stmot_ros.node.params` - which parameters may change at runtime (the others are read-only).

Callbacks run in one thread (single-threaded executor), so frames are processed in stamp order. The image and
detections callbacks take rclpy's message info with the message, for the time each waited in its queue
(the overload bound). Bad input never stops the node: it is counted, reported in /diagnostics and logged
(throttled). Every accepted runtime parameter change is logged at INFO (old -> new) and counted; every refused
one is counted and logged (throttled). The process around the node (signals, exit codes, help) is
:mod:`stmot_ros.node.node`.
"""
from __future__ import annotations

import time
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from msg_adapters.common import NS_PER_S
from msg_adapters.diagnostics import diagnostic_array
from msg_adapters.factory import RclpyFactory
from msg_adapters.images import COMPRESSED_IMAGE, IMAGE
from msg_adapters.vision import DETECTION_ARRAY
from stmot_ros.errors import ConfigError
from stmot_ros.node import params
from stmot_ros.node.assembler import TIME_JUMP_BACK_NS, FrameAssembler
from stmot_ros.node.calibration import CalibrationState
from stmot_ros.node.health import diagnostic_values, status
from stmot_ros.node.inputs import DecodedImage, InputReader, ParsedDetections, queue_delay_s, received_ns
from stmot_ros.node.layout_check import RawEndpoint, check_raw_endpoints
from stmot_ros.node.publisher import TrackPublisher
from stmot_ros.node.qos_check import GraphWatch, no_publisher_events, no_subscription_events
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog
from stmot_ros.node.tracking import TrackingPipeline

FLUSH_POLL_S = 0.05    # how often the output-lag flush timeout and the frames waiting are looked at (steady clock);
                       # also the longest a stop signal waits to be seen
QOS_CHECK_S = 1.0      # the graph is searched for incompatible peers at most this often (diagnostics)
WAITING_SAY_S = 1.0    # with no input for this long after start-up, the node says what it waits for
WARN_PERIOD_S = 5.0    # a warning of one kind is repeated at most this often
IMAGE_TOPIC = "camera/image_raw"
CAMERA_INFO_TOPIC = "camera/camera_info"


class StmotNode(Node):
    """The tracking node; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("stmot_node", **kwargs)
        self.settings, config = params.declare(self)
        s, log = self.settings, self.get_logger()
        self.use_images = params.uses_images(s, config)  # start-up only: the subscriptions are made once
        from diagnostic_msgs.msg import DiagnosticArray
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image
        from vision_msgs.msg import Detection2DArray
        from visualization_msgs.msg import MarkerArray

        out_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self._graph = GraphWatch(self, self.resolve_topic_name("tracks"), QOS_CHECK_S)
        self._pub_tracks = self._advertise(Detection2DArray, "tracks", out_qos)
        self._pub_markers = self._advertise(MarkerArray, "tracks/markers", out_qos)
        self._pub_image = self._advertise(Image, "tracks/image", qos_profile_sensor_data)
        self._pub_exits = self._advertise(Detection2DArray, "tracks/exits", out_qos)
        self._pub_diag = self._advertise(DiagnosticArray, "/diagnostics", QoSProfile(depth=10))

        self.stats = NodeStats()
        self._factory = RclpyFactory()
        self._warn = warn = ThrottledLog(log, WARN_PERIOD_S)
        self._ready_ns = time.time_ns()  # messages are taken from here on (see start)
        self._busy_end_ns = 0            # wall time the last frame's processing ended (the overload bound)
        self._inputs = InputReader(self.stats, warn, settings=s)
        self._calibration = CalibrationState(s, self.stats, warn, log.info)
        self._publisher = TrackPublisher(s, self._factory, self.stats, lambda: self.get_clock().now().nanoseconds,
                                         lambda: self._calibration.odom_frame, self._pub_tracks.publish,
                                         self._pub_markers.publish, self._pub_image.publish, self._pub_exits.publish)
        self._pipeline = TrackingPipeline(config, self._inputs, self._calibration, self.stats,
                                          self._publisher.publish, lambda: self.settings.publish_debug_image,
                                          publish_exits=self._publisher.publish_exits)
        self._assembler: FrameAssembler[DecodedImage, ParsedDetections] = FrameAssembler(
            s, self._calibration, self.stats, self._process, self._restart, images=self.use_images)

        in_qos = QoSProfile(depth=max(10, s.sync_queue), reliability=ReliabilityPolicy.RELIABLE) if s.reliable \
            else qos_profile_sensor_data
        image_topic = self.resolve_topic_name(IMAGE_TOPIC)
        self._transport: str | None = None if s.image_transport == "auto" else s.image_transport
        self._image_subs: dict[str, Any] = {}
        if self.use_images and s.image_transport in ("auto", "compressed"):
            self._image_subs["compressed"] = self._subscribe(
                CompressedImage, image_topic + "/compressed",
                lambda raw, info: self._on_image(raw, info, "compressed"), in_qos, raw=True)
        if self.use_images and s.image_transport in ("auto", "raw"):
            self._image_subs["raw"] = self._subscribe(Image, image_topic,
                                                      lambda raw, info: self._on_image(raw, info, "raw"),
                                                      in_qos, raw=True)
        self._det_sub = self._subscribe(Detection2DArray, "detections", self._on_detections, in_qos, raw=True)
        self._subscribe(CameraInfo, CAMERA_INFO_TOPIC, self._on_camera_info, in_qos)
        self._subscribe(Odometry, "odom", self._on_odom, in_qos)
        if s.camera_from_tf:
            from tf2_msgs.msg import TFMessage
            latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self._subscribe(TFMessage, "/tf_static", self._on_tf_static, latched)
        raw_endpoints = [RawEndpoint(sub.topic_name, COMPRESSED_IMAGE if kind == "compressed" else IMAGE, True)
                         for kind, sub in self._image_subs.items()]
        raw_endpoints += [RawEndpoint(self._det_sub.topic_name, DETECTION_ARRAY, True),
                          RawEndpoint(self._pub_tracks.topic_name, DETECTION_ARRAY, False),
                          RawEndpoint(self._pub_image.topic_name, IMAGE, False)]
        for ep in check_raw_endpoints(self, raw_endpoints):  # raises LayoutError when a layout differs
            log.warning(f"{ep.topic}: the middleware reports no type hash of {ep.typename}; its layout is unchecked")

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # the waiting line first: with diagnostics_period = WAITING_SAY_S both timers fire in the same pass, in
        # the order they were made, and what the node waits for is then said before what the graph shows
        self._waiting_timer = self.create_timer(WAITING_SAY_S, self._say_waiting, clock=steady)
        self.create_timer(s.diagnostics_period, self._diagnostics, clock=steady)
        self.create_timer(min(FLUSH_POLL_S, max(s.odom_wait / 4, 0.005)), self._on_poll, clock=steady)
        self.add_pre_set_parameters_callback(self._refuse_read_only)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        inputs = f"{self._image_topics()} + {self._det_sub.topic_name}" if self.use_images else \
            f"{self._det_sub.topic_name} without images (use_images {s.use_images})"
        log.info(f"tracking {inputs} -> {self._pub_tracks.topic_name} "
                 f"({'reliable' if s.reliable else 'sensor-data'} QoS, slop {s.sync_slop} s, preset {s.preset}, "
                 f"output lag {config.output_lag} frames)")
        if s.allow_runtime_changes:
            log.warning("allow_runtime_changes is true: any node on the domain may change what is tracked and "
                        "eliminated (every change is logged)")

    def start(self) -> None:
        """The executor begins now: a message received before waited for the start-up, not for frames."""
        self._ready_ns = time.time_ns()

    # The endpoints have no QoS event handlers (each is walked by every executor pass); incompatible peers are
    # looked up in the graph by the diagnostics instead (stmot_ros.node.qos_check).
    def _subscribe(self, msg_type: Any, topic: str, callback: Any, qos: QoSProfile, raw: bool = False) -> Any:
        sub = self.create_subscription(msg_type, topic, callback, qos, raw=raw,
                                       event_callbacks=no_subscription_events())
        self._graph.add(sub.topic_name, qos, subscribes=True)
        return sub

    def _advertise(self, msg_type: Any, topic: str, qos: QoSProfile) -> Any:
        pub = self.create_publisher(msg_type, topic, qos, event_callbacks=no_publisher_events())
        self._graph.add(pub.topic_name, qos, subscribes=False)
        return pub

    def _image_topics(self) -> str:
        """The image topic(s) subscribed, with their transport."""
        return " or ".join(f"{sub.topic_name} ({kind})" for kind, sub in self._image_subs.items())

    # ------------------------------------------------------------------ inputs
    def _on_image(self, raw: bytes, info: Any, kind: str) -> None:
        if self._transport != kind and not self._choose_transport(kind):
            return
        got = self._inputs.image(raw, kind, queue_delay_s(info, self._ready_ns, time.time_ns(), self._busy_end_ns))
        if got is not None:
            self._assembler.add_image(*got)

    def _choose_transport(self, kind: str) -> bool:
        """With ``image_transport:=auto``: keep the transport of the first image (and unsubscribe the other);
        False for an image of the other transport."""
        if self._transport is None:
            self._transport = kind
            for other, sub in list(self._image_subs.items()):
                if other != kind:
                    self._graph.remove_subscription(sub.topic_name)
                    self.destroy_subscription(sub)
                    del self._image_subs[other]
            self.get_logger().info(f"images on {self._image_subs[kind].topic_name} ({kind})")
        return kind == self._transport

    def _on_detections(self, raw: bytes, info: Any) -> None:
        got = self._inputs.detections(raw, queue_delay_s(info, self._ready_ns, time.time_ns(), self._busy_end_ns),
                                      received_ns(info))
        if got is not None:
            self._assembler.add_detections(*got)

    def _process(self, stamp_ns: int, image: DecodedImage | None, detections: ParsedDetections) -> None:
        self._pipeline.process(stamp_ns, image, detections)
        self._busy_end_ns = time.time_ns()  # what was received before waited behind this frame

    def _on_camera_info(self, msg: Any) -> None:
        if self._calibration.camera_info(msg):
            self._assembler.release()  # frames waiting for their first camera_info may go

    def _on_tf_static(self, msg: Any) -> None:
        self._calibration.tf_static(msg)
        self._assembler.release()  # frames waiting for the camera mount may go

    def _on_odom(self, msg: Any) -> None:
        if self._calibration.odometry(msg):
            self._assembler.release()  # frames waiting for odometry after their stamp may go

    # ------------------------------------------------------------------ timers, restarts, parameters
    def _on_poll(self) -> None:
        self._assembler.release()  # frames whose odom_wait is over
        self._pipeline.flush_if_idle(self.settings.flush_timeout)

    def _say_waiting(self) -> None:
        """Once, a second after start-up: what the node still waits for, if nothing came."""
        self._waiting_timer.cancel()
        wanted = [("image", self._image_topics())] if self.use_images else []
        missing = [what for key, what in (*wanted, ("detections", self._det_sub.topic_name))
                   if key not in self.stats.rates]
        if missing:
            self.get_logger().info(f"waiting for input on {' and '.join(missing)}")

    def _restart(self, reason: str, stamp_ns: int) -> None:
        """The source restarted (the frames before it are processed): publish what is held back, start afresh
        (the new stream's odometry, which may have come first, is kept)."""
        self._pipeline.reset()
        self._inputs.reset()
        self._calibration.restart(stamp_ns, TIME_JUMP_BACK_NS / NS_PER_S)
        self._publisher.reset()
        self.stats.resets += 1
        self.get_logger().warning(reason)

    def flush(self) -> None:
        """Publish every frame held back by the output lag."""
        self._pipeline.flush()

    def _refuse_read_only(self, changed: list[Parameter]) -> list[Parameter]:
        """Before rclpy refuses a change of a read-only parameter: count it and say who may not do what."""
        for p in changed:
            if self.has_parameter(p.name) and self.describe_parameter(p.name).read_only:
                self.stats.runtime_changes_refused += 1
                self._warn.warning(f"refused:{p.name}", f"refused a runtime change of {p.name} "
                                   f"({self.get_parameter(p.name).value!r} -> {p.value!r}): read-only while the node "
                                   f"runs{self._how_to_allow(p.name)}")
        return changed

    @staticmethod
    def _how_to_allow(name: str) -> str:
        return "" if name in params.STARTUP_ONLY else " (start the node with allow_runtime_changes:=true to allow)"

    def _on_set_parameters(self, changed: list[Parameter]) -> SetParametersResult:
        try:
            settings, config, tracker_changes = params.apply_changes(self.settings, self._pipeline.config,
                                                                     {p.name: p.value for p in changed})
        except ConfigError as e:
            self.stats.runtime_changes_refused += len(changed)
            self._warn.warning("refused", f"refused a runtime parameter change: {e}")
            return SetParametersResult(successful=False, reason=str(e))
        for p in changed:
            self.stats.runtime_changes += 1
            self.get_logger().info(f"runtime parameter change: {p.name} {self.get_parameter(p.name).value!r} -> "
                                   f"{p.value!r}")
        self.settings = self._assembler.settings = self._calibration.settings = self._publisher.settings = settings
        self._inputs.settings = settings
        if config != self._pipeline.config:
            self._pipeline.reconfigure(config)
            self.get_logger().info(f"tracker reconfigured: {', '.join(tracker_changes)}")
        return SetParametersResult(successful=True)

    def _diagnostics(self) -> None:
        now = time.monotonic()
        graph = self._graph
        graph.check()
        calibration = self._calibration
        values = diagnostic_values(self.stats, self._assembler.counters, now,
                                   live_tracks=self._pipeline.confirmed_tracks(), output_lag=self._pipeline.lag,
                                   waiting_frames=self._assembler.waiting, calibrated=calibration.calibrated,
                                   qos_incompatible=len(graph.qos_lines),
                                   tracks_publishers=len(graph.tracks_publishers),
                                   odom_silent_s=calibration.odometry_silent_s(), use_images=self.use_images)
        level, message = status(values, self.settings, self.stats, graph.qos_lines, graph.duplicate,
                                calibration.missing())
        self._pub_diag.publish(diagnostic_array(self._factory, self.get_clock().now().nanoseconds,
                                                "stmot_ros: tracker", self.get_fully_qualified_name(),
                                                level, message, values))
