"""The Fast DDS profile config/fastdds_shm.xml: chosen by default, never over a user's choice, found in the
source tree and in installed copies (pip, colcon, the ament index), and it loads without Fast DDS XML errors in a
process that exchanges a message over it."""
from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

import stmot_ros.replay.fastdds as fastdds
from stmot_ros.replay.errors import ReplayError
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


def module_at(path: Path) -> ModuleType:
    """A copy of stmot_ros/replay/fastdds.py placed at ``path`` and imported from there (``__file__`` is ``path``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(fastdds.__file__, path)
    spec = importlib.util.spec_from_file_location(f"fastdds_copy_{abs(hash(path))}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def share_profile(prefix: Path) -> Path:
    """``prefix/share/stmot_ros/config/fastdds_shm.xml`` (a copy of the repository's), as setup.py installs it."""
    dst = prefix / "share" / "stmot_ros" / "config" / "fastdds_shm.xml"
    dst.parent.mkdir(parents=True)
    shutil.copyfile(REPO / "config" / "fastdds_shm.xml", dst)
    return dst


@pytest.fixture
def no_other_copies(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Neither an ament index nor the interpreter prefix (the venv) offers a profile."""
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "no_prefix"))


@pytest.mark.parametrize("site", ["lib/python3.11/site-packages", "lib/python3/dist-packages"])
def test_profile_is_found_in_the_install_prefix_of_the_module(tmp_path: Path, site: str,
                                                              no_other_copies: None) -> None:
    """colcon: install/stmot_ros/lib/python3.X/site-packages/stmot_ros/replay/fastdds.py and
    install/stmot_ros/share/stmot_ros/config/fastdds_shm.xml; pip and Debian layouts alike."""
    prefix = tmp_path / "install" / "stmot_ros"
    module = module_at(prefix / site / "stmot_ros" / "replay" / "fastdds.py")
    with pytest.raises(ReplayError, match="fastdds_shm.xml not found") as err:
        module.shm_profile_path()
    assert str(prefix / "share" / "stmot_ros" / "config" / "fastdds_shm.xml") in str(err.value)
    expected = share_profile(prefix)
    assert module.shm_profile_path() == expected
    env: dict[str, str] = {}
    assert module.use_shm_profile(env) == expected and env == {"FASTRTPS_DEFAULT_PROFILES_FILE": str(expected)}


def test_profile_is_found_through_the_ament_index(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  no_other_copies: None) -> None:
    """A module outside any install prefix finds the profile of the stmot_ros package on AMENT_PREFIX_PATH."""
    pytest.importorskip("ament_index_python", reason="ament_index_python is not installed (ROS 2 wheels)")
    module = module_at(tmp_path / "elsewhere" / "stmot_ros" / "replay" / "fastdds.py")
    prefix = tmp_path / "ament_prefix"
    expected = share_profile(prefix)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    with pytest.raises(ReplayError, match="not found"):  # a share/stmot_ros alone is not the ament index
        module.shm_profile_path()
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "stmot_ros"
    marker.parent.mkdir(parents=True)
    marker.write_text("")
    assert module.shm_profile_path() == expected
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "other"))  # stmot_ros not on the path
    with pytest.raises(ReplayError, match="not found"):
        module.shm_profile_path()


def test_the_source_tree_comes_first(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Another install on AMENT_PREFIX_PATH does not take over from the checkout the module is in."""
    prefix = tmp_path / "ament_prefix"
    share_profile(prefix)
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / "stmot_ros"
    marker.parent.mkdir(parents=True)
    marker.write_text("")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert shm_profile_path() == REPO / "config" / "fastdds_shm.xml"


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
