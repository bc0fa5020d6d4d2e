"""Fixtures of the replay tests: the small bags of :mod:`test.replay.bags`, a claimed ROS domain, and a graph of
nodes in this process."""
from __future__ import annotations

import contextlib
from collections.abc import Iterator

import pytest

from test.replay.bags import BagInfo, make_bag
from test.replay.helpers import Graph
from test.ros_env import DomainClaim, claim_domain, rclpy_context, ros_domain  # noqa: F401  (graph's domain)


@pytest.fixture(scope="session")
def bag30(tmp_path_factory: pytest.TempPathFactory) -> BagInfo:
    """30 frames at 25 Hz: /camera/image_raw, /detections, /tf_static (see test/replay/bags.py)."""
    return make_bag(tmp_path_factory.mktemp("bags") / "frames30")


@pytest.fixture(scope="session")
def bag100(tmp_path_factory: pytest.TempPathFactory) -> BagInfo:
    """The same with 100 frames (4 s at 25 Hz), for playback that a test interrupts midway."""
    return make_bag(tmp_path_factory.mktemp("bags") / "frames100", frames=100)


@pytest.fixture
def domain() -> Iterator[DomainClaim]:
    """A claimed ROS domain for the subprocesses of one test (``domain.env()`` is their environment)."""
    with claim_domain() as claim:
        yield claim


@pytest.fixture
def graph(ros_domain: DomainClaim) -> Iterator[Graph]:
    """Nodes of one context in this process, on a claimed domain (:class:`test.replay.helpers.Graph`)."""
    with rclpy_context(ros_domain.domain_id) as ctx, contextlib.ExitStack() as stack:
        yield Graph(ctx, stack)
