"""The player's ROS session (:mod:`stmot_ros.replay.session`), in this process on a claimed domain: an own
context and node spun in a thread, a caller's node (spun only when nobody spins it, never destroyed), errors of
callbacks raised again in the caller's thread, and a ROS that cannot start."""
from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from stmot_ros.replay import ReplayError
from stmot_ros.replay.session import RosSession
from test.ros_env import DomainClaim, rclpy_context, ros_domain, wait_for_subscriptions  # noqa: F401


def _until(done: Callable[[], bool], what: str, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, f"no {what} within {timeout} s"
        time.sleep(0.01)


def _loop_back(node: Any, callback: Callable[[Any], None]) -> Any:
    """A publisher and a subscription of /session_test on ``node``, matched; returns the publisher."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(String, "/session_test", callback, qos)
    pub = node.create_publisher(String, "/session_test", qos)
    wait_for_subscriptions(pub, 1)  # the session's thread spins the node meanwhile
    return pub


def test_an_own_node_is_spun_and_removed(ros_domain: DomainClaim) -> None:  # noqa: F811
    from std_msgs.msg import String

    got: list[str] = []
    session = RosSession(name="session_test", shm_profile=False)
    assert session.node is None
    with session as s:
        assert s is session and s.node.get_name() == "session_test"
        assert s.node.context.get_domain_id() == ros_domain.domain_id
        context = s.node.context
        pub = _loop_back(s.node, lambda msg: got.append(msg.data))
        pub.publish(String(data="hello"))
        _until(lambda: got == ["hello"], "callback in the spin thread")
        s.check()  # no error
    assert session.node is None and not context.ok()
    session.close()  # idempotent


def test_an_error_in_a_callback_is_raised_in_the_callers_thread(ros_domain: DomainClaim) -> None:  # noqa: F811
    from std_msgs.msg import String

    def fail(msg: Any) -> None:
        raise RuntimeError(f"callback failed on {msg.data}")

    with RosSession(name="session_error", shm_profile=False) as s:
        pub = _loop_back(s.node, fail)
        pub.publish(String(data="this"))
        deadline = time.monotonic() + 15
        with pytest.raises(RuntimeError, match="callback failed on this"):
            while time.monotonic() < deadline:
                s.check()
                time.sleep(0.01)
        s.check()  # raised once


def test_a_callers_node_is_spun_when_nobody_spins_it_and_lives_on(ros_domain: DomainClaim) -> None:  # noqa: F811
    import rclpy
    from std_msgs.msg import String

    with rclpy_context(ros_domain.domain_id) as ctx:
        host = rclpy.create_node("host", context=ctx)
        got: list[str] = []
        with RosSession(host, shm_profile=False) as s:
            assert s.node is host
            pub = _loop_back(host, lambda msg: got.append(msg.data))
            pub.publish(String(data="spun"))
            _until(lambda: got == ["spun"], "callback")
        assert host.get_name() == "host" and ctx.ok() and host.executor is None
        host.destroy_node()


def test_a_node_an_executor_spins_is_left_to_it(ros_domain: DomainClaim) -> None:  # noqa: F811
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    with rclpy_context(ros_domain.domain_id) as ctx:
        host = rclpy.create_node("host_spun", context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(host)
        with RosSession(host, shm_profile=False) as s:
            assert s.node is host and host.executor is executor  # not taken over
        assert host.executor is executor
        executor.remove_node(host)
        executor.shutdown()
        host.destroy_node()


def test_a_ros_that_cannot_start_is_one_error(ros_domain: DomainClaim,  # noqa: F811
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", "not-a-number")
    session = RosSession(name="never", shm_profile=False)
    with pytest.raises(ReplayError, match="cannot start ROS .*ROS_DOMAIN_ID is not an integral number"):
        session.__enter__()
    session.close()
    assert session.node is None
