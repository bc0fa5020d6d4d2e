"""Topic names, frame ids and offered QoS of the bags the converter writes.

Frames follow REP 103 / REP 105: ``odom`` -> ``base_link`` (x forward, y left, z up) comes from ``/odom``;
``base_link`` -> ``camera`` comes from ``/tf_static``. ``camera`` is an *optical* frame (x right, y down,
z forward), the frame of the images, the camera info and the detections.

Offered QoS recorded in the bag (``ros2 bag play`` offers these again):

* every stream topic: reliable, volatile, keep_last 10. Reliable is chosen over sensor-data (best effort)
  because a reliable publisher serves both reliable and best-effort subscriptions, while a best-effort one
  serves only best-effort ones (a default-QoS subscriber such as ``ros2 topic echo`` or RViz would see
  nothing). Subscribers that want sensor-data QoS still match.
* ``/tf_static``: reliable, transient_local, keep_last 1, as tf2's StaticTransformBroadcaster offers it, so
  late subscribers still get the transform.

Deadline, lifespan and liveliness lease are "infinite" ({sec: 9223372036, nsec: 854775807}, how rosbag2
Jazzy records rmw's infinite duration); liveliness automatic.
"""
from __future__ import annotations

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

IMAGE_COMPRESSED = "/camera/image_raw/compressed"
IMAGE_RAW = "/camera/image_raw"
CAMERA_INFO = "/camera/camera_info"
DETECTIONS = "/detections"
GROUND_TRUTH = "/ground_truth"
ODOM = "/odom"
TF_STATIC = "/tf_static"

FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
FRAME_CAMERA = "camera"

_INFINITE = QosTime(9223372036, 854775807)


def _qos(depth: int, reliability: QosReliability, durability: QosDurability) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, _INFINITE, _INFINITE,
               QosLiveliness.AUTOMATIC, _INFINITE, False)


STREAM_QOS = _qos(10, QosReliability.RELIABLE, QosDurability.VOLATILE)
LATCHED_QOS = _qos(1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)
