"""``stmot node --help`` and ``stmot_node --help``: the topics and parameters, printed without ROS."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

from stmot_ros.core.config import FIELD_SPECS
from stmot_ros.node.params import NODE_SPECS, NodeSettings
from stmot_ros.node.usage import help_text, wants_help
from test.ros_env import claim_domain


def test_help_names_every_parameter_with_its_default_and_the_topics() -> None:
    text = help_text()
    for name, default in dataclasses.asdict(NodeSettings()).items():
        assert f"  {name} [" in text, name
    assert "  safe_distance [50.0] (allow_runtime_changes)" in text
    assert "  preset [default] (start-up only)" in text and "  publish_markers [true] (runtime)" in text
    assert all(f"  {name} [" in text for name in FIELD_SPECS)
    assert NODE_SPECS["odom_wait"].description.split()[0] in text
    for topic in ("camera/image_raw", "camera/image_raw/compressed", "detections", "camera/camera_info", "odom",
                  "/tf_static", "tracks", "tracks/markers", "tracks/image", "tracks/exits", "/diagnostics"):
        assert f" {topic} " in text, topic


def test_every_topic_the_node_advertises_or_subscribes_is_in_the_help() -> None:
    import re
    from pathlib import Path

    from stmot_ros.node.usage import TOPICS
    source = (Path(__file__).parents[2] / "stmot_ros" / "node" / "tracker_node.py").read_text()
    made = set(re.findall(r"_(?:advertise|subscribe)\(\w+, \"([^\"]+)\"", source))
    assert {"tracks", "tracks/exits", "/diagnostics", "detections", "odom"} <= made  # the pattern finds them
    missing = made - {name for _, name, _, _ in TOPICS}
    assert not missing, f"topics of the node not in `stmot node --help`: {missing}"


def test_help_only_before_ros_args() -> None:
    assert wants_help(["--help"]) and wants_help(["-h", "--ros-args", "-p", "x:=1"])
    assert not wants_help([]) and not wants_help(["--ros-args", "-r", "-h:=x"])


def test_help_prints_and_exits_without_importing_rclpy() -> None:
    """Both entry points: exit 0, the help on stdout, and neither rclpy nor a middleware loaded (so no DDS
    participant can have been made on the domain)."""
    code = ("import sys\n"
            "from stmot_ros.node.node import main\n"
            "rc = main(['--help'])\n"
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rpyutils', 'rmw_fastrtps_cpp'))\n"
            "sys.exit(f'loaded {loaded}' if loaded else rc)\n")
    with claim_domain() as claim:
        for cmd in ([sys.executable, "-c", code], [sys.executable, "-m", "stmot_ros.cli", "node", "--help"],
                    [sys.executable, "-m", "stmot_ros.node.node", "-h"]):
            proc = subprocess.run(cmd, env=claim.env(), capture_output=True, text=True, timeout=60)
            assert proc.returncode == 0, proc.stderr
            assert proc.stdout.startswith("usage: stmot node") and "safe_distance" in proc.stdout, proc.stdout
            assert proc.stderr == ""
