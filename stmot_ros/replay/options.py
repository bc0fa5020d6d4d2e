"""``PlayOptions``: how :func:`stmot_ros.replay.player.play` plays a bag (``stmot replay``'s options).

Every field is documented in :mod:`stmot_ros.replay.player` and ``stmot replay -h``; the checks here run before
ROS starts, so bad options fail with one line naming the option.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from stmot_ros.replay.errors import ReplayError


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag; every field is documented in :mod:`stmot_ros.replay.player` and ``stmot replay -h``.

    Times are seconds; ``rate`` is a factor of the recorded speed (0 = as fast as the subscribers take it).
    """

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    remap: Mapping[str, str] = field(default_factory=dict)
    loop: bool = False
    max_loops: int | None = None        # with loop: passes before stopping (None: until stopped)
    start_offset: float = 0.0
    clock_hz: float | None = None
    wait_for_subscribers: int = 0
    wait_topics: tuple[str, ...] = ()   # published names; empty: every played topic
    wait_timeout: float = 30.0
    window: int = 4                     # rate 0 / lockstep: unacknowledged messages per topic
    ack_timeout: float = 30.0
    lockstep: bool = False
    lockstep_topic: str | None = None
    lockstep_output: str = "/tracks"
    lockstep_output_type: str | None = None  # default: the type its publishers announce
    lockstep_timeout: float = 10.0
    lockstep_ahead: int | None = None   # frames published beyond the outputs received; None: the node's output_lag
    record: Path | None = None
    record_topics: tuple[str, ...] = ()
    record_log_time: Literal["receive", "header"] = "receive"
    record_idle: float = 1.0
    record_depth: int = 100
    overwrite: bool = False
    progress: bool = False
    skip_unknown_types: bool = False   # leave out topics whose type is not installed (warning) instead of failing
    shm_profile: bool = True
    node_name: str = "stmot_replay"

    def __post_init__(self) -> None:
        checks = [
            (self.rate >= 0 and math.isfinite(self.rate), f"rate {self.rate} must be >= 0"),
            (self.start_offset >= 0, f"start offset {self.start_offset} s must be >= 0"),
            (self.clock_hz is None or self.clock_hz > 0, f"clock rate {self.clock_hz} Hz must be > 0"),
            (self.wait_for_subscribers >= 0, f"wait for {self.wait_for_subscribers} subscribers: must be >= 0"),
            (self.window >= 1, f"in-flight window {self.window} must be >= 1"),
            (min(self.wait_timeout, self.ack_timeout, self.lockstep_timeout) > 0, "timeouts must be > 0"),
            (self.lockstep_ahead is None or self.lockstep_ahead >= 0,
             f"lockstep ahead {self.lockstep_ahead} must be >= 0"),
            (self.record_idle >= 0, f"record idle time {self.record_idle} s must be >= 0"),
            (self.max_loops is None or self.max_loops >= 1, f"max loops {self.max_loops} must be >= 1"),
            (self.record is not None or not self.record_topics, "--record-topics needs --record OUT_BAG"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ReplayError(msg)
        if self.record is not None and not self.record_topics:  # what a lockstep through the node produces
            object.__setattr__(self, "record_topics", (self.lockstep_output,))

    @property
    def lossless(self) -> bool:
        """Reliable publishers with an acknowledged in-flight window (``rate == 0`` or lockstep)."""
        return self.rate == 0 or self.lockstep
