"""The node's inputs read from their bytes: images decoded on arrival, detections, what is rejected (no DDS)."""
from __future__ import annotations

import cv2
import numpy as np

from msg_adapters.cdr import Detection2DArrayEncoder, bgr8_image_cdr, compressed_image_cdr
from stmot_ros.node.inputs import InputReader, queue_delay_s
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog
from test.node.fakes import FakeClock, FakeLogger

STAMP = 1_700_000_000_040_000_000


def _reader() -> tuple[InputReader, NodeStats, FakeLogger]:
    stats, logger, clock = NodeStats(), FakeLogger(), FakeClock()
    return InputReader(stats, ThrottledLog(logger, clock=clock), clock), stats, logger


def test_images_of_both_transports() -> None:
    reader, stats, _ = _reader()
    img = np.random.default_rng(0).integers(0, 256, (24, 32, 3), dtype=np.uint8)
    stamp, raw = reader.image(b"".join(bytes(p) for p in bgr8_image_cdr(STAMP, "cam", img)), "raw")  # type: ignore[misc]
    assert stamp == STAMP and raw.frame_id == "cam" and np.array_equal(raw.pixels, img) and raw.decode_s >= 0
    ok, png = cv2.imencode(".png", img)
    got = reader.image(b"".join(compressed_image_cdr(STAMP, "cam", png.tobytes(), "png")), "compressed")
    assert got is not None and np.array_equal(got[1].pixels, img)
    assert len(stats.rates["image"]._times) == 2 and not stats.dropped


def test_bad_images_are_dropped_or_kept_without_pixels() -> None:
    reader, stats, logger = _reader()
    assert reader.image(b"\x00\x01\x00\x00" + bytes(7), "raw") is None  # not an Image
    assert stats.dropped == {"bad_image": 1} and logger.lines["warning"][0].startswith("image message rejected: Image")
    junk = b"".join(compressed_image_cdr(STAMP, "cam", b"not a jpeg", "jpeg"))
    got = reader.image(junk, "compressed")  # a message, but no picture: kept (the frame may still track)
    assert got is not None and got[1].pixels is None and got[1].frame_id == "cam"
    assert logger.lines["warning"][1].startswith("image skipped: CompressedImage")
    assert stats.dropped == {"bad_image": 1} and len(stats.rates["image"]._times) == 2


def test_detections_and_their_bad_boxes() -> None:
    reader, stats, logger = _reader()
    enc = Detection2DArrayEncoder("cam", "car")
    raw = enc.encode(STAMP, [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]], [0.5, 0.75], validate=True)
    stamp, parsed = reader.detections(raw)  # type: ignore[misc]
    assert stamp == STAMP and parsed[1] == 0
    dets = reader.tracker_detections(parsed)
    np.testing.assert_array_equal(dets.boxes, [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]])
    np.testing.assert_array_equal(dets.scores, [0.5, 0.75])
    # a box of zero width and one with NaN: left out of the rows, counted when the frame is processed
    bad = enc.encode(STAMP, np.array([[1.0, 2.0, 0.0, 4.0], [np.nan, 1.0, 1.0, 1.0], [1.0, 1.0, 2.0, 2.0]]),
                     [1.0, 1.0, 1.0], validate=False)
    _, parsed = reader.detections(bad)  # type: ignore[misc]
    assert not stats.dropped
    assert len(reader.tracker_detections(parsed)) == 1
    assert stats.dropped == {"bad_boxes": 2}
    assert logger.lines["warning"] == ["2 detection(s) with non-finite or non-positive boxes dropped"]
    assert reader.detections(raw[:-3]) is None and stats.dropped["bad_detections"] == 1
    assert logger.lines["warning"][-1].startswith("detections message rejected: Detection2DArray: ")
    assert len(stats.rates["detections"]._times) == 3


def test_outcomes_of_each_message_for_the_health_rules() -> None:
    reader, stats, _ = _reader()
    img = np.zeros((4, 4, 3), np.uint8)
    reader.image(b"".join(bytes(p) for p in bgr8_image_cdr(STAMP, "cam", img)), "raw")
    reader.image(b"\x00\x01\x00\x00" + bytes(7), "raw")
    reader.image(b"".join(compressed_image_cdr(STAMP, "cam", b"not a jpeg", "jpeg")), "compressed")
    assert len(stats.images) == 3 and stats.images.failed == 2
    assert stats.images.last_problem.startswith("image not decoded: CompressedImage")  # type: ignore[union-attr]
    enc = Detection2DArrayEncoder("cam", "car")
    reader.detections(enc.encode(STAMP, np.zeros((0, 4)), [], validate=True))  # empty: fine
    reader.detections(enc.encode(STAMP, np.array([[1.0, 2.0, 0.0, 4.0], [np.nan, 1.0, 1.0, 1.0]]), [1.0, 1.0],
                                 validate=False))
    assert stats.detections.failed == 1
    assert stats.detections.last_problem == "all 2 boxes invalid (non-finite or non-positive)"


def test_a_frame_that_waited_too_long_is_let_go_unread_and_counted_once() -> None:
    stats, logger, clock = NodeStats(), FakeLogger(), FakeClock()
    reader = InputReader(stats, ThrottledLog(logger, clock=clock), clock, NodeSettings(max_queue_delay=0.5))
    raw = b"".join(bytes(p) for p in bgr8_image_cdr(STAMP, "cam", np.zeros((4, 4, 3), np.uint8)))
    dets = Detection2DArrayEncoder("cam", "car").encode(STAMP, [[1.0, 2.0, 3.0, 4.0]], [0.5])
    assert reader.image(raw, "raw", queued_s=0.4) is not None and reader.detections(dets, queued_s=0.4) is not None
    assert reader.image(raw, "raw", queued_s=0.6) is None    # came while the node was busy: not decoded
    assert reader.detections(b"not even read", queued_s=0.7) is None  # nor parsed
    assert stats.dropped == {"overload": 1} and stats.recent_overload_drops == 1
    assert len(stats.rates["image"]._times) == 2 and len(stats.rates["detections"]._times) == 2  # still counted
    assert len(stats.images) == 1 and len(stats.detections) == 1  # not rejections
    assert logger.lines["warning"] == ["overloaded: a frame waited 0.70 s for the node (max_queue_delay 0.5 s): "
                                       "dropped unprocessed to keep latency bounded (1 so far)"]
    never = InputReader(stats, ThrottledLog(logger, clock=clock), clock, NodeSettings(max_queue_delay=0.0))
    assert never.detections(dets, queued_s=30.0) is not None  # 0: never let go


def test_queue_delay_behind_frames_from_the_reception_stamp() -> None:
    now, ms = 10_000_000_000, 1_000_000
    info = {"received_timestamp": now - 300 * ms}
    assert queue_delay_s(info, 0, now, now - 10 * ms) == 0.3              # a frame was processed meanwhile
    assert queue_delay_s(info, now - 100 * ms, now, now - 10 * ms) == 0.1  # received during the start-up
    assert queue_delay_s(info, 0, now, now - 400 * ms) == 0.0  # came after the last frame: waited for no frame
    assert queue_delay_s(info, 0, now, 0) == 0.0               # no frame yet (start-up, a stalled machine)
    assert queue_delay_s({"received_timestamp": 0}, 0, now, now) == 0.0 and queue_delay_s(None, 0, now, now) == 0.0


def test_the_period_of_the_arrays_from_their_reception_else_their_stamps() -> None:
    reader, stats, _ = _reader()
    enc = Detection2DArrayEncoder("cam", "car")
    for k in range(4):  # stamps 40 ms apart, received 20 ms apart (a replay at rate 2)
        reader.detections(enc.encode(STAMP + k * 40_000_000, np.zeros((0, 4)), []), received_ns=k * 20_000_000 + 1)
    assert stats.period.seconds() == 0.02
    reader, stats, _ = _reader()
    for k in range(4):
        reader.detections(enc.encode(STAMP + k * 40_000_000, np.zeros((0, 4)), []))
    assert stats.period.seconds() == 0.04


def test_each_detection_keeps_its_class_id_as_its_label() -> None:
    """results[0].hypothesis.class_id becomes the tracker's label; a detection without one is of the node's
    class_id (so it is tracked as the class it is published as, and as stmot track labels MOT detections)."""
    reader, _, _ = _reader()
    enc = Detection2DArrayEncoder("cam", "car")
    boxes = [[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0], [9.0, 9.0, 2.0, 2.0]]

    def labels(class_ids: list[str]) -> list[str]:
        got = reader.detections(enc.encode(STAMP, boxes, [1.0, 2.0, 3.0], class_ids=class_ids))
        assert got is not None
        dets = reader.tracker_detections(got[1])
        assert dets.labels is not None and dets.labels.dtype == object and dets.labels.shape == (3,)
        return list(dets.labels)
    default = reader.settings.class_id
    assert labels(["car", "cyclist", "car"]) == ["car", "cyclist", "car"]
    assert labels(["", "", ""]) == [default] * 3
    assert labels(["", "car", ""]) == [default, "car", default]
    _, parsed = reader.detections(enc.encode(STAMP, np.zeros((0, 4)), []))  # type: ignore[misc]
    empty = reader.tracker_detections(parsed)
    assert len(empty) == 0 and empty.labels is not None and empty.labels.shape == (0,)


def test_the_detections_of_an_image_let_go_for_overload_go_with_it() -> None:
    """The image waited 0.6 s (let go), its detections 0.1 s (a frame ended between the two arrivals): the frame
    is dropped whole, counted once, so no half of it is left unpaired; the next frame passes; an image let go whose
    detections never come is forgotten once a later frame's detections come, and at a restart."""
    stats, logger, clock = NodeStats(), FakeLogger(), FakeClock()
    reader = InputReader(stats, ThrottledLog(logger, clock=clock), clock, NodeSettings(max_queue_delay=0.5))
    enc = Detection2DArrayEncoder("cam", "car")

    def image(stamp: int) -> bytes:
        return b"".join(bytes(p) for p in bgr8_image_cdr(stamp, "cam", np.zeros((4, 4, 3), np.uint8)))

    assert reader.image(image(STAMP), "raw", queued_s=0.6) is None
    assert reader.detections(enc.encode(STAMP, [[1.0, 2.0, 3.0, 4.0]], [0.5]), queued_s=0.1) is None
    assert stats.dropped == {"overload": 1} and len(stats.rates["detections"]._times) == 1
    assert logger.lines["warning"][-1].startswith("overloaded: a frame waited 0.60 s for the node")
    later = STAMP + 40_000_000
    assert reader.image(image(later), "raw") is not None
    assert reader.detections(enc.encode(later, [[1.0, 2.0, 3.0, 4.0]], [0.5])) is not None
    assert reader.image(image(STAMP), "raw", queued_s=0.6) is None  # its detections are lost
    assert reader.detections(enc.encode(later, [[1.0, 2.0, 3.0, 4.0]], [0.5])) is not None  # a later frame's
    assert reader.detections(enc.encode(STAMP, [[1.0, 2.0, 3.0, 4.0]], [0.5])) is not None  # forgotten
    assert reader.image(image(later), "raw", queued_s=0.6) is None
    reader.reset()
    assert reader.detections(enc.encode(later, [[1.0, 2.0, 3.0, 4.0]], [0.5])) is not None
    assert stats.dropped == {"overload": 1}
