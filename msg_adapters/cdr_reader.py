"""Direct CDR readers: what the node needs of a message, read from its serialized bytes.

The node subscribes to images and detections with ``raw=True`` and reads them here, instead of having rclpy
build a Python object for every field (a Detection2D's header, results with a 36-float covariance, its box)
when the tracker needs four floats and a score of each, or copy an image's pixels into a message.

* :func:`detection_rows_from_cdr` - the valid rows of a ``vision_msgs/msg/Detection2DArray`` (the mirror of
  :class:`msg_adapters.cdr.Detection2DArrayEncoder`).
* :func:`image_from_cdr`, :func:`compressed_image_from_cdr` - the fields of a ``sensor_msgs/msg/Image`` /
  ``CompressedImage`` with ``data`` a view into the bytes; :mod:`msg_adapters.images` decodes them as it
  decodes the messages.

``test/msg_adapters/test_cdr_reader.py`` checks them against the messages rosbags and rclpy deserialize from the
same bytes. Format: an encapsulation header (``00 01``: CDR little endian, ``00 00``: big endian; XCDR1), then
classic alignment relative to the end of that header, as rmw_fastrtps and rosbags write it; the layouts are
:data:`msg_adapters.layouts.ASSUMED`. Nothing here modifies ``data``; malformed bytes raise AdapterError naming
the message type, the field and its byte offset.
"""
from __future__ import annotations

import math
import struct
from typing import Any, NamedTuple

import numpy as np

from msg_adapters.common import NS_PER_S
from msg_adapters.errors import AdapterError
from msg_adapters.vision import DetectionRows

_POSE_WITH_COVARIANCE = 8 * (3 + 4 + 36)  # position, orientation, covariance: float64
_BBOX_DOUBLES = 5                         # center.position.x, .y, center.theta, size_x, size_y
_DETECTION_MIN = 4 + 4 + 4 + 4 + 8 * _BBOX_DOUBLES + 4  # stamp, frame_id, results, bbox, id: the least bytes
_RESULT_MIN = 4 + 8 + _POSE_WITH_COVARIANCE


class _Order:
    """The structs of one byte order."""

    __slots__ = ("u32", "stamp", "f64", "bbox")

    def __init__(self, e: str) -> None:
        self.u32, self.stamp = struct.Struct(e + "I"), struct.Struct(e + "iI")
        self.f64, self.bbox = struct.Struct(e + "d"), struct.Struct(e + f"{_BBOX_DOUBLES}d")


_ORDERS = {1: _Order("<"), 0: _Order(">")}  # by the second byte of the encapsulation header


class _Bad(Exception):
    """A read failed at ``pos`` (offset from the CDR origin); ``problem`` is said after the field's name."""

    def __init__(self, pos: int, problem: str) -> None:
        super().__init__(problem)
        self.pos, self.problem = pos, problem


def _string(data: memoryview, pos: int, end: int, u32: Any) -> tuple[str, int]:
    """The string at ``pos`` (4-aligned length incl. NUL, bytes) and the offset after it."""
    pos += -pos % 4
    if pos + 4 > end:
        raise _Bad(pos, "truncated")
    (n,) = u32(data, pos)
    pos += 4
    if n == 0:
        raise _Bad(pos - 4, "has no terminating NUL")
    if pos + n > end:
        raise _Bad(pos - 4, f"length {n} exceeds the message")
    try:
        return str(data[pos:pos + n - 1], "utf-8"), pos + n
    except UnicodeDecodeError as e:
        raise _Bad(pos, f"is not UTF-8: {e}") from None


def _count(data: memoryview, pos: int, end: int, u32: Any, min_size: int) -> tuple[int, int]:
    """A sequence length at ``pos`` (4-aligned) that the remaining bytes can hold, and the offset after it."""
    pos += -pos % 4
    if pos + 4 > end:
        raise _Bad(pos, "truncated")
    (n,) = u32(data, pos)
    if n * min_size > end - pos - 4:
        raise _Bad(pos, f"count {n} exceeds the message")
    return n, pos + 4


def _open(data: bytes | bytearray | memoryview, what: str) -> tuple[_Order, memoryview]:
    """The byte order's structs and the bytes after the encapsulation header."""
    view = memoryview(data)
    head = bytes(view[:4])
    if len(head) < 4 or head[0] != 0 or head[1] not in _ORDERS:
        raise AdapterError(f"{what}: not a CDR message (encapsulation header {head.hex() or 'missing'})")
    return _ORDERS[head[1]], view[4:].cast("B")


def _uint(body: memoryview, pos: int, end: int, st: struct.Struct) -> tuple[int, int]:
    """An unsigned integer of ``st`` at ``pos`` (aligned to its size) and the offset after it."""
    pos += -pos % st.size
    if pos + st.size > end:
        raise _Bad(pos, "truncated")
    return st.unpack_from(body, pos)[0], pos + st.size


def _header(body: memoryview, end: int, order: _Order) -> tuple[int, str, int]:
    """std_msgs/Header at the origin: stamp (ns), frame_id and the offset after it; _Bad names no field.

    A frame id holding NUL is rejected: the node writes it into its output, whose encoder cannot take it."""
    if end < 8:
        raise _Bad(0, "truncated")
    sec, nanosec = order.stamp.unpack_from(body, 0)
    frame_id, pos = _string(body, 8, end, order.u32.unpack_from)
    if "\x00" in frame_id:
        raise _Bad(8, "frame_id contains NUL")
    return sec * NS_PER_S + nanosec, frame_id, pos


class RawImage(NamedTuple):
    """The fields of a serialized ``sensor_msgs/msg/Image`` (the message's names): ``stamp_ns``, ``frame_id``,
    ``height``, ``width`` (px), ``encoding``, ``is_bigendian``, ``step`` (bytes per row) and ``data``, a
    read-only view into the serialized bytes."""

    stamp_ns: int
    frame_id: str
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: memoryview


class RawCompressedImage(NamedTuple):
    """The fields of a serialized ``sensor_msgs/msg/CompressedImage``: ``stamp_ns``, ``frame_id``, ``format``
    and ``data`` (the encoded file), a read-only view into the serialized bytes."""

    stamp_ns: int
    frame_id: str
    format: str
    data: memoryview


def _data(body: memoryview, pos: int, end: int, order: _Order) -> memoryview:
    n, pos = _count(body, pos, end, order.u32.unpack_from, 1)
    return body[pos:pos + n].toreadonly()


_U8 = struct.Struct("B")


def header_stamp_ns(data: bytes | bytearray | memoryview) -> int | None:
    """The header stamp (ns) of a serialized message whose first field is a std_msgs/Header, read without the
    rest; None when the bytes are not CDR or too short to hold one."""
    try:
        order, body = _open(data, "message")
    except AdapterError:
        return None
    if len(body) < 8:
        return None
    sec, nanosec = order.stamp.unpack_from(body, 0)
    return int(sec) * NS_PER_S + int(nanosec)


def image_from_cdr(data: bytes | bytearray | memoryview) -> RawImage:
    """The fields of a serialized ``sensor_msgs/msg/Image``; AdapterError when the bytes are not a complete one
    (the pixels' consistency with the sizes is :func:`msg_adapters.images.image_to_bgr`'s to check)."""
    order, body = _open(data, "Image")
    end, field = len(body), "header"
    try:
        stamp_ns, frame_id, pos = _header(body, end, order)
        field = "height"
        height, pos = _uint(body, pos, end, order.u32)
        field = "width"
        width, pos = _uint(body, pos, end, order.u32)
        field = "encoding"
        encoding, pos = _string(body, pos, end, order.u32.unpack_from)
        field = "is_bigendian"
        big, pos = _uint(body, pos, end, _U8)
        field = "step"
        step, pos = _uint(body, pos, end, order.u32)
        field = "data"
        pixels = _data(body, pos, end, order)
    except _Bad as e:
        raise AdapterError(f"Image: {field} at byte {e.pos + 4} of {end + 4}: {e.problem}") from None
    return RawImage(stamp_ns, frame_id, height, width, encoding, big, step, pixels)


def compressed_image_from_cdr(data: bytes | bytearray | memoryview) -> RawCompressedImage:
    """The fields of a serialized ``sensor_msgs/msg/CompressedImage``; AdapterError when the bytes are not a
    complete one."""
    order, body = _open(data, "CompressedImage")
    end, field = len(body), "header"
    try:
        stamp_ns, frame_id, pos = _header(body, end, order)
        field = "format"
        fmt, pos = _string(body, pos, end, order.u32.unpack_from)
        field = "data"
        encoded = _data(body, pos, end, order)
    except _Bad as e:
        raise AdapterError(f"CompressedImage: {field} at byte {e.pos + 4} of {end + 4}: {e.problem}") from None
    return RawCompressedImage(stamp_ns, frame_id, fmt, encoded)


def detection_rows_from_cdr(data: bytes | bytearray | memoryview) -> tuple[DetectionRows, int]:
    """The valid rows of a serialized ``vision_msgs/msg/Detection2DArray`` and how many detections were left out.

    Boxes are tlwh pixels (from centre/size); a detection is left out when its box is non-finite or not of
    positive size, or its score (``results[0].hypothesis.score``) is not finite; one without results has score 0
    and class ``""``. Its class is ``results[0].hypothesis.class_id``; one holding NUL rejects the array (the
    node publishes each track's class). ``data`` is not modified. AdapterError, naming the field and its byte
    offset, when the bytes are not a complete Detection2DArray.
    """
    order, body = _open(data, "Detection2DArray")
    end = len(body)
    u32, f64, bbox = order.u32.unpack_from, order.f64.unpack_from, order.bbox.unpack_from
    isfinite = math.isfinite
    boxes: list[tuple[float, float, float, float]] = []
    scores: list[float] = []
    class_ids: list[str] = []
    ids: list[str] = []
    field, i, j = "header.stamp", -1, -1   # what is read now, for the error message
    try:
        if end < 8:
            raise _Bad(0, "truncated")
        sec, nanosec = order.stamp.unpack_from(body, 0)
        field = "header.frame_id"
        frame_id, pos = _string(body, 8, end, u32)
        field = "detections"
        n, pos = _count(body, pos, end, u32, _DETECTION_MIN)
        for i in range(n):
            j = -1
            field = "header.stamp"
            pos += 8 + -pos % 4
            field = "header.frame_id"
            _, pos = _string(body, pos, end, u32)
            field = "results"
            k, pos = _count(body, pos, end, u32, _RESULT_MIN)
            score, class_id = 0.0, ""
            for j in range(k):
                field = "hypothesis.class_id"
                at = pos + -pos % 4
                name, pos = _string(body, pos, end, u32)
                if j == 0 and "\x00" in name:  # the class goes into the tracks, whose encoder cannot write NUL
                    raise _Bad(at, "contains NUL")
                field = "hypothesis.score, pose"
                pos += -pos % 8
                if pos + 8 + _POSE_WITH_COVARIANCE > end:
                    raise _Bad(pos, "truncated")
                if j == 0:
                    (score,) = f64(body, pos)
                    class_id = name
                pos += 8 + _POSE_WITH_COVARIANCE
            j = -1
            field = "bbox"
            pos += -pos % 8
            if pos + 8 * _BBOX_DOUBLES > end:
                raise _Bad(pos, "truncated")
            cx, cy, _theta, w, h = bbox(body, pos)
            pos += 8 * _BBOX_DOUBLES
            field = "id"
            ident, pos = _string(body, pos, end, u32)
            x, y = cx - w / 2.0, cy - h / 2.0
            if w > 0 and h > 0 and isfinite(x) and isfinite(y) and isfinite(w) and isfinite(h) \
                    and isfinite(score):
                boxes.append((x, y, w, h))
                scores.append(score)
                class_ids.append(class_id)
                ids.append(ident)
    except _Bad as e:
        name = field if i < 0 else f"detections[{i}].{field}" if j < 0 else f"detections[{i}].results[{j}].{field}"
        raise AdapterError(f"Detection2DArray: {name} at byte {e.pos + 4} of {end + 4}: {e.problem}") from None
    stamp_ns = sec * NS_PER_S + nanosec
    rows = DetectionRows(stamp_ns, frame_id, np.array(boxes, dtype=np.float64).reshape(-1, 4),
                         np.array(scores, dtype=np.float64), tuple(class_ids), tuple(ids))
    return rows, n - len(boxes)
