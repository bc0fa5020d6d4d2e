"""The tracker core never imports ROS: checked in a fresh interpreter."""
from __future__ import annotations

import subprocess
import sys


def test_core_does_not_import_rclpy() -> None:
    code = (
        "import sys\n"
        "import stmot_ros.core.tracker, stmot_ros.core.config, stmot_ros.runner, stmot_ros.evaluation\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'rosidl_runtime_py', 'sensor_msgs', 'vision_msgs', 'msg_adapters', 'rosbags')]\n"
        "print(','.join(bad))\n"
        "sys.exit(1 if bad else 0)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, f"core imported ROS modules: {proc.stdout} {proc.stderr}"
