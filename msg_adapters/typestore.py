"""The rosbags typestore of the project: ROS 2 Jazzy's types plus vision_msgs 4.x.

The vision_msgs definitions are the ``.msg`` files of ``interfaces/vision_msgs/msg`` (the same files the set-up
builds into an rclpy interface package), so bags written with this typestore embed schemas whose RIHS01 hashes
equal the official package's (checked in ``test/msg_adapters/test_typestore.py``).
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_typestore, get_types_from_msg
from rosbags.typesys.store import Typestore

VISION_MSGS = ("Point2D", "Pose2D", "BoundingBox2D", "ObjectHypothesis", "ObjectHypothesisWithPose",
               "Detection2D", "Detection2DArray")


def msg_dir() -> Path:
    """The folder holding the vision_msgs ``.msg`` definitions (source tree or installed share/)."""
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "interfaces" / "vision_msgs" / "msg", here / "msg"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError(f"vision_msgs definitions not found beside {here}")


def register_vision_msgs(store: Typestore) -> Typestore:
    """Register the vision_msgs types in ``store`` (no-op for types it already has); returns ``store``."""
    types = {}
    folder = msg_dir()
    for name in VISION_MSGS:
        full = f"vision_msgs/msg/{name}"
        if full not in store.fielddefs:
            types.update(get_types_from_msg((folder / f"{name}.msg").read_text(encoding="utf-8"), full))
    if types:
        store.register(types)
    return store


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """ROS 2 Jazzy types + vision_msgs, built once per process on first use."""
    return register_vision_msgs(get_typestore(Stores.ROS2_JAZZY))
