"""The node's running statistics: rates, percentiles, the recent outcomes and the source's frame period."""
from __future__ import annotations

import math

from stmot_ros.node.stats import HEALTH_WINDOW, NodeStats, Percentiles, RateMeter, RecentOutcomes, StampPeriod

MS = 1_000_000


def test_rate_counts_the_intervals_within_the_window() -> None:
    meter = RateMeter(window=1.0)
    assert meter.rate(10.0) == 0.0
    for k in range(11):
        meter.tick(10.0 + k / 10)
    assert meter.rate(11.0) == 10.0
    assert meter.rate(13.0) == 0.0  # everything is older than the window: silent


def test_percentiles_of_the_last_samples_only() -> None:
    p = Percentiles(size=3)
    assert math.isnan(p.p(50))
    for v in (100.0, 1.0, 2.0, 3.0):
        p.add(v)
    assert len(p) == 3 and p.p(50) == 2.0 and p.p(100) == 3.0


def test_recent_outcomes_keep_the_window_and_the_last_reason() -> None:
    o = RecentOutcomes(size=3)
    assert len(o) == 0 and o.failed == 0 and o.last_problem is None
    o.add("a")
    o.add(None)
    o.add("b")
    assert o.failed == 2 and o.last_problem == "b"
    o.add(None)
    o.add(None)
    o.add(None)  # "a" and "b" left the window
    assert (len(o), o.failed, o.last_problem) == (3, 0, None)


def test_stamp_period_is_the_senders_even_when_messages_are_missed() -> None:
    period = StampPeriod()
    assert period.seconds() is None
    for k in (0, 1, 2, 5, 6, 7, 9, 10):  # the node missed 3, 4 and 8
        period.add(k * 40 * MS)
    assert period.seconds() == 0.04
    period.add(0)  # the source restarted: a new stream
    assert period.seconds() is None


def test_processed_and_overload_drops_share_the_recent_frames() -> None:
    stats = NodeStats()
    assert stats.recent_processing_ms() is None and stats.recent_overload_drops == 0
    for ms in (10.0, 30.0, 20.0):
        stats.processed(ms)
    stats.overload_drop()
    assert stats.frames == 3 and stats.recent_processing_ms() == 20.0 and stats.recent_overload_drops == 1
    assert stats.dropped == {"overload": 1} and len(stats.processing_ms) == 3
    for _ in range(HEALTH_WINDOW):
        stats.processed(5.0)
    assert stats.recent_overload_drops == 0 and stats.recent_processing_ms() == 5.0
