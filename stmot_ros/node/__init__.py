"""The ROS 2 node stmot_node (rclpy): subscriptions, parameters, time synchronisation and QoS checks."""
from __future__ import annotations
