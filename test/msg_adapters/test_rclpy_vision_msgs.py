"""The vision_msgs that the set-up builds (scripts/build_interfaces.sh) works with rclpy over real DDS.

* A Detection2DArray crosses a process boundary in both directions with every field intact (Fast DDS, localhost
  only, a domain of its own; endpoints are waited for, never slept for).
* The type hashes that the generated type support reports are the official vision_msgs 4.x RIHS01 hashes.
* rosbags' CDR (what the bag tools write) and rclpy's CDR read back in the other library to equal values.

The subprocess side runs :func:`child` of this very module (``python -c``), so both sides build and compare
messages with the same code.
"""
from __future__ import annotations

import array
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from test.msg_adapters.test_typestore import OFFICIAL
from test.ros_env import (DomainClaim, claim_domain, rclpy_context, ros_domain, wait_for_publishers,  # noqa: F401
                          wait_for_subscriptions)

REPO = Path(__file__).resolve().parents[2]
TYPE = "vision_msgs/msg/Detection2DArray"
TIMEOUT = 30.0  # seconds: an upper bound for discovery + delivery on a loaded 2-core machine, never a wait

try:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message, serialize_message
    import vision_msgs.msg as vm
    from vision_msgs.msg import Detection2DArray

    IMPORT_ERROR = ""
except ImportError as exc:  # reported by the `ros` fixture as a failure, not a skip: the set-up provides both
    IMPORT_ERROR = f"{type(exc).__name__}: {exc}"

# One message with every field set to a distinct, exactly representable value; two detections, the first with
# two hypotheses, so that nested sequences are exercised too.
SPEC: dict[str, Any] = {
    "stamp": [1700000123, 456789000],
    "frame_id": "camera_front",
    "detections": [
        {"id": "track-7", "center": [320.5, 240.25], "theta": 0.125, "size": [64.0, 128.5],
         "results": [
             {"class_id": "pedestrian", "score": 0.875, "position": [12.5, -3.25, 0.5],
              "orientation": [0.0, 0.0, 0.25, 0.75], "covariance": [0.5 * i for i in range(36)]},
             {"class_id": "cyclist", "score": 0.0625, "position": [-1.0, 2.0, -4.5],
              "orientation": [0.5, -0.5, 0.5, -0.5], "covariance": [-0.25 * i for i in range(36)]},
         ]},
        {"id": "", "center": [-8.0, 1e-3], "theta": -3.0, "size": [0.5, 1.5e3],
         "results": [
             {"class_id": "car", "score": 1.0, "position": [1e6, 0.0, -2.5],
              "orientation": [1.0, 0.0, 0.0, 0.0], "covariance": [0.0] * 36},
         ]},
    ],
}


def expected_data(spec: dict[str, Any] = SPEC) -> dict[str, Any]:
    """The message of ``spec`` as the nested plain data that :func:`to_data` gives for it."""
    def result(r: dict[str, Any]) -> dict[str, Any]:
        x, y, z = r["position"]
        qx, qy, qz, qw = r["orientation"]
        return {"hypothesis": {"class_id": r["class_id"], "score": r["score"]},
                "pose": {"pose": {"position": {"x": x, "y": y, "z": z},
                                  "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}},
                         "covariance": list(r["covariance"])}}

    def detection(d: dict[str, Any]) -> dict[str, Any]:
        return {"header": {"stamp": {"sec": spec["stamp"][0], "nanosec": spec["stamp"][1]},
                           "frame_id": spec["frame_id"]},
                "results": [result(r) for r in d["results"]],
                "bbox": {"center": {"position": {"x": d["center"][0], "y": d["center"][1]}, "theta": d["theta"]},
                         "size_x": d["size"][0], "size_y": d["size"][1]},
                "id": d["id"]}

    return {"header": {"stamp": {"sec": spec["stamp"][0], "nanosec": spec["stamp"][1]},
                       "frame_id": spec["frame_id"]},
            "detections": [detection(d) for d in spec["detections"]]}


def to_data(msg: Any) -> Any:
    """Nested plain data (dicts, lists, str, int, float) of an rclpy or a rosbags message, field by field."""
    if hasattr(msg, "get_fields_and_field_types"):  # rclpy message
        return {name: to_data(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if dataclasses.is_dataclass(msg):  # rosbags message
        return {f.name: to_data(getattr(msg, f.name)) for f in dataclasses.fields(msg) if f.name != "__msgtype__"}
    if isinstance(msg, (list, tuple, np.ndarray, array.array)):
        return [to_data(x) for x in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def build_rclpy(spec: dict[str, Any] = SPEC) -> Any:
    """The Detection2DArray of ``spec`` as an rclpy message (every detection header = the array's header)."""
    from geometry_msgs.msg import Point, Pose, PoseWithCovariance, Quaternion
    from std_msgs.msg import Header
    from builtin_interfaces.msg import Time

    def header() -> Any:
        return Header(stamp=Time(sec=spec["stamp"][0], nanosec=spec["stamp"][1]), frame_id=spec["frame_id"])

    def result(r: dict[str, Any]) -> Any:
        pose = Pose(position=Point(**dict(zip("xyz", r["position"]))),
                    orientation=Quaternion(**dict(zip("xyzw", r["orientation"]))))
        return vm.ObjectHypothesisWithPose(
            hypothesis=vm.ObjectHypothesis(class_id=r["class_id"], score=r["score"]),
            pose=PoseWithCovariance(pose=pose, covariance=np.array(r["covariance"], dtype=np.float64)))

    def detection(d: dict[str, Any]) -> Any:
        bbox = vm.BoundingBox2D(center=vm.Pose2D(position=vm.Point2D(x=d["center"][0], y=d["center"][1]),
                                                 theta=d["theta"]),
                                size_x=d["size"][0], size_y=d["size"][1])
        return vm.Detection2D(header=header(), results=[result(r) for r in d["results"]], bbox=bbox, id=d["id"])

    return vm.Detection2DArray(header=header(), detections=[detection(d) for d in spec["detections"]])


def build_rosbags(ts: Any, spec: dict[str, Any] = SPEC) -> Any:
    """The same message built from the rosbags typestore's classes."""
    t = ts.types

    def header() -> Any:
        return t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=spec["stamp"][0],
                                                                             nanosec=spec["stamp"][1]),
                                        frame_id=spec["frame_id"])

    def result(r: dict[str, Any]) -> Any:
        pose = t["geometry_msgs/msg/Pose"](position=t["geometry_msgs/msg/Point"](*r["position"]),
                                           orientation=t["geometry_msgs/msg/Quaternion"](*r["orientation"]))
        return t["vision_msgs/msg/ObjectHypothesisWithPose"](
            hypothesis=t["vision_msgs/msg/ObjectHypothesis"](class_id=r["class_id"], score=r["score"]),
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose,
                                                           covariance=np.array(r["covariance"], np.float64)))

    def detection(d: dict[str, Any]) -> Any:
        center = t["vision_msgs/msg/Pose2D"](position=t["vision_msgs/msg/Point2D"](*d["center"]), theta=d["theta"])
        bbox = t["vision_msgs/msg/BoundingBox2D"](center=center, size_x=d["size"][0], size_y=d["size"][1])
        return t["vision_msgs/msg/Detection2D"](header=header(), results=[result(r) for r in d["results"]],
                                                bbox=bbox, id=d["id"])

    return t[TYPE](header=header(), detections=[detection(d) for d in spec["detections"]])


def qos() -> Any:
    """Reliable + transient-local: a sample published once the writer has matched the reader reaches it even
    if the reader's side of the match completes a moment later (the publisher stays up until then)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def ros() -> None:
    if IMPORT_ERROR:
        pytest.fail(f"rclpy / vision_msgs not importable ({IMPORT_ERROR}): run `bash scripts/setup.sh`")


# ---- the other process ----------------------------------------------------------------------------------------

def child() -> int:
    """Entry point of the subprocess: ``publish TOPIC`` or ``echo TOPIC`` (prints the message as JSON)."""
    mode, topic = sys.argv[1], sys.argv[2]
    with rclpy_context(int(os.environ["ROS_DOMAIN_ID"])) as ctx:
        node = rclpy.create_node(f"stmot_test_{mode}", context=ctx)
        if mode == "publish":
            pub = node.create_publisher(Detection2DArray, topic, qos())
            wait_for_subscriptions(pub, 1, node=node, timeout=TIMEOUT)
            pub.publish(build_rclpy())
            print("published", flush=True)
            # Stay alive, publisher matched, until the test has the message and closes our stdin. (Not
            # wait_for_all_acked: Fast DDS acknowledges on its heartbeat period, 3 s, long after delivery.)
            sys.stdin.read()
            return 0
        received: list[Any] = []
        node.create_subscription(Detection2DArray, topic, received.append, qos())
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        deadline = time.monotonic() + TIMEOUT
        while not received and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        if not received:
            print(f"child: no Detection2DArray on {topic} within {TIMEOUT} s", file=sys.stderr)
            return 3
        print(json.dumps(to_data(received[0])), flush=True)
        return 0


def start_child(claim: DomainClaim, mode: str, topic: str) -> subprocess.Popen[str]:
    code = (f"import sys; sys.path.insert(0, {str(REPO)!r}); "
            "from test.msg_adapters.test_rclpy_vision_msgs import child; sys.exit(child())")
    return subprocess.Popen([sys.executable, "-c", code, mode, topic], env=claim.env(), cwd=REPO, text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def finish(proc: subprocess.Popen[str], what: str) -> str:
    """Close the child's stdin, wait for it (bounded) and return its stdout; fail with its stderr otherwise."""
    try:
        out, err = proc.communicate(input="", timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"{what}: child did not finish within {TIMEOUT} s\nstderr:\n{err}")
    if proc.returncode != 0:
        pytest.fail(f"{what}: child exited {proc.returncode}\nstdout:\n{out}\nstderr:\n{err}")
    return out


# ---- tests ----------------------------------------------------------------------------------------------------

def test_build_helpers_agree_with_the_spec(ros: None) -> None:
    from msg_adapters.typestore import typestore

    assert to_data(build_rclpy()) == expected_data()
    assert to_data(build_rosbags(typestore())) == expected_data()


def test_other_process_publishes_and_this_one_receives(ros: None, ros_domain: DomainClaim) -> None:
    topic = "/stmot_test/detections_in"
    with rclpy_context(ros_domain.domain_id) as ctx:
        node = rclpy.create_node("stmot_test_receiver", context=ctx)
        received: list[Any] = []
        sub = node.create_subscription(Detection2DArray, topic, received.append, qos())
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        proc = start_child(ros_domain, "publish", topic)
        try:
            wait_for_publishers(sub, 1, executor=executor, timeout=TIMEOUT)
            deadline = time.monotonic() + TIMEOUT
            while not received and time.monotonic() < deadline and proc.poll() is None:
                executor.spin_once(timeout_sec=0.1)
            executor.spin_once(timeout_sec=0)
        finally:
            out = finish(proc, f"publisher of {topic}")
        assert "published" in out
        assert received, f"no Detection2DArray on {topic} within {TIMEOUT} s"
        msg = received[0]
        assert len(received) == 1
    # the fields one by one (readable failures), then all of them at once
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1700000123, 456789000)
    assert msg.header.frame_id == "camera_front"
    assert [d.id for d in msg.detections] == ["track-7", ""]
    first = msg.detections[0]
    assert first.header.frame_id == "camera_front"
    assert (first.results[0].hypothesis.class_id, first.results[0].hypothesis.score) == ("pedestrian", 0.875)
    p = first.results[0].pose.pose.position
    assert (p.x, p.y, p.z) == (12.5, -3.25, 0.5)
    assert list(first.results[0].pose.covariance) == [0.5 * i for i in range(36)]
    assert (first.bbox.center.position.x, first.bbox.center.position.y, first.bbox.center.theta) == (320.5, 240.25,
                                                                                                       0.125)
    assert (first.bbox.size_x, first.bbox.size_y) == (64.0, 128.5)
    assert to_data(msg) == expected_data()


def test_this_process_publishes_and_the_other_one_receives(ros: None, ros_domain: DomainClaim) -> None:
    topic = "/stmot_test/detections_out"
    proc = start_child(ros_domain, "echo", topic)
    try:
        with rclpy_context(ros_domain.domain_id) as ctx:
            node = rclpy.create_node("stmot_test_sender", context=ctx)
            pub = node.create_publisher(Detection2DArray, topic, qos())
            wait_for_subscriptions(pub, 1, node=node, timeout=TIMEOUT)
            pub.publish(build_rclpy())
            out = finish(proc, f"subscriber of {topic}")  # the publisher stays up until the child has the message
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert json.loads(out) == expected_data()


@pytest.mark.parametrize("name", sorted(OFFICIAL))
def test_generated_type_hash_is_official(ros: None, ros_domain: DomainClaim, name: str) -> None:
    """The hash comes from the compiled type support, as the middleware announces it for a publisher."""
    topic = f"/stmot_test/hash_{name}"
    with rclpy_context(ros_domain.domain_id) as ctx:
        node = rclpy.create_node("stmot_test_hash", context=ctx)
        node.create_publisher(getattr(vm, name), topic, 1)
        deadline = time.monotonic() + TIMEOUT
        while not (infos := node.get_publishers_info_by_topic(topic)) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert infos, f"{topic}: own publisher not in the graph within {TIMEOUT} s"
        assert infos[0].topic_type == f"vision_msgs/msg/{name}"
        assert str(infos[0].topic_type_hash) == OFFICIAL[name]


def test_rosbags_bytes_deserialise_in_rclpy(ros: None) -> None:
    from msg_adapters.typestore import typestore

    ts = typestore()
    raw = ts.serialize_cdr(build_rosbags(ts), TYPE)
    msg = deserialize_message(bytes(raw), Detection2DArray)
    assert to_data(msg) == expected_data()
    assert msg == build_rclpy()


def test_rclpy_bytes_deserialise_in_rosbags(ros: None) -> None:
    from msg_adapters.typestore import typestore

    ts = typestore()
    raw = serialize_message(build_rclpy())
    assert to_data(ts.deserialize_cdr(raw, TYPE)) == expected_data()
    # Same layout, so the same length; the bytes themselves may differ in alignment padding, which Fast CDR leaves
    # uninitialised (seen: garbage after the header's frame_id), so they are not compared.
    assert len(ts.serialize_cdr(build_rosbags(ts), TYPE)) == len(raw)
