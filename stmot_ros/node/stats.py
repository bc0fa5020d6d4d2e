"""Running statistics for the node's diagnostics: message rates, latency percentiles, counters (no ROS)."""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np


class RateMeter:
    """Messages per second over the last ``window`` seconds (monotonic wall time)."""

    def __init__(self, window: float = 5.0) -> None:
        self.window = window
        self._times: deque[float] = deque()

    def tick(self, now: float) -> None:
        self._times.append(now)
        self._trim(now)

    def rate(self, now: float) -> float:
        self._trim(now)
        if len(self._times) < 2:
            return 0.0
        span = now - self._times[0]
        return (len(self._times) - 1) / span if span > 0 else 0.0

    def _trim(self, now: float) -> None:
        while self._times and now - self._times[0] > self.window:
            self._times.popleft()


class Percentiles:
    """p50 / p99 of the last ``size`` samples (milliseconds)."""

    def __init__(self, size: int = 500) -> None:
        self._samples: deque[float] = deque(maxlen=size)

    def add(self, value_ms: float) -> None:
        self._samples.append(value_ms)

    def p(self, q: float) -> float:
        if not self._samples:
            return float("nan")
        return float(np.percentile(np.fromiter(self._samples, dtype=np.float64), q))

    def __len__(self) -> int:
        return len(self._samples)


@dataclass
class NodeStats:
    """The counts and samples /diagnostics reports (see :func:`stmot_ros.node.health.diagnostic_values`)."""

    rates: dict[str, RateMeter] = field(default_factory=dict)
    processing_ms: Percentiles = field(default_factory=Percentiles)
    latency_ms: Percentiles = field(default_factory=Percentiles)
    frames: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    resets: int = 0
    early_flushes: int = 0
    odom_timeouts: int = 0
    first_inputs_timeouts: int = 0

    def tick(self, topic: str, now: float) -> None:
        self.rates.setdefault(topic, RateMeter()).tick(now)

    def drop(self, reason: str, n: int = 1) -> None:
        self.dropped[reason] = self.dropped.get(reason, 0) + n
