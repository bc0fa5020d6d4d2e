"""DDS isolation and matching helpers for the tests that use rclpy (in process or in subprocesses).

Every test that touches DDS must keep discovery on this machine and use a ROS domain that no other test running at
the same time uses. The helpers here give it both:

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (Jazzy's switch: discovery and traffic stay on this host),
  ``ROS_STATIC_PEERS`` empty, and the deprecated ``ROS_LOCALHOST_ONLY`` removed (Jazzy warns when it is set).
* A ``ROS_DOMAIN_ID`` from 1..101 that is *claimed*: :func:`claim_domain` takes an exclusive, non-blocking
  ``flock`` on ``$TMPDIR/stmot_ros-ros-domains/<id>.lock`` and holds it until the claim is released. So no two
  claims of any process on this machine (two pytest runs, a CI run beside a developer's, pytest-xdist workers)
  get the same domain at the same time, and a process that dies releases its claims with it. The search starts
  at ``(13 * pid + n) mod 101`` (``n`` counts this process's claims) and takes the next free id, so consecutive
  tests of one process rotate through the domains instead of reusing the one just left, where a subprocess of
  the previous test might still be shutting down. Domain 0, the default of any other ROS program, is never used;
  101 is the highest id whose DDS ports stay valid on Linux for the default number of participants.

Subprocesses started with ``env=claim.env()`` (or ``env=ros_env(domain_id)``) use the domain of the claim that the test holds while they run.

Matching: discovery can take a few seconds. :func:`wait_for_subscriptions` and :func:`wait_for_publishers`
poll the matched endpoint counts (spinning the node when it is given and no executor spins it already) until
they reach a number or a bounded timeout passes, and raise :class:`DDSTimeout` naming the topic. Tests never
sleep a fixed time to "let discovery happen".
"""
from __future__ import annotations

import contextlib
import fcntl
import itertools
import os
import tempfile
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

DOMAIN_MIN = 1
DOMAIN_MAX = 101
LOCK_DIR = Path(tempfile.gettempdir()) / "stmot_ros-ros-domains"

_claims = itertools.count()  # claims made by this process: rotates the start of the search (see module doc)


class DDSTimeout(TimeoutError):
    """A DDS endpoint did not match, or a message did not arrive, within the allotted time."""


def ros_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default ``os.environ``) with DDS kept on localhost and ``ROS_DOMAIN_ID=domain_id``."""
    if not DOMAIN_MIN <= domain_id <= DOMAIN_MAX:
        raise ValueError(f"ROS_DOMAIN_ID {domain_id} outside {DOMAIN_MIN}..{DOMAIN_MAX}")
    env = dict(os.environ if base is None else base)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_STATIC_PEERS"] = ""
    env["ROS_DOMAIN_ID"] = str(domain_id)
    return env


@dataclass
class DomainClaim:
    """An exclusive claim on one ROS domain id, held until :meth:`release` (or the end of a ``with`` block)."""

    domain_id: int
    _fd: int | None = field(default=None, repr=False)

    def env(self, base: Mapping[str, str] | None = None) -> dict[str, str]:
        """Environment for a subprocess (e.g. ``subprocess.Popen([sys.executable, ...], env=claim.env())``)."""
        return ros_env(self.domain_id, base)

    def release(self) -> None:
        """Give the domain back (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)  # closing the file releases the flock
            self._fd = None

    def __enter__(self) -> DomainClaim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def claim_domain() -> DomainClaim:
    """Claim a ROS domain id in 1..101 that no other claim on this machine holds (see the module docstring)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    span = DOMAIN_MAX - DOMAIN_MIN + 1
    start = (13 * os.getpid() + next(_claims)) % span
    for k in range(span):
        domain_id = DOMAIN_MIN + (start + k) % span
        try:
            fd = os.open(LOCK_DIR / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        return DomainClaim(domain_id, fd)
    raise RuntimeError(f"all ROS domains {DOMAIN_MIN}..{DOMAIN_MAX} are claimed (locks in {LOCK_DIR})")


@contextlib.contextmanager
def ros_environ(domain_id: int) -> Iterator[int]:
    """Set the isolation variables in ``os.environ`` (for in-process rclpy) and restore them afterwards."""
    wanted = ros_env(domain_id, base={})
    keys = [*wanted, "ROS_LOCALHOST_ONLY"]
    saved = {k: os.environ.get(k) for k in keys}
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    os.environ.update(wanted)
    try:
        yield domain_id
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def rclpy_context(domain_id: int) -> Iterator[Any]:
    """An initialised ``rclpy.Context`` of its own on ``domain_id``, isolated as above; shut down afterwards.

    Create nodes with ``rclpy.create_node(name, context=ctx)`` and executors with ``SingleThreadedExecutor(
    context=ctx)``; the default context is left alone.
    """
    import rclpy  # imported here so that this module imports without ROS

    with ros_environ(domain_id):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        try:
            yield ctx
        finally:
            ctx.try_shutdown()


@pytest.fixture
def ros_domain() -> Iterator[DomainClaim]:
    """Pytest fixture: a claimed domain, with the isolation variables set in ``os.environ`` during the test.

    Import it into a test module (``from test.ros_env import ros_domain``) to use it there.
    """
    with claim_domain() as claim, ros_environ(claim.domain_id):
        yield claim


def _wait(what: str, current: Any, count: int, node: Any, executor: Any, timeout: float, poll: float) -> int:
    """Poll ``current()`` until it is >= ``count``; spin ``executor`` or ``node`` meanwhile; raise on timeout."""
    own_executor = None
    if executor is None and node is not None and node.executor is None:
        from rclpy.executors import SingleThreadedExecutor

        own_executor = executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
    try:
        deadline = time.monotonic() + timeout
        while True:
            n = current()
            if n >= count:
                return n
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise DDSTimeout(
                    f"{what}: {n} of {count} expected matched within {timeout:.1f} s "
                    f"(ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', 'unset')}, "
                    f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'unset')})")
            if executor is not None:
                executor.spin_once(timeout_sec=min(poll, remaining))
            else:  # the node is spun elsewhere (or there is none): just poll the count
                time.sleep(min(poll, remaining))
    finally:
        if own_executor is not None:
            own_executor.remove_node(node)
            own_executor.shutdown()


def wait_for_subscriptions(publisher: Any, count: int = 1, *, node: Any = None, executor: Any = None,
                           timeout: float = 15.0, poll: float = 0.05) -> int:
    """Wait until ``publisher`` has at least ``count`` matched subscriptions; returns the matched count.

    ``node`` (the publisher's node) is spun meanwhile unless an executor already spins it; pass ``executor``
    to spin that one instead. Raises :class:`DDSTimeout` naming the topic after ``timeout`` seconds.
    """
    return _wait(f"topic {publisher.topic_name}: subscriptions", publisher.get_subscription_count, count,
                 node, executor, timeout, poll)


def wait_for_publishers(subscription: Any, count: int = 1, *, node: Any = None, executor: Any = None,
                        timeout: float = 15.0, poll: float = 0.05) -> int:
    """Wait until ``subscription`` has at least ``count`` matched publishers (as :func:`wait_for_subscriptions`)."""
    return _wait(f"topic {subscription.topic_name}: publishers", subscription.get_publisher_count, count,
                 node, executor, timeout, poll)
