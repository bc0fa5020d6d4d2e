"""Bag playback and recording over ROS 2 (``stmot replay``): what ``ros2 bag play`` / ``ros2 bag record`` do,
for rosbag2 (metadata version 9, MCAP) bags, with rclpy and rosbags; serialized bytes are moved as they are.

* :func:`play` (:mod:`.player`) with :class:`PlayOptions`, returning a :class:`PlayReport`;
* :class:`Recorder` (:mod:`.recorder`), a context manager that records topics into a bag;
* :func:`use_shm_profile` (:mod:`.fastdds`), the Fast DDS profile with a large shared-memory segment;
* :mod:`.cli`: ``add_parser(subparsers)`` and ``run(args)`` for ``stmot replay``.

rclpy is imported only when these names are used.
"""
from __future__ import annotations

from typing import Any

from stmot_ros.replay.errors import ReplayError

__all__ = ["PlayOptions", "PlayReport", "RecordReport", "Recorder", "ReplayError", "play", "shm_profile_path",
           "use_shm_profile"]

_LAZY = {"PlayOptions": "options", "PlayReport": "report", "play": "player", "Recorder": "recorder",
         "RecordReport": "recorder", "use_shm_profile": "fastdds", "shm_profile_path": "fastdds"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"stmot_ros.replay.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'stmot_ros.replay' has no attribute {name!r}")
