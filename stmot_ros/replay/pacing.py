"""Pacing: when each message of a playback goes out, and the ``/clock`` it publishes meanwhile.

With ``rate > 0`` the gaps between log times are kept, divided by ``rate``: a :class:`PlaybackClock` ties one
bag time to one wall-clock (monotonic) time, and a message is due when the wall clock has advanced by its log
time's distance from that bag time, divided by ``rate``. The first message of a pass ties the clock; a lockstep
wait ties it again at the message that waited (the wait pauses the playback clock instead of making the player
rush to catch up). With ``clock_hz``, ``/clock`` carries the bag time at ``clock_hz`` while the player sleeps
and before each message (also when the playback is behind schedule and does not sleep).

With ``rate == 0`` nothing waits here; ``/clock`` carries each new log time before its first message.

No ROS here: :class:`Pacer` publishes the clock through a callback and sleeps on the stop event (any object
with ``is_set()`` and ``wait(timeout)``, as ``threading.Event``), so it is tested with a fake clock.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from msg_adapters.common import NS_PER_S
from stmot_ros.replay.errors import Stopped


class StopEvent(Protocol):
    """What the pacer needs of the stop event (``threading.Event`` has it)."""

    def is_set(self) -> bool: ...

    def wait(self, timeout: float | None = None) -> bool: ...


@dataclass
class PlaybackClock:
    """Bag time ``bag_ns`` (ns) plays at monotonic time ``wall_s`` (s), and bag time runs ``rate`` times as fast
    as wall time; ``last_tick_s`` is the monotonic time of the last ``/clock`` message (-inf: none yet)."""

    rate: float
    wall_s: float
    bag_ns: int
    last_tick_s: float = -math.inf

    def due(self, t_ns: int) -> float:
        """The monotonic time (s) at which the message logged at ``t_ns`` goes out."""
        return self.wall_s + (t_ns - self.bag_ns) / self.rate / NS_PER_S

    def bag_time(self, now_s: float) -> int:
        """The bag time (ns) that plays at monotonic time ``now_s``."""
        return int(self.bag_ns + (now_s - self.wall_s) * self.rate * NS_PER_S)

    def retie(self, now_s: float, t_ns: int) -> None:
        """Play ``t_ns`` at ``now_s`` from here on (after a pause)."""
        self.wall_s, self.bag_ns = now_s, t_ns


class Pacer:
    """Sleeps until each message is due (``rate > 0``) and publishes ``/clock`` (see the module doc).

    ``publish_clock(t_ns)`` is called with each ``/clock`` time when ``clock_hz`` is given; ``stop`` ends a sleep
    early with :class:`~stmot_ros.replay.errors.Stopped`; ``now`` is the monotonic clock in seconds."""

    def __init__(self, rate: float, clock_hz: float | None, publish_clock: Callable[[int], None], stop: StopEvent,
                 now: Callable[[], float] = time.monotonic) -> None:
        self.rate = rate
        self.period = 1.0 / clock_hz if clock_hz is not None else None  # s between /clock messages
        self._publish_clock = publish_clock
        self._stop = stop
        self._now = now
        self.clock: PlaybackClock | None = None  # rate > 0: tied by the first message of a pass
        self.last_clock_ns = -1                  # rate == 0: the last log time /clock carried

    def start_pass(self) -> None:
        """Forget the previous pass: its first message ties the clock again."""
        self.clock = None
        self.last_clock_ns = -1

    def wait_until_due(self, t_ns: int) -> None:
        """Return when the message logged at ``t_ns`` is due (at once with ``rate == 0``), ticking ``/clock``
        meanwhile; raises :class:`Stopped` when the stop event is set."""
        if self.rate == 0:
            return
        if self.clock is None:
            now = self._now()
            self.clock = PlaybackClock(self.rate, now, t_ns)
            if self.period is not None:
                self._publish_clock(t_ns)
                self.clock.last_tick_s = now
        target = self.clock.due(t_ns)
        while not self._stop.is_set():
            now = self._now()
            if now >= target:
                return
            step = target - now
            if self.period is not None:
                step = min(step, self._tick(now) - now)
            self._stop.wait(max(step, 0.0))
        raise Stopped

    def paused(self, t_ns: int) -> None:
        """The player waited (lockstep) before the message logged at ``t_ns``: the playback clock resumes from
        it now, rather than running on through the wait."""
        if self.clock is not None:
            self.clock.retie(self._now(), t_ns)

    def before_publish(self, t_ns: int) -> None:
        """Right before the message logged at ``t_ns`` goes out: ``/clock`` if one is due."""
        if self.period is None:
            return
        if self.rate == 0:
            if t_ns > self.last_clock_ns:
                self._publish_clock(t_ns)
                self.last_clock_ns = t_ns
        else:
            self._tick(self._now())

    def _tick(self, now: float) -> float:
        """Publish ``/clock`` if a tick is due at ``now``; returns the monotonic time of the next tick."""
        clock, period = self.clock, self.period
        assert clock is not None and period is not None
        due = clock.last_tick_s + period
        if now >= due:
            self._publish_clock(clock.bag_time(now))
            clock.last_tick_s = now
            due = now + period
        return due
