"""Launch stmot_node on a full ROS 2 install: ``ros2 launch stmot_ros stmot.launch.py [arg:=value ...]``.

    ros2 launch stmot_ros stmot.launch.py image:=/front/image_raw camera_info:=/front/camera_info \
        detections:=/front/detections odom:=/vehicle/odom preset:=vehicle

The node itself does not need launch (there is none on the PyPI wheels); this file only wires topics and the
parameter file for a vehicle stack. The defaults are the node's own topic names, which are those that
``stmot convert`` and ``stmot synth`` write. ``dds_profile`` names the Fast DDS profile in the package's
``config`` folder (``fastdds_vehicle.xml``: the UDP transport held to an interface allowlist);
``allow_runtime_changes:=true`` lets peers change the tracking parameters while the node runs (see
docs/node.md). Under SROS2 set ``ROS_SECURITY_ENABLE``, ``ROS_SECURITY_STRATEGY``, ``ROS_SECURITY_KEYSTORE`` in
the environment and ``enclave:=/stmot/stmot_node`` here.
"""
from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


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
        "use_images": "auto",               # false: detections with odometry and camera_info alone
        "preset": "default",
        "use_sim_time": "false",
        "allow_runtime_changes": "false",
        "dds_profile": "fastdds_shm.xml",
        "enclave": "",                      # SROS2 enclave, e.g. /stmot/stmot_node (empty: none given)
    }
    return LaunchDescription([
        *[DeclareLaunchArgument(k, default_value=v) for k, v in args.items()],
        SetEnvironmentVariable("FASTRTPS_DEFAULT_PROFILES_FILE",
                               PathJoinSubstitution([share, "config", LaunchConfiguration("dds_profile")])),
        SetEnvironmentVariable("ROS_SECURITY_ENCLAVE_OVERRIDE", LaunchConfiguration("enclave"),
                               condition=IfCondition(PythonExpression(["'", LaunchConfiguration("enclave"),
                                                                       "' != ''"]))),
        Node(
            package="stmot_ros",
            executable="stmot_node",
            name="stmot_node",
            output="screen",
            parameters=[LaunchConfiguration("params_file"),
                        {"image_transport": LaunchConfiguration("image_transport"),
                         "use_images": ParameterValue(LaunchConfiguration("use_images"), value_type=str),
                         "preset": LaunchConfiguration("preset"),
                         "allow_runtime_changes": ParameterValue(LaunchConfiguration("allow_runtime_changes"),
                                                                 value_type=bool),
                         "use_sim_time": LaunchConfiguration("use_sim_time")}],
            remappings=[("camera/image_raw", LaunchConfiguration("image")),
                        ("detections", LaunchConfiguration("detections")),
                        ("camera/camera_info", LaunchConfiguration("camera_info")),
                        ("odom", LaunchConfiguration("odom")),
                        ("tracks", LaunchConfiguration("tracks"))],
        ),
    ])
