"""The frame assembler without DDS: pairing, the odometry wait, the first inputs' wait, restarts, stragglers."""
from __future__ import annotations

from typing import Any

from stmot_ros.node.assembler import RESTART_GRACE_S, FrameAssembler
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from test.node.fakes import FakeCalibration, FakeClock

MS = 1_000_000
T0 = 1_700_000_000_000 * MS


class Run:
    """An assembler whose frames and restarts are recorded."""

    def __init__(self, calibration: FakeCalibration | None = None, **settings: Any) -> None:
        self.clock, self.stats = FakeClock(), NodeStats()
        self.calibration = calibration or FakeCalibration()
        self.frames: list[tuple[int, str, str]] = []
        self.restarts: list[tuple[str, int]] = []
        self.events: list[str] = []  # image names and restart reasons, in the order they were handed over
        self.a: FrameAssembler[str, str] = FrameAssembler(
            NodeSettings(**settings), self.calibration, self.stats, self._frame, self._restart, self.clock)

    def _frame(self, stamp: int, image: str, dets: str) -> None:
        self.frames.append((stamp, image, dets))
        self.events.append(image)

    def _restart(self, reason: str, stamp_ns: int) -> None:
        self.restarts.append((reason, stamp_ns))
        self.events.append(reason)

    def frame(self, k: int, period_ms: int = 40) -> None:
        stamp = T0 + k * period_ms * MS
        self.a.add_image(stamp, f"i{k}")
        self.a.add_detections(stamp, f"d{k}")

    def stamps(self) -> list[int]:
        return [(s - T0) // (40 * MS) for s, _, _ in self.frames]


def test_pairs_go_at_once_without_calibration() -> None:
    run = Run(calibrate=False)
    run.a.add_detections(T0, "d0")
    assert run.frames == []
    run.a.add_image(T0, "i0")
    run.frame(1)
    assert run.frames == [(T0, "i0", "d0"), (T0 + 40 * MS, "i1", "d1")] and run.a.waiting == 0
    assert run.a.counters.paired == 2


def test_a_frame_waits_for_the_odometry_after_its_stamp_until_odom_wait() -> None:
    cal = FakeCalibration(newest_odom_ns=T0 - MS)
    run = Run(cal, odom_wait=0.1)
    run.frame(0)
    assert run.frames == [] and run.a.waiting == 1          # odometry is behind the frame: it waits
    cal.newest_odom_ns = T0 + 10 * MS
    run.a.release()
    assert run.stamps() == [0] and run.stats.odom_timeouts == 0   # the odometry came: interpolated
    run.frame(1)
    run.clock.t += 0.099
    run.a.release()
    assert run.stamps() == [0]
    run.clock.t += 0.002                                      # odom_wait over: it goes, counted
    run.a.release()
    assert run.stamps() == [0, 1] and run.stats.odom_timeouts == 1


def test_no_more_than_sync_queue_frames_wait() -> None:
    run = Run(FakeCalibration(newest_odom_ns=T0 - MS), odom_wait=5.0, sync_queue=3)
    for k in range(5):
        run.frame(k)
    assert run.stamps() == [0, 1] and run.a.waiting == 3      # the oldest go, in order, when the queue is full
    run.a.release(force=True)
    assert run.stamps() == [0, 1, 2, 3, 4]


def test_the_first_inputs_are_waited_for_once() -> None:
    cal = FakeCalibration(first_inputs=False)
    run = Run(cal, odom_wait=0.1)
    run.frame(0)
    assert run.frames == []
    run.clock.t += 0.2
    run.a.release()
    assert run.stamps() == [0] and run.stats.first_inputs_timeouts == 1
    run.frame(1)                                              # they never came: no frame waits for them again
    assert run.stamps() == [0, 1] and run.stats.first_inputs_timeouts == 1


def test_after_the_first_inputs_wait_frames_still_wait_for_odometry() -> None:
    """An input that never comes (a stack without /tf_static: no camera mount) ends the first inputs' wait,
    not the odometry wait of every later frame."""
    cal = FakeCalibration(first_inputs=False, newest_odom_ns=T0)
    run = Run(cal, odom_wait=0.1)
    run.frame(0)
    run.clock.t += 0.2
    run.a.release()
    assert run.stamps() == [0] and run.stats.first_inputs_timeouts == 1
    run.frame(1)                                              # odometry is behind frame 1: it waits
    assert run.stamps() == [0] and run.a.waiting == 1
    run.clock.t += 0.2
    run.a.release()
    assert run.stamps() == [0, 1] and run.stats.odom_timeouts == 1 and run.stats.first_inputs_timeouts == 1


def test_zero_odom_wait_never_waits() -> None:
    run = Run(FakeCalibration(first_inputs=False), odom_wait=0.0)
    run.frame(0)
    assert run.stamps() == [0]


def test_time_going_back_restarts_after_the_frames_waiting() -> None:
    cal = FakeCalibration(newest_odom_ns=T0 + 102 * 40 * MS)
    run = Run(cal, odom_wait=0.1)
    for k in range(100, 104):
        run.frame(k)
    assert run.stamps() == [100, 101, 102] and run.a.waiting == 1  # 103 waits for its odometry
    cal.newest_odom_ns = None
    run.frame(0)  # 4.08 s before the last frame processed (102)
    assert run.events[3] == "i103" and run.events[4].startswith("time went backwards (4.08 s): the source restarted")
    assert run.events[5:] == ["i0"] and run.a.counters.late == 0   # the new stream pairs afresh
    assert run.restarts[0][1] == T0                                 # with the new stream's first stamp
    run.frame(1)
    assert run.events[-1] == "i1" and len(run.restarts) == 1


def test_stragglers_of_the_old_stream_are_dropped_for_a_while() -> None:
    run = Run(calibrate=False)
    for k in range(100, 103):
        run.frame(k)
    run.frame(0)
    assert len(run.restarts) == 1 and run.stamps() == [100, 101, 102, 0]
    run.frame(103)                                            # sent before the restart, arrived after it
    assert run.stats.dropped == {"stale_after_reset": 2} and run.stamps()[-1] == 0
    run.frame(1)
    assert run.stamps()[-1] == 1
    run.clock.t += RESTART_GRACE_S + 0.01                     # the grace period is over: a jump forward is new
    run.frame(104)
    assert run.stamps()[-1] == 104 and len(run.restarts) == 1



def test_without_images_each_detection_array_is_a_frame() -> None:
    """images=False: a detection array goes at once (image None) without calibration; images offered are
    ignored; late arrays are counted."""
    clock, stats = FakeClock(), NodeStats()
    frames: list[tuple[int, Any, str]] = []
    a: FrameAssembler[str, str] = FrameAssembler(NodeSettings(calibrate=False), FakeCalibration(), stats,
                                                 lambda t, i, d: frames.append((t, i, d)), lambda r, t: None,
                                                 clock, images=False)
    a.add_image(T0, "i0")
    assert frames == []
    a.add_detections(T0, "d0")
    a.add_detections(T0 + 40 * MS, "d1")
    a.add_detections(T0 + 20 * MS, "late")
    assert frames == [(T0, None, "d0"), (T0 + 40 * MS, None, "d1")]
    assert a.counters.paired == 2 and a.counters.late == 1 and a.counters.unpaired_images == 0


def test_without_images_a_frame_still_waits_for_its_odometry() -> None:
    """The odometry wait and the first inputs' wait apply to detection arrays alone as to pairs."""
    cal = FakeCalibration(newest_odom_ns=T0 - MS)
    clock, stats = FakeClock(), NodeStats()
    frames: list[int] = []
    a: FrameAssembler[str, str] = FrameAssembler(NodeSettings(odom_wait=0.1), cal, stats,
                                                 lambda t, i, d: frames.append(t), lambda r, t: None, clock,
                                                 images=False)
    a.add_detections(T0, "d0")
    assert frames == [] and a.waiting == 1
    cal.newest_odom_ns = T0 + 10 * MS
    a.release()
    assert frames == [T0] and stats.odom_timeouts == 0
    a.add_detections(T0 + 40 * MS, "d1")
    clock.t += 0.11
    a.release()
    assert frames == [T0, T0 + 40 * MS] and stats.odom_timeouts == 1
    a.add_detections(T0 - 4 * 1000 * MS, "restart")  # time went back 4 s: a restart, as with images
    assert frames[-1] == T0 - 4000 * MS and a.waiting == 0
