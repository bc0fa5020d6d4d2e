"""The stamp synchronizer: exact and slop pairing, ordering, bounded buffers, counting of the unpaired."""
from __future__ import annotations

from stmot_ros.node.sync import StampSynchronizer

MS = 1_000_000


def test_exact_pairs_in_either_arrival_order() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=0)
    assert s.add_image(100, "i1") == []
    assert s.add_detections(100, "d1") == [(100, "i1", "d1")]
    assert s.add_detections(200, "d2") == []
    assert s.add_image(200, "i2") == [(200, "i2", "d2")]
    assert s.counters.paired == 2


def test_slop_pairs_nearest_within_tolerance() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=5 * MS)
    s.add_image(100 * MS, "a")
    s.add_image(140 * MS, "b")
    assert s.add_detections(103 * MS, "d") == [(100 * MS, "a", "d")]
    assert s.add_detections(150 * MS, "e") == []  # 10 ms away from b: beyond the slop


def test_unpaired_are_dropped_and_counted() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=0)
    s.add_image(1, "i1")
    s.add_image(2, "i2")         # detections of 1 never come
    assert s.add_detections(2, "d2") == [(2, "i2", "d2")]
    assert s.counters.unpaired_images == 1
    s.add_detections(3, "d3")     # its image never comes
    s.add_image(4, "i4")
    s.add_detections(4, "d4")
    assert s.counters.unpaired_detections == 1
    assert s.counters.paired == 2


def test_late_messages_are_not_released_out_of_order() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=0)
    s.add_image(10, "i10")
    s.add_detections(10, "d10")
    assert s.add_image(5, "old") == []
    assert s.counters.late == 1


def test_buffers_are_bounded() -> None:
    s: StampSynchronizer[int, int] = StampSynchronizer(slop_ns=0, capacity=3)
    for k in range(10):
        s.add_image(k, k)
    assert len(s._images.items) <= 3 and s.counters.overflow == 7


def test_reset_forgets_order() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=0)
    s.add_image(10, "a")
    s.add_detections(10, "b")
    s.reset()
    s.add_image(5, "c")
    assert s.add_detections(5, "d") == [(5, "c", "d")]


def test_without_images_each_array_is_a_frame_in_stamp_order() -> None:
    s: StampSynchronizer[str, str] = StampSynchronizer(slop_ns=0)
    assert s.add_alone(10, "d10") == [(10, None, "d10")]
    assert s.add_alone(20, "d20") == [(20, None, "d20")]
    assert s.add_alone(20, "again") == [] and s.add_alone(15, "old") == []  # not newer than the last frame
    assert (s.counters.paired, s.counters.late, s.counters.unpaired_detections) == (2, 2, 0)
