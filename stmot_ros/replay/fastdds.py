"""The Fast DDS XML profile that the player (and the node start-up script) use by default.

Fast DDS moves a message between processes on one machine through shared memory (SHM). With the default SHM
segment of 512 KB, a message larger than the segment (any camera image above 512 KB, e.g. 640x480 bgr8 = 900 KB)
stalls while the segment drains. ``config/fastdds_shm.xml`` sets a default participant profile with a 64 MB SHM
segment, which holds a 1920x1080 bgr8 image at once (``python -m stmot_ros.replay.bench latency`` compares the
two).

It is used only when the user has not chosen a profile file: :func:`use_shm_profile` sets
``FASTRTPS_DEFAULT_PROFILES_FILE`` when neither it nor ``FASTDDS_DEFAULT_PROFILES_FILE`` is set. Fast DDS reads
the variable when the process creates its first DDS participant (``rclpy.init``), so call it before that.
The profile keeps the UDPv4 transport (discovery and other hosts) and works with every
``ROS_AUTOMATIC_DISCOVERY_RANGE``: with ``LOCALHOST`` rmw_fastrtps adds its own localhost transports beside the
profile's, and the profile's larger segment still carries the data.
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterator, MutableMapping
from pathlib import Path

from stmot_ros.replay.errors import ReplayError

PROFILE_NAME = "fastdds_shm.xml"
ENV_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def _install_prefix(module: Path) -> Path | None:
    """The install prefix of a module at ``PREFIX/lib/pythonX.Y/site-packages/stmot_ros/replay/fastdds.py``.

    That is where ``pip install`` (a venv, ``--user``, ``/usr/local``) and ``colcon build``
    (``install/stmot_ros/lib/python3.X/site-packages``) put it; the data files go to ``PREFIX/share/stmot_ros``.
    None when the module is not in such a tree (e.g. the source checkout).
    """
    up = module.parents
    if len(up) > 5 and up[2].name in ("site-packages", "dist-packages") and up[4].name.startswith("lib"):
        return up[5]
    return None


def _ament_share() -> Path | None:
    """``share/stmot_ros`` of the package on ``AMENT_PREFIX_PATH`` (a sourced ROS install), else None."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory("stmot_ros"))
    except (LookupError, OSError, ValueError):  # not on AMENT_PREFIX_PATH (PackageNotFoundError), or none is set
        return None


def _candidates() -> Iterator[Path]:
    """The places of the profile, best first (each computed only when the ones before it are missing)."""
    here = Path(__file__).resolve()
    rel = Path("config") / PROFILE_NAME
    yield here.parents[2] / rel  # the source tree (or an editable install of it)
    prefix = _install_prefix(here)
    if prefix is not None:
        yield prefix / "share" / "stmot_ros" / rel
    share = _ament_share()
    if share is not None:
        yield share / rel
    yield Path(sys.prefix) / "share" / "stmot_ros" / rel


def shm_profile_path() -> Path:
    """The first that exists of: ``config/fastdds_shm.xml`` of the source tree; ``PREFIX/share/stmot_ros/config``
    of the install prefix this module is in (pip, colcon); the ament index's ``share/stmot_ros/config`` (the
    package on ``AMENT_PREFIX_PATH``); ``sys.prefix/share/stmot_ros/config``."""
    tried: list[Path] = []
    for cand in _candidates():
        if cand.is_file():
            return cand
        tried.append(cand)
    raise ReplayError(f"Fast DDS profile {PROFILE_NAME} not found (looked in {', '.join(map(str, tried))})")


def use_shm_profile(env: MutableMapping[str, str] | None = None) -> Path | None:
    """Point ``FASTRTPS_DEFAULT_PROFILES_FILE`` at the SHM profile unless a profile file is already chosen.

    Returns the profile set, or None when the environment already names one (it is then left alone).
    """
    env = os.environ if env is None else env
    if any(env.get(k) for k in ENV_VARS):
        return None
    path = shm_profile_path()
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return path
