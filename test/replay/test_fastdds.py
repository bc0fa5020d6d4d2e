"""The Fast DDS profile config/fastdds_shm.xml: chosen by default, never over a user's choice, and it loads
without Fast DDS XML errors in a process that exchanges a message over it."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from stmot_ros.replay.fastdds import shm_profile_path, use_shm_profile
from test.replay.helpers import REPO, TIMEOUT
from test.ros_env import DomainClaim

PROBE = """
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("probe")
got = []
node.create_subscription(String, "/probe", got.append, 10)
pub = node.create_publisher(String, "/probe", 10)
ex = SingleThreadedExecutor(); ex.add_node(node)
import time
deadline = time.monotonic() + 30
while not got and time.monotonic() < deadline:
    if pub.get_subscription_count():
        pub.publish(String(data="x"))
    ex.spin_once(timeout_sec=0.05)
print("received" if got else "nothing")
"""


def test_profile_is_used_only_when_none_is_chosen() -> None:
    env: dict[str, str] = {}
    assert use_shm_profile(env) == shm_profile_path() == REPO / "config" / "fastdds_shm.xml"
    assert env == {"FASTRTPS_DEFAULT_PROFILES_FILE": str(REPO / "config" / "fastdds_shm.xml")}
    for key in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
        env = {key: "/mine.xml"}
        assert use_shm_profile(env) is None and env == {key: "/mine.xml"}


def probe(env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", PROBE], env=env, cwd=REPO, capture_output=True, text=True,
                          timeout=TIMEOUT)


def test_profile_loads_without_xml_errors(domain: DomainClaim, tmp_path: Path) -> None:
    env = domain.env()
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(shm_profile_path())
    res = probe(env)
    log = res.stdout + res.stderr  # Fast DDS logs its errors to stdout
    assert res.stdout.splitlines() == ["received"], log
    assert "XMLPARSER" not in log and "Error" not in log, log
    # the check above would see a broken profile: Fast DDS reports it
    broken = tmp_path / "broken.xml"
    broken.write_text(shm_profile_path().read_text().replace("<segment_size>", "<segment_sise>"))
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(broken)
    res = probe(env)
    assert "XMLPARSER" in res.stdout + res.stderr, res.stdout + res.stderr


def test_ros_env_script_sets_the_profile() -> None:
    script = REPO / "scripts" / "ros_env.sh"
    out = subprocess.run(["bash", "-c", f"unset FASTRTPS_DEFAULT_PROFILES_FILE FASTDDS_DEFAULT_PROFILES_FILE; "
                          f"source {script}; echo $FASTRTPS_DEFAULT_PROFILES_FILE"],
                         capture_output=True, text=True, timeout=30)
    assert out.stdout.strip() == str(REPO / "config" / "fastdds_shm.xml")
    out = subprocess.run(["bash", "-c", f"export FASTRTPS_DEFAULT_PROFILES_FILE=/mine.xml; source {script}; "
                          f"echo $FASTRTPS_DEFAULT_PROFILES_FILE"], capture_output=True, text=True, timeout=30)
    assert out.stdout.strip() == "/mine.xml"
