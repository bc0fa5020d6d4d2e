"""Direct CDR reader of ``vision_msgs/msg/Detection2DArray``: the rows a node needs, from the serialized bytes.

The mirror of :class:`msg_adapters.cdr.Detection2DArrayEncoder` for the node's hot path: rclpy turns every
Detection2D into Python objects (a header, a result with a 36-float covariance, a box; ~0.4 ms for ten
detections) although the tracker needs four floats and a score of each. :func:`detection_rows_from_cdr` reads
those from the bytes a ``raw=True`` subscription hands over (or a bag's record) in ~2 us per detection and gives
the same :class:`~msg_adapters.vision.DetectionRows` as :func:`~msg_adapters.vision.valid_detection_rows` does
for the deserialized message (``test/msg_adapters/test_cdr_reader.py`` checks this on random messages).

Format: an encapsulation header (``00 01``: CDR little endian, ``00 00``: big endian; XCDR1), then classic
alignment relative to the end of that header, as rmw_fastrtps and rosbags write it.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from msg_adapters.errors import AdapterError
from msg_adapters.vision import DetectionRows

_POSE_WITH_COVARIANCE = 8 * (3 + 4 + 36)  # position, orientation, covariance: float64
_BBOX_DOUBLES = 5                         # center.position.x, .y, center.theta, size_x, size_y


class _Cursor:
    """Reads CDR primitives from ``data`` at ``pos`` (an offset from the CDR origin, after the 4-byte header)."""

    __slots__ = ("data", "pos", "end", "u32", "stamp", "f64", "bbox")

    def __init__(self, data: bytes | bytearray | memoryview, little: bool) -> None:
        self.data = memoryview(data)[4:]
        self.pos = 0
        self.end = len(self.data)
        e = "<" if little else ">"
        self.u32, self.stamp = struct.Struct(e + "I"), struct.Struct(e + "iI")
        self.f64, self.bbox = struct.Struct(e + "d"), struct.Struct(e + f"{_BBOX_DOUBLES}d")

    def _take(self, st: struct.Struct, align: int) -> tuple:
        self.pos += -self.pos % align
        if self.pos + st.size > self.end:
            raise AdapterError(f"Detection2DArray: truncated at byte {self.pos + 4} of {self.end + 4}")
        out = st.unpack_from(self.data, self.pos)
        self.pos += st.size
        return out

    def count(self, what: str, min_size: int) -> int:
        (n,) = self._take(self.u32, 4)
        if n * min_size > self.end - self.pos:
            raise AdapterError(f"Detection2DArray: {what} count {n} at byte {self.pos} exceeds the message "
                               f"({self.end + 4} bytes)")
        return n

    def string(self, what: str) -> str:
        n = self.count(what, 1)
        if n == 0:
            raise AdapterError(f"Detection2DArray: {what} at byte {self.pos} has no terminating NUL")
        raw = bytes(self.data[self.pos:self.pos + n - 1])
        self.pos += n
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise AdapterError(f"Detection2DArray: {what} at byte {self.pos - n + 4} is not UTF-8: {e}") from None

    def skip(self, nbytes: int, align: int) -> None:
        self.pos += -self.pos % align
        if self.pos + nbytes > self.end:
            raise AdapterError(f"Detection2DArray: truncated at byte {self.pos + 4} of {self.end + 4}")
        self.pos += nbytes


def _cursor(data: bytes | bytearray | memoryview) -> _Cursor:
    head = bytes(memoryview(data)[:4])
    if len(head) < 4 or head[0] != 0 or head[1] not in (0, 1):
        raise AdapterError(f"Detection2DArray: not a CDR message (encapsulation header {head.hex() or 'missing'})")
    return _Cursor(data, little=head[1] == 1)


def detection_rows_from_cdr(data: bytes | bytearray | memoryview) -> tuple[DetectionRows, int]:
    """The valid rows of a serialized ``vision_msgs/msg/Detection2DArray`` and how many detections were left out.

    Boxes are tlwh pixels (from centre/size); a detection is left out when its box is non-finite or not of
    positive size, or its score (``results[0]``) is not finite; one without results has score 0 and class ``""``
    (as :func:`~msg_adapters.vision.valid_detection_rows`). ``data`` is not modified. AdapterError, naming the
    byte offset, when the bytes are not a complete Detection2DArray.
    """
    c = _cursor(data)
    sec, nanosec = c._take(c.stamp, 4)
    frame_id = c.string("header.frame_id")
    n = c.count("detections", 4 + 4 + 4 + 4 + 8 * _BBOX_DOUBLES + 4)
    boxes: list[tuple[float, float, float, float]] = []
    scores: list[float] = []
    class_ids: list[str] = []
    ids: list[str] = []
    for i in range(n):
        c.skip(8, 4)                                   # header.stamp
        c.string(f"detections[{i}].header.frame_id")
        k = c.count(f"detections[{i}].results", 4 + 8 + _POSE_WITH_COVARIANCE)
        score, class_id = 0.0, ""
        for j in range(k):
            name = c.string(f"detections[{i}].results[{j}].hypothesis.class_id")
            (value,) = c._take(c.f64, 8)
            c.skip(_POSE_WITH_COVARIANCE, 8)
            if j == 0:
                score, class_id = value, name
        cx, cy, _theta, w, h = c._take(c.bbox, 8)
        ident = c.string(f"detections[{i}].id")
        box = (cx - w / 2.0, cy - h / 2.0, w, h)
        if all(math.isfinite(v) for v in box) and w > 0 and h > 0 and math.isfinite(score):
            boxes.append(box)
            scores.append(score)
            class_ids.append(class_id)
            ids.append(ident)
    stamp_ns = sec * 1_000_000_000 + nanosec
    rows = DetectionRows(stamp_ns, frame_id, np.array(boxes, dtype=np.float64).reshape(-1, 4),
                         np.array(scores, dtype=np.float64), tuple(class_ids), tuple(ids))
    return rows, n - len(boxes)

