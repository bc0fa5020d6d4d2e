"""Running statistics for the node's diagnostics: message rates, latency percentiles, counters, and what the
most recent frames and messages did (no ROS).

The health rules (:mod:`stmot_ros.node.health`) judge the node by what happened to the last
:data:`HEALTH_WINDOW` frames and messages, not by whether inputs were ever seen: :class:`RecentOutcomes` keeps,
per kind (images, detection arrays, the calibration of each frame), whether each was good and why not;
:class:`StampPeriod` the period the detection arrays come at; :class:`NodeStats` the processing
time and the overload drops of the same recent frames.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

HEALTH_WINDOW = 25  # frames (and messages of each kind) the health rules look back over: 1 s at 25 Hz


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

    @property
    def recent(self) -> int:
        """How many messages the window held at the last :meth:`tick` or :meth:`rate` (one message has no rate
        yet, but it did arrive)."""
        return len(self._times)

    @property
    def covered(self) -> float:
        """Seconds between the oldest and the newest message the window holds (0 with fewer than two)."""
        return self._times[-1] - self._times[0] if len(self._times) > 1 else 0.0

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


class RecentOutcomes:
    """The outcome of each of the last ``size`` items of one kind: None when it was good, else the reason."""

    def __init__(self, size: int = HEALTH_WINDOW) -> None:
        self._items: deque[str | None] = deque(maxlen=size)

    def add(self, problem: str | None) -> None:
        self._items.append(problem)

    def clear(self) -> None:
        self._items.clear()

    def __len__(self) -> int:
        return len(self._items)

    @property
    def failed(self) -> int:
        """How many of the recent items had a problem."""
        return sum(1 for p in self._items if p is not None)

    @property
    def last_problem(self) -> str | None:
        """The reason of the most recent item with a problem."""
        return next((p for p in reversed(self._items) if p is not None), None)


class StampPeriod:
    """The source's frame period: the median difference of the last ``size`` times (ns) seen - the detection
    arrays' reception times, which stay the sender's pace when the node takes messages more slowly than they
    come, or their stamps where the middleware gives no reception time."""

    def __init__(self, size: int = HEALTH_WINDOW + 1) -> None:
        self._stamps: deque[int] = deque(maxlen=size)

    def add(self, stamp_ns: int) -> None:
        if self._stamps and stamp_ns < self._stamps[-1]:  # stamps of a source that restarted: a new stream
            self._stamps.clear()
        self._stamps.append(stamp_ns)

    def seconds(self) -> float | None:
        """The period (s), None before two distinct stamps came."""
        steps = np.diff(np.fromiter(self._stamps, dtype=np.int64))
        steps = steps[steps > 0]
        return float(np.median(steps)) / 1e9 if len(steps) else None


@dataclass
class NodeStats:
    """The counts and samples /diagnostics reports (see :func:`stmot_ros.node.health.diagnostic_values`).

    ``recent_frames`` holds, for each of the last frames, its processing time (ms) or None when it was dropped
    unprocessed because it waited too long (overload); ``images``, ``detections`` and ``calibration`` the
    outcomes of the last images, detection arrays and frame calibrations (only while calibration is asked for).
    """

    rates: dict[str, RateMeter] = field(default_factory=dict)
    processing_ms: Percentiles = field(default_factory=Percentiles)
    latency_ms: Percentiles = field(default_factory=Percentiles)
    frames: int = 0
    dropped: dict[str, int] = field(default_factory=dict)
    resets: int = 0
    early_flushes: int = 0
    odom_timeouts: int = 0
    first_inputs_timeouts: int = 0
    runtime_changes: int = 0
    runtime_changes_refused: int = 0
    recent_frames: deque[float | None] = field(default_factory=lambda: deque(maxlen=HEALTH_WINDOW))
    images: RecentOutcomes = field(default_factory=RecentOutcomes)
    detections: RecentOutcomes = field(default_factory=RecentOutcomes)
    calibration: RecentOutcomes = field(default_factory=RecentOutcomes)
    period: StampPeriod = field(default_factory=StampPeriod)

    def tick(self, topic: str, now: float) -> None:
        self.rates.setdefault(topic, RateMeter()).tick(now)

    def drop(self, reason: str, n: int = 1) -> None:
        self.dropped[reason] = self.dropped.get(reason, 0) + n

    def processed(self, processing_ms: float) -> None:
        """A frame went through the tracker in ``processing_ms``."""
        self.frames += 1
        self.processing_ms.add(processing_ms)
        self.recent_frames.append(processing_ms)

    def overload_drop(self) -> None:
        """A frame was dropped unprocessed: it waited too long for the node (counted as ``overload``)."""
        self.drop("overload")
        self.recent_frames.append(None)

    def recent_processing_ms(self) -> float | None:
        """Median processing time (ms) of the recent frames processed, None when there were none."""
        done = [ms for ms in self.recent_frames if ms is not None]
        return float(np.median(done)) if done else None

    @property
    def recent_overload_drops(self) -> int:
        """Frames of the recent ones dropped for overload."""
        return sum(1 for ms in self.recent_frames if ms is None)
