"""Fixtures of the replay tests: the small bags of :mod:`test.replay.bags` and a claimed ROS domain."""
from __future__ import annotations

from collections.abc import Iterator

import pytest

from test.replay.bags import BagInfo, make_bag
from test.ros_env import DomainClaim, claim_domain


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
