"""Small rosbag2 (v9, MCAP) bags for the replay tests, written with rosbags and the project typestore.

:func:`make_bag` writes ``frames`` frames at ``hz``: per frame a ``sensor_msgs/msg/Image`` on
``/camera/image_raw`` (small bgr8, content unique per frame) and a ``vision_msgs/msg/Detection2DArray`` on
``/detections`` with the same header stamp, logged 1 ms after the image; plus one ``/tf_static`` message at
the start. Its type is ``geometry_msgs/msg/TransformStamped`` by default, a stand-in for
``tf2_msgs/msg/TFMessage``, which the venv's ROS wheels do not provide (the player treats ``/tf_static`` by its
name, whatever the type); ``tf_type="tf2_msgs/msg/TFMessage"`` writes the real thing. Log times equal header
stamps (the detections' + 1 ms). The image topic is recorded as a best-effort camera (keep last 5), the others
reliable; ``/tf_static`` transient local.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_types_from_msg

from msg_adapters.typestore import typestore

IMAGE, DETS, TF_STATIC = "/camera/image_raw", "/detections", "/tf_static"
T0 = 1_700_000_000_000_000_000  # ns: first frame's stamp
_INF = QosTime(9223372036, 854775807)


def qos(reliable: bool = True, transient: bool = False, depth: int = 10) -> Qos:
    """A rosbag2-style offered QoS profile."""
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient else QosDurability.VOLATILE, _INF, _INF,
               QosLiveliness.AUTOMATIC, _INF, False)


@dataclass
class BagInfo:
    path: Path
    frames: int
    hz: float
    stamps: list[tuple[int, int]]           # header stamps of the frames
    payloads: dict[str, list[bytes]]        # serialized messages per topic, in log order


def _header(ts, ns: int, frame_id: str):
    Time, Header = ts.types["builtin_interfaces/msg/Time"], ts.types["std_msgs/msg/Header"]
    return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame_id)


def image(ts, ns: int, k: int, height: int, width: int):
    data = ((np.arange(height * width * 3, dtype=np.uint32) + 7 * k) % 251).astype(np.uint8)
    return ts.types["sensor_msgs/msg/Image"](
        header=_header(ts, ns, "camera"), height=height, width=width, encoding="bgr8", is_bigendian=0,
        step=width * 3, data=data)


def detections(ts, ns: int, k: int):
    V = {n: ts.types[f"vision_msgs/msg/{n}"] for n in
         ("Point2D", "Pose2D", "BoundingBox2D", "ObjectHypothesis", "ObjectHypothesisWithPose", "Detection2D",
          "Detection2DArray")}
    G = {n: ts.types[f"geometry_msgs/msg/{n}"] for n in ("Point", "Quaternion", "Pose", "PoseWithCovariance")}
    pose = G["PoseWithCovariance"](pose=G["Pose"](position=G["Point"](x=0.0, y=0.0, z=0.0),
                                                  orientation=G["Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                                   covariance=np.zeros(36, dtype=np.float64))
    hyp = V["ObjectHypothesisWithPose"](hypothesis=V["ObjectHypothesis"](class_id="pedestrian", score=0.5 + k / 100),
                                        pose=pose)
    det = V["Detection2D"](
        header=_header(ts, ns, "camera"), results=[hyp],
        bbox=V["BoundingBox2D"](center=V["Pose2D"](position=V["Point2D"](x=10.0 + k, y=20.0), theta=0.0),
                                size_x=5.0, size_y=12.0), id=f"d{k}")
    return V["Detection2DArray"](header=_header(ts, ns, "camera"), detections=[det])


TF_STAND_IN = "geometry_msgs/msg/TransformStamped"


def tf_static(ts, ns: int, msgtype: str = TF_STAND_IN):
    G = {n: ts.types[f"geometry_msgs/msg/{n}"] for n in ("Transform", "TransformStamped", "Vector3", "Quaternion")}
    tr = G["TransformStamped"](header=_header(ts, ns, "base_link"), child_frame_id="camera",
                               transform=G["Transform"](translation=G["Vector3"](x=1.5, y=0.0, z=1.2),
                                                        rotation=G["Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))
    return tr if msgtype == TF_STAND_IN else ts.types["tf2_msgs/msg/TFMessage"](transforms=[tr])


def make_bag(path: Path, *, frames: int = 30, hz: float = 25.0, height: int = 24, width: int = 32,
             with_tf_static: bool = True, image_topic: str = IMAGE, tf_type: str = TF_STAND_IN) -> BagInfo:
    """Write the bag described in the module doc at ``path`` (a new folder); returns what it holds."""
    ts = typestore()
    period = int(round(1e9 / hz))
    stamps, payloads = [], {image_topic: [], DETS: [], TF_STATIC: []}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c_img = w.add_connection(image_topic, "sensor_msgs/msg/Image", typestore=ts,
                                 offered_qos_profiles=[qos(reliable=False, depth=5)])
        c_det = w.add_connection(DETS, "vision_msgs/msg/Detection2DArray", typestore=ts,
                                 offered_qos_profiles=[qos()])
        if with_tf_static:
            c_tf = w.add_connection(TF_STATIC, tf_type, typestore=ts,
                                    offered_qos_profiles=[qos(transient=True, depth=1)])
            raw = ts.serialize_cdr(tf_static(ts, T0, tf_type), tf_type)
            w.write(c_tf, T0, raw)
            payloads[TF_STATIC].append(bytes(raw))
        for k in range(frames):
            ns = T0 + k * period
            stamps.append((ns // 10**9, ns % 10**9))
            raw = ts.serialize_cdr(image(ts, ns, k, height, width), "sensor_msgs/msg/Image")
            w.write(c_img, ns, raw)
            payloads[image_topic].append(bytes(raw))
            raw = ts.serialize_cdr(detections(ts, ns, k), "vision_msgs/msg/Detection2DArray")
            w.write(c_det, ns + 1_000_000, raw)
            payloads[DETS].append(bytes(raw))
    if not with_tf_static:
        del payloads[TF_STATIC]
    return BagInfo(path, frames, hz, stamps, payloads)


def make_unknown_type_bag(path: Path) -> Path:
    """A bag with ``/thing`` of a type that no installed Python package provides (``stmot_nope/msg/Thing``) and
    ``/chatter`` (``std_msgs/msg/String``), one message each."""
    types = get_types_from_msg("int32 value", "stmot_nope/msg/Thing")
    from rosbags.typesys import Stores, get_typestore

    own = get_typestore(Stores.ROS2_JAZZY)
    own.register(types)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/thing", "stmot_nope/msg/Thing", typestore=own, offered_qos_profiles=[qos()])
        w.write(c, T0, own.serialize_cdr(own.types["stmot_nope/msg/Thing"](value=3), "stmot_nope/msg/Thing"))
        c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=own, offered_qos_profiles=[qos()])
        w.write(c, T0 + 1, own.serialize_cdr(own.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    return path
