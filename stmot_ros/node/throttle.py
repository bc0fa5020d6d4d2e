"""Warnings that may repeat every frame, said at most once per period and per kind (no ROS imports).

rclpy's own ``throttle_duration_sec`` keys its state by call site and looks the caller up on every call, also
for a call it then suppresses: that lookup (``inspect`` and ``os.path.realpath`` of each frame of the stack)
costs a sizeable part of a frame (figures in docs/performance.md). A warning that can come with every frame
(bad boxes, no camera_info, an odometry gap, rejected messages) goes through :class:`ThrottledLog` instead,
which checks a time per key first and only hands the due ones to the logger.
"""
from __future__ import annotations

import time
from typing import Callable, Protocol


class Logger(Protocol):
    """What the node's rclpy logger offers and this module uses."""

    def warning(self, message: str) -> object: ...


class ThrottledLog:
    """``warning(key, text)`` logs ``text`` when nothing of ``key`` was logged for ``period_s`` s (``clock``,
    monotonic s); otherwise drops it."""

    def __init__(self, logger: Logger, period_s: float = 5.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.logger, self.period_s, self._clock = logger, period_s, clock
        self._last: dict[str, float] = {}

    def warning(self, key: str, text: str) -> bool:
        """Log ``text`` as a WARN if ``key`` is due; True when it was logged."""
        now = self._clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            return False
        self._last[key] = now
        self.logger.warning(text)
        return True
