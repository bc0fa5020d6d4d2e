"""The pacing of a playback (:mod:`stmot_ros.replay.pacing`), on a fake monotonic clock: no ROS, no sleeping."""
from __future__ import annotations

import pytest

from stmot_ros.replay.errors import Stopped
from stmot_ros.replay.pacing import Pacer, PlaybackClock

T0 = 1_700_000_000_000_000_000  # ns: the bag's first log time
MS = 1_000_000  # ns


class FakeTime:
    """A monotonic clock that advances only when the pacer sleeps on it (``wait``), and the stop event."""

    def __init__(self) -> None:
        self.t = 100.0
        self.stopped = False
        self.sleeps: list[float] = []
        self.stop_after: int | None = None  # set the stop event during this sleep (1 = the first)

    def now(self) -> float:
        return self.t

    def is_set(self) -> bool:
        return self.stopped

    def wait(self, timeout: float | None = None) -> bool:
        assert timeout is not None and timeout >= 0
        self.sleeps.append(timeout)
        self.t += timeout
        if self.stop_after is not None and len(self.sleeps) >= self.stop_after:
            self.stopped = True
        return self.stopped


def pacer(rate: float, clock_hz: float | None = None) -> tuple[Pacer, FakeTime, list[tuple[float, int]]]:
    """A pacer on a fake clock, and the (fake time, bag time) of each /clock it publishes."""
    fake = FakeTime()
    clock: list[tuple[float, int]] = []
    return Pacer(rate, clock_hz, lambda t_ns: clock.append((fake.t, t_ns)), fake, now=fake.now), fake, clock


def test_playback_clock_maps_bag_time_to_wall_time_and_back() -> None:
    c = PlaybackClock(rate=2.0, wall_s=10.0, bag_ns=T0)
    assert c.due(T0) == 10.0
    assert c.due(T0 + 1000 * MS) == pytest.approx(10.5)  # 1 s of bag time plays in 0.5 s at rate 2
    assert c.bag_time(10.5) == pytest.approx(T0 + 1000 * MS, abs=1000)
    assert c.bag_time(c.due(T0 + 40 * MS)) == pytest.approx(T0 + 40 * MS, abs=1000)
    c.retie(20.0, T0 + 500 * MS)
    assert c.due(T0 + 500 * MS) == 20.0 and c.due(T0 + 600 * MS) == pytest.approx(20.05)


@pytest.mark.parametrize("rate", [1.0, 2.0, 0.5])
def test_messages_go_out_at_their_log_time_divided_by_the_rate(rate: float) -> None:
    p, fake, _ = pacer(rate)
    log = [T0, T0 + 40 * MS, T0 + 41 * MS, T0 + 1000 * MS]
    sent = []
    for t_ns in log:
        p.wait_until_due(t_ns)
        sent.append(fake.t)
    assert [s - sent[0] for s in sent] == pytest.approx([(t - T0) / 1e9 / rate for t in log])
    assert sent[0] == 100.0  # the first message of a pass ties the clock: it goes out at once


def test_a_late_message_goes_out_at_once() -> None:
    p, fake, _ = pacer(1.0)
    p.wait_until_due(T0)
    fake.t += 5.0  # the player was held up elsewhere
    p.wait_until_due(T0 + 40 * MS)
    assert fake.sleeps == []


def test_a_lockstep_wait_pauses_the_playback_clock() -> None:
    p, fake, _ = pacer(1.0)
    p.wait_until_due(T0)
    fake.t += 3.0  # a lockstep wait before the message at T0 + 40 ms
    p.paused(T0 + 40 * MS)
    resumed = fake.t
    p.wait_until_due(T0 + 80 * MS)
    assert fake.t == pytest.approx(resumed + 0.04)  # 40 ms after the wait, not at once


def test_clock_ticks_at_its_rate_while_sleeping_with_the_bag_time() -> None:
    p, fake, clock = pacer(1.0, clock_hz=10.0)
    p.wait_until_due(T0)
    assert clock == [(100.0, T0)]  # the first message publishes the start time
    p.wait_until_due(T0 + 1000 * MS)
    assert fake.t == pytest.approx(101.0)
    walls = [w for w, _ in clock]
    assert len(clock) in (10, 11)  # every 0.1 s over the second, the last one perhaps at its very end
    assert all(b - a == pytest.approx(0.1) for a, b in zip(walls, walls[1:]))
    assert all(t_ns == pytest.approx(T0 + (w - 100.0) * 1e9, abs=1000) for w, t_ns in clock)  # rate 1: bag = wall


def test_clock_ticks_also_when_behind_schedule() -> None:
    """No sleep happens when the playback is late; /clock still goes out before the message once due."""
    p, fake, clock = pacer(2.0, clock_hz=10.0)
    p.wait_until_due(T0)
    fake.t += 0.5  # late
    p.wait_until_due(T0 + 10 * MS)
    assert fake.sleeps == [] and len(clock) == 1
    p.before_publish(T0 + 10 * MS)
    assert len(clock) == 2 and clock[-1][1] == pytest.approx(T0 + 1000 * MS, abs=1000)  # 0.5 s wall at rate 2
    p.before_publish(T0 + 10 * MS)  # the next tick is 0.1 s away
    assert len(clock) == 2


def test_rate_0_never_waits_and_clocks_each_new_log_time() -> None:
    p, fake, clock = pacer(0.0, clock_hz=5.0)
    for t_ns in (T0, T0, T0 + 5 * MS, T0 + 5 * MS, T0 + 9 * MS):
        p.wait_until_due(t_ns)
        p.before_publish(t_ns)
    assert fake.sleeps == [] and [t for _, t in clock] == [T0, T0 + 5 * MS, T0 + 9 * MS]
    p.start_pass()  # a loop plays the same log times again
    p.before_publish(T0)
    assert [t for _, t in clock][-1] == T0 and len(clock) == 4


def test_no_clock_without_clock_hz() -> None:
    p, fake, clock = pacer(1.0)
    p.wait_until_due(T0)
    p.wait_until_due(T0 + 500 * MS)
    p.before_publish(T0 + 500 * MS)
    assert clock == [] and fake.sleeps == [pytest.approx(0.5)]  # one sleep, not cut into clock ticks


def test_stop_ends_a_sleep_with_stopped() -> None:
    p, fake, _ = pacer(1.0, clock_hz=10.0)
    p.wait_until_due(T0)
    fake.stop_after = 2
    with pytest.raises(Stopped):
        p.wait_until_due(T0 + 10_000 * MS)
    assert fake.t == pytest.approx(100.2)  # stopped at the second 0.1 s step, not after 10 s
    with pytest.raises(Stopped):  # stopped: even a message that is due does not go out
        p.wait_until_due(T0)


def test_each_pass_ties_the_clock_again() -> None:
    p, fake, _ = pacer(1.0)
    p.wait_until_due(T0)
    p.wait_until_due(T0 + 200 * MS)
    p.start_pass()
    start = fake.t
    p.wait_until_due(T0)  # the same first log time: at once
    assert fake.t == start
    p.wait_until_due(T0 + 200 * MS)
    assert fake.t == pytest.approx(start + 0.2)
