"""The tracker core: numpy, scipy and OpenCV only; never imports rclpy or any ROS message package."""
from __future__ import annotations
