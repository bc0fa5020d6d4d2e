"""The one place that knows ROS message layouts (rclpy and rosbags objects alike, and CDR bytes).

Builders take a :class:`~msg_adapters.factory.MessageFactory` (``RosbagsFactory`` for bags, ``RclpyFactory``
for a node) and plain values (stamps in integer ns, boxes as float64 (N, 4) tlwh pixels, images as uint8 BGR);
readers take a message of either flavour and use attribute access only. Adapters never mutate an incoming
message.

* ``factory`` - the two flavours; ``common`` - stamps and headers; ``errors`` - ``AdapterError``, ``LayoutError``.
* ``vision`` - ``Detection2DArray`` <-> rows; ``images`` - ``CompressedImage`` / ``Image``; ``camera`` -
  ``CameraInfo`` and the ``camera_calibration`` YAML layout; ``geometry`` - ``Odometry``, TF, quaternions;
  ``markers`` - ``MarkerArray`` of tracks; ``diagnostics`` - ``DiagnosticArray``.
* ``cdr`` - direct CDR encoders of the per-frame messages (what the converter writes and the node publishes as
  tracks and debug image); ``cdr_reader`` - direct readers of the node's inputs (Detection2DArray, Image,
  CompressedImage). Each is the only path of its message in the node; the messages that the factories build and
  the libraries (de)serialize are their test oracles. ``layouts`` - the type hashes of the layouts they assume.
* ``typestore`` - the rosbags typestore: ROS 2 Jazzy + vision_msgs.
"""
from __future__ import annotations
