"""The one place that knows ROS message layouts (rclpy and rosbags objects alike).

Empty for now: the bag and node issues fill it. Adapters never mutate an incoming message.
"""
from __future__ import annotations
