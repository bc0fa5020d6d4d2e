"""Drive a real ``stmot_node`` process over real DDS from the test process (rclpy in its own context)."""
from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from msg_adapters.factory import RclpyFactory
from msg_adapters.images import bgr8_image
from msg_adapters.vision import detection_array, detection_array_rows
from test.ros_env import DomainClaim, rclpy_context, wait_for_publishers, wait_for_subscriptions

NS = 1_000_000_000
H, W = 240, 320


def scene_frame(k: int, rng_seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Frame ``k`` of a tiny scene: two textured boxes moving apart; returns (BGR image, tlwh boxes (2, 4))."""
    rng = np.random.default_rng(rng_seed)
    img = rng.integers(90, 140, size=(H, W, 3)).astype(np.uint8)
    boxes = np.array([[40.0 + 3 * k, 60.0, 24.0, 64.0], [250.0 - 3 * k, 70.0, 24.0, 64.0]])
    for (x, y, w, h), colour in zip(boxes, ((40, 40, 200), (200, 60, 30))):
        img[int(y):int(y + h), int(x):int(x + w)] = colour
    return img, boxes


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """End ``proc`` as Ctrl-C would (SIGINT), killing it when it is still there after ``timeout`` s; its exit
    code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


@contextmanager
def node_process(claim: DomainClaim, ros_args: Sequence[str], log: Path, command: Sequence[str] | None = None,
                 env: dict[str, str] | None = None) -> Iterator[subprocess.Popen]:
    """Start the node (``command``, default ``python -m stmot_ros.node.node``) with ``--ros-args ros_args``
    (nothing when empty), output to ``log``, in ``env`` (default ``claim.env()``; pass one made from it); stops
    it with :func:`stop_process` on exit."""
    cmd = [*(command or [sys.executable, "-m", "stmot_ros.node.node"]),
           *(["--ros-args", *ros_args] if ros_args else [])]
    with open(log, "wb") as out:
        proc = subprocess.Popen(cmd, env=env or claim.env(), stdout=out, stderr=subprocess.STDOUT)
        try:
            yield proc
        finally:
            stop_process(proc)


class Harness:
    """Publishers for image/detections/camera_info/odom and subscribers for tracks and /diagnostics."""

    def __init__(self, context: Any, reliable: bool = True) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import CameraInfo, Image
        from nav_msgs.msg import Odometry
        from vision_msgs.msg import Detection2DArray

        from rclpy.executors import SingleThreadedExecutor

        self.node = Node("stmot_test_harness", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE) if reliable else qos_profile_sensor_data
        self.f = RclpyFactory()
        self.pub_image = self.node.create_publisher(Image, "/camera/image_raw", qos)
        self.pub_dets = self.node.create_publisher(Detection2DArray, "/detections", qos)
        self.pub_info = self.node.create_publisher(CameraInfo, "/camera/camera_info", qos)
        self.pub_odom = self.node.create_publisher(Odometry, "/odom", qos)
        self.tracks: dict[int, Any] = {}
        self.diagnostics: list[Any] = []
        self.node.create_subscription(Detection2DArray, "/tracks", self._on_tracks,
                                      QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)

    def _on_tracks(self, msg: Any) -> None:
        self.tracks[msg.header.stamp.sec * NS + msg.header.stamp.nanosec] = msg

    def wait_ready(self, timeout: float = 20.0, images: bool = True) -> None:
        """Wait until the node's subscriptions (of images too, with ``images``) and its tracks matched."""
        if images:
            wait_for_subscriptions(self.pub_image, executor=self.executor, timeout=timeout)
        wait_for_subscriptions(self.pub_dets, executor=self.executor, timeout=timeout)
        sub = next(s for s in self.node.subscriptions if s.topic_name == "/tracks")
        wait_for_publishers(sub, executor=self.executor, timeout=timeout)

    def publish_frame(self, stamp_ns: int, image: np.ndarray | None, boxes: np.ndarray,
                      scores: Sequence[float] | None = None, class_id: str = "pedestrian") -> None:
        """The image (unless None) and the detections of a frame, every detection of class ``class_id`` (``""``:
        none, the node then publishes its ``class_id`` parameter)."""
        scores = [50.0] * len(boxes) if scores is None else scores
        if image is not None:
            self.pub_image.publish(bgr8_image(self.f, stamp_ns, "camera", image))
        self.pub_dets.publish(detection_array(self.f, stamp_ns, "camera", boxes, scores, class_id=class_id))

    def publish_detections(self, stamp_ns: int, boxes: np.ndarray, class_ids: Sequence[str],
                           scores: Sequence[float] | None = None, frame_id: str = "camera") -> None:
        """A detection array whose detections each have their own class id (the CDR encoder's bytes)."""
        from msg_adapters.cdr import Detection2DArrayEncoder
        scores = [50.0] * len(boxes) if scores is None else scores
        self.pub_dets.publish(Detection2DArrayEncoder(frame_id).encode(stamp_ns, np.asarray(boxes).reshape(-1, 4),
                                                                       scores, class_ids=list(class_ids)))

    def answer_first(self, before_ns: int, tries: int = 20) -> None:
        """Publish empty detection arrays stamped before ``before_ns`` (one a second, stamps rising) until the
        node answers one: a best-effort sample sent just after matching can be lost on a loaded machine, and a
        test whose first frame matters should not start with that loss. An empty frame changes no track."""
        for k in range(tries):
            stamp = before_ns - (tries - k) * 1_000_000
            self.publish_detections(stamp, np.zeros((0, 4)), [])
            try:
                self.spin_until(lambda: stamp in self.tracks, timeout=1.0, what="an answer")
                return
            except TimeoutError:
                continue
        raise TimeoutError(f"the node answered none of {tries} empty detection arrays")

    def spin_until(self, predicate: Any, timeout: float = 15.0, what: str = "condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def track_ids(self, stamp_ns: int) -> list[str]:
        rows = detection_array_rows(self.tracks[stamp_ns])
        return list(rows.ids)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 15.0) -> Any:
        """Call a service of the node under test (waits for it) and return the response."""
        client = self.node.create_client(srv_type, name)
        try:
            self.spin_until(client.service_is_ready, timeout, f"service {name}")
            future = client.call_async(request)
            self.spin_until(future.done, timeout, f"response of {name}")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def get_parameters(self, names: Sequence[str]) -> dict[str, Any]:
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        resp = self.call(GetParameters, "/stmot_node/get_parameters", GetParameters.Request(names=list(names)))
        return {n: parameter_value_to_python(v) for n, v in zip(names, resp.values)}

    def set_parameters(self, values: dict[str, Any]) -> list[Any]:
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return list(self.call(SetParameters, "/stmot_node/set_parameters", req).results)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()


@contextmanager
def harness(claim: DomainClaim, reliable: bool = True) -> Iterator[Harness]:
    with rclpy_context(claim.domain_id) as ctx:
        h = Harness(ctx, reliable)
        try:
            yield h
        finally:
            h.close()
