"""``stmot node --help`` / ``stmot_node --help``: the node's topics and parameters, printed without ROS.

The text is built from the parameter tables (:data:`stmot_ros.node.params.NODE_SPECS`,
:data:`stmot_ros.core.config.FIELD_SPECS`) and their defaults, so it cannot drift from what the node declares.
Nothing here imports rclpy: printing the help starts no DDS participant.
"""
from __future__ import annotations

import dataclasses
import textwrap

from stmot_ros.core.config import FIELD_SPECS, preset, to_mapping
from stmot_ros.node.params import NODE_SPECS, STARTUP_ONLY, NodeSettings, read_only

WIDTH = 100

USAGE = """\
usage: stmot node [-h] [--ros-args [-p NAME:=VALUE ...] [-r FROM:=TO ...] [--params-file FILE]]
       (ros2 run stmot_ros stmot_node [...] on a ROS install: the same arguments)

The tracking node: pairs each detection array with its image (or, with no images, takes each array as a
frame), tracks each class apart (the core tracker of `stmot track`), and publishes the tracks with their
class. Ends with exit code 0 on SIGINT or SIGTERM; a bad parameter is one line and exit code 2. See
docs/node.md.
"""

TOPICS = [  # (direction, relative name, type, what)
    ("subscribes", "camera/image_raw", "sensor_msgs/Image", "bgr8, rgb8 or mono8 (with use_images)"),
    ("subscribes", "camera/image_raw/compressed", "sensor_msgs/CompressedImage",
     "the image topic + /compressed (image_transport auto: the first to deliver is kept)"),
    ("subscribes", "detections", "vision_msgs/Detection2DArray", "with the image of the same stamp; class = "
     "results[0].hypothesis.class_id"),
    ("subscribes", "camera/camera_info", "sensor_msgs/CameraInfo", "calibration"),
    ("subscribes", "odom", "nav_msgs/Odometry", "ego pose for world placement and the safe distance"),
    ("subscribes", "/tf_static", "tf2_msgs/TFMessage", "camera mount (camera_from_tf)"),
    ("publishes", "tracks", "vision_msgs/Detection2DArray", "id = track id, results[0] = (its class, score)"),
    ("publishes", "tracks/markers", "visualization_msgs/MarkerArray", "in the odom frame (publish_markers)"),
    ("publishes", "tracks/image", "sensor_msgs/Image", "the image with the tracks (publish_debug_image)"),
    ("publishes", "tracks/exits", "vision_msgs/Detection2DArray", "one per track that left the safe distance, "
     "stamped at its crossing (eq. 1)"),
    ("publishes", "/diagnostics", "diagnostic_msgs/DiagnosticArray", "every diagnostics_period"),
]


def _when(name: str) -> str:
    if name in STARTUP_ONLY:
        return "start-up only"
    return "runtime" if not read_only(name, allow_runtime_changes=False) else "allow_runtime_changes"


def _parameter(name: str, default: object, description: str) -> list[str]:
    shown = "''" if default == "" else str(default).lower() if isinstance(default, bool) else str(default)
    head = f"  {name} [{shown}] ({_when(name)})"
    return [head, *textwrap.wrap(description, WIDTH, initial_indent="      ", subsequent_indent="      ")]


def help_text() -> str:
    """The whole help, as printed."""
    lines = [USAGE, "Topics (relative names: a namespace or -r FROM:=TO moves them):"]
    lines += [f"  {d:<10} {name:<28} {kind:<32} {what}" for d, name, kind, what in TOPICS]
    lines += ["", "Parameters (-p NAME:=VALUE or --params-file FILE), each with [its default] and (when a change",
              "is accepted: start-up only; runtime; allow_runtime_changes = at runtime only when the node was",
              "started with allow_runtime_changes:=true):", "", " node:"]
    for name, default in dataclasses.asdict(NodeSettings()).items():
        lines += _parameter(name, default, NODE_SPECS[name].description)
    settings = NodeSettings()
    lines += ["", f" tracker (the '{settings.preset}' preset's values; -p preset:=... starts from another):"]
    for name, default in to_mapping(preset(settings.preset)).items():
        lines += _parameter(name, default, FIELD_SPECS[name].description)
    return "\n".join(lines) + "\n"


def wants_help(argv: list[str]) -> bool:
    """``-h`` or ``--help`` before any ``--ros-args`` (after it, arguments belong to ROS)."""
    head = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return "-h" in head or "--help" in head
