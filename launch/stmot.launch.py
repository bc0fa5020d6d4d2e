"""Launch stmot_node on a full ROS 2 install: ``ros2 launch stmot_ros stmot.launch.py [arg:=value ...]``.

    ros2 launch stmot_ros stmot.launch.py image:=/front/image_raw camera_info:=/front/camera_info \
        detections:=/front/detections odom:=/vehicle/odom preset:=vehicle

The node itself does not need launch (there is none on the PyPI wheels); this file only wires topics and the
parameter file for a vehicle stack. The defaults are the node's own topic names, which are those that
``stmot convert`` and ``stmot synth`` write.
"""
from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("stmot_ros")
    args = {
        "params_file": os.path.join(share, "config", "stmot.yaml"),
        "image": "/camera/image_raw",       # the compressed transport follows as <image>/compressed
        "detections": "/detections",
        "camera_info": "/camera/camera_info",
        "odom": "/odom",
        "tracks": "/tracks",
        "image_transport": "auto",
        "preset": "default",
        "use_sim_time": "false",
    }
    return LaunchDescription([
        *[DeclareLaunchArgument(k, default_value=v) for k, v in args.items()],
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE", os.path.join(share, "config", "fastdds_shm.xml")),
        Node(
            package="stmot_ros",
            executable="stmot_node",
            name="stmot_node",
            output="screen",
            parameters=[LaunchConfiguration("params_file"),
                        {"image_transport": LaunchConfiguration("image_transport"),
                         "preset": LaunchConfiguration("preset"),
                         "use_sim_time": LaunchConfiguration("use_sim_time")}],
            remappings=[("camera/image_raw", LaunchConfiguration("image")),
                        ("detections", LaunchConfiguration("detections")),
                        ("camera/camera_info", LaunchConfiguration("camera_info")),
                        ("odom", LaunchConfiguration("odom")),
                        ("tracks", LaunchConfiguration("tracks"))],
        ),
    ])
