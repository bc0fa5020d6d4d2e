"""The node's per-frame inputs read from their serialized bytes: images (decoded) and detections (no rclpy).

The image and detections subscriptions hand over CDR bytes (``raw=True``); :class:`InputReader` reads them with
:mod:`msg_adapters.cdr_reader`, counts each message for its input rate, and turns what cannot be read into a
dropped count and a throttled WARN instead of an exception. An image is decoded as soon as it arrives: upstream,
the detector is still busy with it, so the decoding overlaps with the detector's work, and the message's bytes
are let go at once.

Overload: a message that waited in its subscription queue behind the node's work on earlier frames
(:func:`queue_delay_s`, from the middleware's reception stamp) longer than ``max_queue_delay`` came faster than
the node tracks. It
is counted for its input rate and let go unread - its frame is dropped unprocessed, counted once (by its
detection array) as ``dropped_overload`` with a throttled WARN; the detection array of an image let go so goes
with it, even when it did not wait as long itself (only its header stamp is read), so that no half of a frame is
left unpaired - so that the node catches up with the stream
at once (a late frame costs no decoding, no parsing of its boxes and no tracking) instead of tracking ever
older frames. What happened to each message read goes into ``stats.images`` / ``stats.detections`` for the
health rules: None, or why it was rejected (an array whose every box is invalid counts as rejected).
"""
from __future__ import annotations

import time
from collections import deque
from collections.abc import Mapping
from typing import Any, Callable, NamedTuple, TypeVar

import numpy as np

from msg_adapters.cdr_reader import compressed_image_from_cdr, detection_rows_from_cdr, header_stamp_ns, image_from_cdr
from msg_adapters.errors import AdapterError
from msg_adapters.images import compressed_image_to_bgr, image_to_bgr
from msg_adapters.vision import DetectionRows
from stmot_ros.core.detection import Detections
from stmot_ros.node.params import NodeSettings
from stmot_ros.node.stats import NodeStats
from stmot_ros.node.throttle import ThrottledLog

T = TypeVar("T")
LET_GO_KEPT = 64  # stamps of the images let go for overload kept, for their detection arrays


class ParsedDetections(NamedTuple):
    """A detection array as read on arrival: its valid rows and how many boxes were left out."""

    rows: DetectionRows
    bad: int


class DecodedImage(NamedTuple):
    """An image as decoded on arrival: its camera frame id, BGR pixels (None when it did not decode) and the time
    reading and decoding took (s, counted in the frame's processing time)."""

    frame_id: str
    pixels: np.ndarray | None
    decode_s: float


def received_ns(info: Mapping[str, Any] | None) -> int:
    """The middleware's reception time of a message (rclpy's message info ``received_timestamp``, system clock
    ns); 0 when it gives none."""
    return int(info.get("received_timestamp", 0)) if info else 0


def queue_delay_s(info: Mapping[str, Any] | None, ready_ns: int, now_ns: int, busy_end_ns: int) -> float:
    """Seconds a message waited in its subscription queue behind the node's work on frames: from its reception
    by the middleware (rclpy's message info ``received_timestamp``, system clock ns) or from ``ready_ns`` (when
    the node began taking messages) if later, to ``now_ns``; 0 when it came after the last frame's processing
    ended (``busy_end_ns``: it did not wait behind a frame, whatever else delayed it - a start-up, a stalled
    machine, a lockstep player that sends a frame once the last one is out) and when the middleware gives no
    reception time."""
    received = received_ns(info)
    if received <= 0 or received >= busy_end_ns:
        return 0.0
    return max(0, now_ns - max(received, ready_ns)) / 1e9


def too_late(queued_s: float, settings: NodeSettings) -> bool:
    """Whether a message that waited ``queued_s`` (s) is let go unread, its frame dropped (overload)."""
    return 0 < settings.max_queue_delay < queued_s


class InputReader:
    """Reads and counts the image and detections messages; see the module docstring."""

    def __init__(self, stats: NodeStats, log: ThrottledLog, clock: Callable[[], float] = time.monotonic,
                 settings: NodeSettings | None = None) -> None:
        """``clock``: monotonic s, for the input rates (``image``, ``detections``); ``settings``: read for
        ``max_queue_delay`` at each message."""
        self._stats, self._log, self._clock = stats, log, clock
        self.settings = settings or NodeSettings()
        self._images_let_go: deque[tuple[int, float]] = deque(maxlen=LET_GO_KEPT)  # (stamp ns, s it waited)

    def _read(self, topic: str, read: Callable[[Any], T], raw: bytes, drop: str, what: str) -> T | None:
        """Count ``raw`` on ``topic`` and read it; None when AdapterError rejects it (dropped as ``drop``, WARN
        "``what`` rejected: ...", the reason in the topic's recent outcomes)."""
        self._stats.tick(topic, self._clock())
        try:
            return read(raw)
        except AdapterError as e:
            self._stats.drop(drop)
            self._log.warning(drop, f"{what} rejected: {e}")
            (self._stats.images if topic == "image" else self._stats.detections).add(f"{what} rejected: {e}")
            return None

    def _late(self, topic: str, queued_s: float) -> bool:
        """True (the message counted for ``topic``'s rate, nothing else) when it waited too long (overload)."""
        if not too_late(queued_s, self.settings):
            return False
        self._stats.tick(topic, self._clock())
        return True

    def image(self, raw: bytes, kind: str, queued_s: float = 0.0) -> tuple[int, DecodedImage] | None:
        """(stamp ns, decoded image) of a serialized Image (``kind`` "raw") or CompressedImage ("compressed")
        that waited ``queued_s`` in its queue; None when the bytes are not one, or it waited too long. Pixels
        that do not decode are None (WARN "image skipped")."""
        if self._late("image", queued_s):
            stamp = header_stamp_ns(raw)
            if stamp is not None:
                self._images_let_go.append((stamp, queued_s))  # its frame is counted with its detections
            return None
        t0 = time.perf_counter()
        compressed = kind == "compressed"
        msg = self._read("image", compressed_image_from_cdr if compressed else image_from_cdr, raw, "bad_image",
                         "image message")
        if msg is None:
            return None
        try:
            # bgr8 stays a view of the subscription's bytes, which are the node's own
            pixels = compressed_image_to_bgr(msg) if compressed else image_to_bgr(msg, copy=False)
            self._stats.images.add(None)
        except AdapterError as e:
            self._log.warning("image", f"image skipped: {e}")
            self._stats.images.add(f"image not decoded: {e}")
            pixels = None
        return msg.stamp_ns, DecodedImage(msg.frame_id, pixels, time.perf_counter() - t0)

    def detections(self, raw: bytes, queued_s: float = 0.0,
                   received_ns: int = 0) -> tuple[int, ParsedDetections] | None:
        """(stamp ns, parsed rows) of a serialized Detection2DArray received at ``received_ns`` (system clock, 0:
        unknown) that waited ``queued_s`` in its queue; None when the bytes are not one, or it waited too long
        (its frame dropped: ``overload``, WARN). Its reception time (else its stamp) goes into
        ``stats.period``."""
        if received_ns > 0:
            self._stats.period.add(received_ns)
        image_let_go = self._take_image_let_go(raw) if self._images_let_go else None
        if self._late("detections", queued_s):
            return self._drop_frame(queued_s)
        if image_let_go is not None:  # its image was let go: the frame goes, counted now
            self._stats.tick("detections", self._clock())
            return self._drop_frame(image_let_go)
        parsed = self._read("detections", detection_rows_from_cdr, raw, "bad_detections", "detections message")
        if parsed is None:
            return None
        rows, bad = parsed
        if received_ns <= 0:
            self._stats.period.add(rows.stamp_ns)
        self._stats.detections.add(f"all {bad} boxes invalid (non-finite or non-positive)"
                                   if bad and not len(rows.boxes) else None)
        return rows.stamp_ns, ParsedDetections(rows, bad)

    def _take_image_let_go(self, raw: bytes) -> float | None:
        """How long the image of ``raw``'s frame waited when it was let go for overload (and forget it), None when
        it was not; the images let go of older frames are forgotten too (their detections no longer come)."""
        stamp = header_stamp_ns(raw)
        if stamp is None:
            return None
        waited = next((s for t, s in self._images_let_go if t == stamp), None)
        kept = [(t, s) for t, s in self._images_let_go if t > stamp]
        self._images_let_go.clear()
        self._images_let_go.extend(kept)
        return waited

    def reset(self) -> None:
        """The source restarted: the images let go belong to the stream before."""
        self._images_let_go.clear()

    def _drop_frame(self, queued_s: float) -> None:
        """A frame dropped unprocessed for overload (one of its messages waited ``queued_s``): counted, WARN."""
        self._stats.overload_drop()
        self._log.warning("overload", f"overloaded: a frame waited {queued_s:.2f} s for the node "
                          f"(max_queue_delay {self.settings.max_queue_delay} s): dropped unprocessed to keep "
                          f"latency bounded ({self._stats.dropped['overload']} so far)")
        return None

    def tracker_detections(self, parsed: ParsedDetections) -> Detections:
        """The tracker's input of a frame's detections, each with its class id (``results[0].hypothesis.class_id``)
        as its label, or the node's ``class_id`` where it has none (``""`` or no result: tracked and published
        as that class, as ``stmot track`` labels MOTChallenge detections). The boxes left out are counted
        (``bad_boxes``) and warned about now, when the frame is processed."""
        rows, bad = parsed
        if bad:
            self._stats.drop("bad_boxes", bad)
            self._log.warning("boxes", f"{bad} detection(s) with non-finite or non-positive boxes dropped")
        return Detections(rows.boxes, rows.scores, labels_of(rows.class_ids, self.settings.class_id))


def labels_of(class_ids: tuple[str, ...], default: str) -> np.ndarray:
    """The tracker's labels (an (N,) object array of str) of an array's class ids, ``default`` for those
    without one."""
    labels = np.empty(len(class_ids), dtype=object)
    labels[:] = [c or default for c in class_ids]
    return labels
