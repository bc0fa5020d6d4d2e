"""A ROS node for the player and recorder, spun in a background thread while they work.

:class:`RosSession` either wraps a node the caller gives (spinning it in a thread of its own unless an executor
already spins it) or creates a context and node of its own (``rclpy.init`` on a fresh ``rclpy.Context``, with
``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE`` etc. read from the environment as rcl always does, and no
rclpy signal handlers: the command line handles SIGINT/SIGTERM itself so that a recording is closed cleanly).
Before an own context is created, the SHM profile of :mod:`stmot_ros.replay.fastdds` is put into the environment
unless a Fast DDS profile file is already chosen (``shm_profile=False`` skips that).

The main thread publishes and waits; the spin thread runs the subscription callbacks (recorder, lockstep
output). An exception raised by a callback stops the spinning and is raised again from :meth:`check`.
"""
from __future__ import annotations

import threading
from types import TracebackType
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from stmot_ros.replay.errors import ReplayError
from stmot_ros.replay.fastdds import use_shm_profile

SPIN_PERIOD = 0.05  # seconds: longest a spin_once blocks, so that the thread notices a stop promptly


class RosSession:
    """A node that is spun in a background thread between ``__enter__`` and ``__exit__``."""

    def __init__(self, node: Node | None = None, *, name: str = "stmot_replay", shm_profile: bool = True) -> None:
        self._given = node
        self._name = name
        self._shm_profile = shm_profile
        self.node: Node | None = None
        self._context: Any = None
        self._executor: SingleThreadedExecutor | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._error: BaseException | None = None

    def __enter__(self) -> RosSession:
        if self._given is None:
            if self._shm_profile:
                use_shm_profile()
            self._context = rclpy.Context()
            try:
                rclpy.init(context=self._context, signal_handler_options=SignalHandlerOptions.NO)
                # no parameter services: nothing sets a player's parameters, and their 7 services would be rebuilt
                # into the spin thread's wait set on every wake-up, which competes with the frames for the GIL
                self.node = rclpy.create_node(self._name, context=self._context, start_parameter_services=False)
            except Exception as exc:
                self._context.try_shutdown()
                raise ReplayError(f"cannot start ROS (rclpy.init / create_node): {exc}") from exc
        else:
            self.node = self._given
        if self.node.executor is None:  # nobody spins it: we do
            self._executor = SingleThreadedExecutor(context=self.node.context)
            self._executor.add_node(self.node)
            self._thread = threading.Thread(target=self._spin, name=f"{self._name}-spin", daemon=True)
            self._thread.start()
        return self

    def _spin(self) -> None:
        assert self._executor is not None
        try:
            while not self._stop.is_set() and self.node.context.ok():
                self._executor.spin_once(timeout_sec=SPIN_PERIOD)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread by check()
            if not self._stop.is_set():
                self._error = exc

    def check(self) -> None:
        """Raise again, in the calling thread, an exception that a callback raised in the spin thread."""
        if self._error is not None:
            err, self._error = self._error, None
            raise err

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Stop spinning; destroy the node and context if they are this session's own (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None
        if self._executor is not None:
            try:
                self._executor.remove_node(self.node)
            finally:
                self._executor.shutdown(timeout_sec=1.0)
                self._executor = None
        if self._given is None and self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self._context is not None:
            self._context.try_shutdown()
            self._context = None
