"""Warnings repeat at most once per period and per kind."""
from __future__ import annotations

from stmot_ros.node.throttle import ThrottledLog
from test.node.fakes import FakeClock, FakeLogger


def test_once_per_period_and_kind() -> None:
    clock, logger = FakeClock(), FakeLogger()
    log = ThrottledLog(logger, period_s=5.0, clock=clock)
    assert log.warning("a", "a1") and log.warning("b", "b1")   # kinds are throttled apart
    clock.t += 4.9
    assert not log.warning("a", "a2") and not log.warning("b", "b2")
    clock.t += 0.1                                              # 5 s after the first: due again
    assert log.warning("a", "a3")
    assert not log.warning("a", "a4")
    assert logger.lines["warning"] == ["a1", "b1", "a3"]
    assert log.warning("b", "b3")
    assert logger.lines["warning"][-1] == "b3"
