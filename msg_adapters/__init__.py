"""The one place that knows ROS message layouts (rclpy and rosbags objects alike).

Builders take a :class:`~msg_adapters.factory.MessageFactory` (``RosbagsFactory`` for bags, ``RclpyFactory``
for a node) and plain values (stamps in integer ns, boxes as float64 (N, 4) tlwh pixels, images as uint8 BGR);
readers take a message of either flavour and use attribute access only. Adapters never mutate an incoming
message.

* ``factory`` - the two flavours; ``common`` - stamps and headers; ``errors`` - ``AdapterError``.
* ``vision`` - ``Detection2DArray`` <-> rows; ``images`` - ``CompressedImage`` / ``Image``; ``camera`` -
  ``CameraInfo`` and the ``camera_calibration`` YAML layout; ``geometry`` - ``Odometry``, TF, quaternions.
* ``cdr`` - direct CDR encoders of the per-frame messages (the bag converter's hot path), byte-identical to
  rosbags' serializer; ``cdr_reader`` - the node's direct reader of serialized Detection2DArrays.
* ``typestore`` - the rosbags typestore: ROS 2 Jazzy + vision_msgs.
"""
from __future__ import annotations
