"""The node's per-frame inputs read from their serialized bytes: images (decoded) and detections (no rclpy).

The image and detections subscriptions hand over CDR bytes (``raw=True``); :class:`InputReader` reads them with
:mod:`msg_adapters.cdr_reader`, counts each message for its input rate, and turns what cannot be read into a
dropped count and a throttled WARN instead of an exception. An image is decoded as soon as it arrives: upstream,
the detector is still busy with it, so the decoding overlaps with the detector's work, and the message's bytes
are let go at once.
"""
from __future__ import annotations

import time
from typing import Any, Callable, NamedTuple, TypeVar

import numpy as np

from msg_adapters.cdr_reader import compressed_image_from_cdr, detection_rows_from_cdr, image_from_cdr
from msg_adapters.errors import AdapterError
from msg_adapters.images import compressed_image_to_bgr, image_to_bgr
from msg_adapters.vision import DetectionRows
from stmot_ros.core.detection import Detections
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog

T = TypeVar("T")
ParsedDetections = tuple[DetectionRows, int]  # the valid rows of an array and how many were left out


class DecodedImage(NamedTuple):
    """An image as decoded on arrival: its camera frame id, BGR pixels (None when it did not decode) and the time
    reading and decoding took (s, counted in the frame's processing time)."""

    frame_id: str
    pixels: np.ndarray | None
    decode_s: float


class InputReader:
    """Reads and counts the image and detections messages; see the module docstring."""

    def __init__(self, stats: NodeStats, log: ThrottledLog, clock: Callable[[], float] = time.monotonic) -> None:
        """``clock``: monotonic s, for the input rates (``image``, ``detections``)."""
        self._stats, self._log, self._clock = stats, log, clock

    def _read(self, topic: str, read: Callable[[Any], T], raw: bytes, drop: str, what: str) -> T | None:
        """Count ``raw`` on ``topic`` and read it; None when AdapterError rejects it (dropped as ``drop``, WARN
        "``what`` rejected: ...")."""
        self._stats.tick(topic, self._clock())
        try:
            return read(raw)
        except AdapterError as e:
            self._stats.drop(drop)
            self._log.warning(drop, f"{what} rejected: {e}")
            return None

    def image(self, raw: bytes, kind: str) -> tuple[int, DecodedImage] | None:
        """(stamp ns, decoded image) of a serialized Image (``kind`` "raw") or CompressedImage ("compressed");
        None when the bytes are not one. Pixels that do not decode are None (WARN "image skipped")."""
        t0 = time.perf_counter()
        compressed = kind == "compressed"
        msg = self._read("image", compressed_image_from_cdr if compressed else image_from_cdr, raw, "bad_image",
                         "image message")
        if msg is None:
            return None
        try:
            # bgr8 stays a view of the subscription's bytes, which are the node's own
            pixels = compressed_image_to_bgr(msg) if compressed else image_to_bgr(msg, copy=False)
        except AdapterError as e:
            self._log.warning("image", f"image skipped: {e}")
            pixels = None
        return msg.stamp_ns, DecodedImage(msg.frame_id, pixels, time.perf_counter() - t0)

    def detections(self, raw: bytes) -> tuple[int, ParsedDetections] | None:
        """(stamp ns, parsed rows) of a serialized Detection2DArray; None when the bytes are not one."""
        parsed = self._read("detections", detection_rows_from_cdr, raw, "bad_detections", "detections message")
        return None if parsed is None else (parsed[0].stamp_ns, parsed)

    def tracker_detections(self, parsed: ParsedDetections) -> Detections:
        """The tracker's input of a frame's detections; the boxes left out are counted (``bad_boxes``) and warned
        about now, when the frame is processed."""
        rows, bad = parsed
        if bad:
            self._stats.drop("bad_boxes", bad)
            self._log.warning("boxes", f"{bad} detection(s) with non-finite or non-positive boxes dropped")
        return Detections(rows.boxes, rows.scores)
