"""The node's inputs read from their bytes: images decoded on arrival, detections, what is rejected (no DDS)."""
from __future__ import annotations

import cv2
import numpy as np

from msg_adapters.cdr import Detection2DArrayEncoder, bgr8_image_cdr, compressed_image_cdr
from stmot_ros.node.inputs import InputReader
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
