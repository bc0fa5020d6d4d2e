"""Direct CDR encoders of the messages written once per frame: the bag converter's and the node's output path.

They write the bytes that rosbags' serializer writes for the messages :mod:`msg_adapters.vision` and
:mod:`msg_adapters.images` build (``test/msg_adapters/test_cdr.py`` checks byte equality, and that rclpy reads
them), without building the message: a generic serializer walks every field of every Detection2D, and copies an
image's pixels. Format: CDR little endian, classic (XCDR1) alignment relative to the end of the 4-byte
encapsulation header, as ROS 2 (rmw_fastrtps) writes it; the layouts are :data:`msg_adapters.layouts.ASSUMED`.

Image encoders return a list of buffers (the message is their concatenation) so that the pixel or file
bytes are never copied; ``b"".join(parts)`` gives the message.
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from msg_adapters.common import split_ns
from msg_adapters.errors import AdapterError
from msg_adapters.vision import check_rows

CDR_LE = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = struct.Struct("<d")
_BBOX = struct.Struct("<5d")
_POSE_REST = struct.pack("<40d", 0.0, 0.0, 0.0, 1.0, *([0.0] * 36))  # after the position: identity rotation, zero cov


class _Buf:
    """Append-only CDR writer over a bytearray; ``pos`` is the offset from the CDR origin (mod 8 matters)."""

    __slots__ = ("b", "origin")

    def __init__(self, start: bytes = CDR_LE, origin: int = 4) -> None:
        self.b = bytearray(start)
        self.origin = origin

    @property
    def pos(self) -> int:
        return len(self.b) - self.origin

    def align(self, n: int) -> None:
        pad = -self.pos % n
        if pad:
            self.b += bytes(pad)

    def u32(self, v: int) -> None:
        self.align(4)
        self.b += _U32.pack(v)

    def u8(self, v: int) -> None:
        self.b.append(v)

    def string(self, s: bytes) -> None:
        self.u32(len(s) + 1)
        self.b += s
        self.b += b"\x00"

    def stamp(self, sec: int, nanosec: int) -> None:
        self.align(4)
        self.b += _STAMP.pack(sec, nanosec)


def _text(s: str, what: str) -> bytes:
    b = str(s).encode("utf-8")
    if b"\x00" in b:
        raise AdapterError(f"{what} {s!r}: strings cannot contain NUL")
    return b


def restamp(cdr: bytes | bytearray | memoryview, stamp_ns: int) -> bytes:
    """A copy of a CDR message whose first field is a ``std_msgs/Header`` with the stamp set to ``stamp_ns``
    (CameraInfo, Odometry, Image, ...: the stamp is bytes 4..12)."""
    out = bytearray(cdr)
    if out[:2] != CDR_LE[:2] or len(out) < 12:
        raise AdapterError("restamp: not a little-endian CDR message with a header first")
    _STAMP.pack_into(out, 4, *split_ns(stamp_ns))
    return bytes(out)


@lru_cache(maxsize=64)
def _prefix_layout(frame_id: str, fmt: str) -> tuple[struct.Struct, bytes, bytes]:
    """Struct packing a CompressedImage up to its data (sec, nsec, frame_id, format, size); its strings."""
    frame, form = _text(frame_id, "frame_id"), _text(fmt, "format")
    w = _Buf()
    w.stamp(0, 0)
    w.string(frame)
    pad1 = -w.pos % 4
    w.string(form)
    pad2 = -w.pos % 4
    return struct.Struct(f"<4siII{len(frame) + 1}s{pad1}xI{len(form) + 1}s{pad2}xI"), frame, form


def compressed_image_prefix(stamp_ns: int, frame_id: str, fmt: str, size: int) -> bytes:
    """The bytes of a ``sensor_msgs/msg/CompressedImage`` before its ``size`` data bytes (the message is this
    prefix followed by the encoded image itself)."""
    if size <= 0:
        raise AdapterError("CompressedImage.data: empty image")
    st, frame, form = _prefix_layout(frame_id, fmt)
    sec, nanosec = split_ns(stamp_ns)
    return st.pack(CDR_LE, sec, nanosec, len(frame) + 1, frame, len(form) + 1, form, size)


def compressed_image_cdr(stamp_ns: int, frame_id: str, data: bytes | memoryview,
                         fmt: str = "jpeg") -> list[bytes | memoryview]:
    """``sensor_msgs/msg/CompressedImage`` as ``[prefix, data]`` (``data`` itself, not a copy)."""
    return [compressed_image_prefix(stamp_ns, frame_id, fmt, memoryview(data).nbytes), data]


def bgr8_image_cdr(stamp_ns: int, frame_id: str, image: np.ndarray) -> list[bytes | memoryview]:
    """``sensor_msgs/msg/Image`` (encoding bgr8, step 3 W) of a uint8 (H, W, 3) array as ``[prefix, pixels]``."""
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3):
        raise AdapterError(f"Image: expected a uint8 (H, W, 3) BGR array, got "
                           f"{getattr(image, 'dtype', type(image).__name__)} {getattr(image, 'shape', '')}")
    h, wd = image.shape[:2]
    pixels = memoryview(np.ascontiguousarray(image)).cast("B")
    w = _Buf()
    w.stamp(*split_ns(stamp_ns))
    w.string(_text(frame_id, "frame_id"))
    w.u32(h)
    w.u32(wd)
    w.string(b"bgr8")
    w.u8(0)  # is_bigendian
    w.u32(3 * wd)
    w.u32(pixels.nbytes)
    return [bytes(w.b), pixels]


class Detection2DArrayEncoder:
    """Encodes ``vision_msgs/msg/Detection2DArray`` messages of one ``frame_id``, with one hypothesis per
    detection whose ``class_id`` is the encoder's ``class_id`` or, per message, one given per detection (the
    layout of :func:`msg_adapters.vision.detection_array`). Strings must be UTF-8 without NUL: AdapterError
    otherwise (for ``frame_id`` and the default ``class_id`` here, before any message is encoded).

    A Detection2D starts 4-aligned; its float64 padding depends on whether it starts 8-aligned, and the
    alignment of the next one on the lengths of its ``class_id`` and ``id``. One ``struct.Struct`` per (start
    parity, class, id length) packs a whole Detection2D; they are built on first use and kept by the encoder."""

    def __init__(self, frame_id: str, class_id: str = "pedestrian") -> None:
        self._frame = _text(frame_id, "frame_id")
        self._class = _text(class_id, "class_id")
        self._structs: dict[tuple[int, bytes, int], tuple[struct.Struct, bytes, int, int]] = {}
        w = _Buf()
        w.stamp(0, 0)
        w.string(self._frame)
        pad = -w.pos % 4
        self._head = struct.Struct(f"<4siII{len(self._frame) + 1}s{pad}xI")  # encapsulation .. detections count
        self._first_parity = (self._head.size - 4) % 8 // 4

    def _layout(self, parity: int, class_id: bytes, id_len: int) -> tuple[struct.Struct, bytes, int, int]:
        """(Struct packing sec, nsec, mid, score, position x y z, the rest of pose and covariance, cx, cy, theta,
        w, h, id length, id bytes and the padding before the next Detection2D; the constant middle bytes; the
        parity of the next Detection2D; that padding's length) for a Detection2D starting at an offset = 4 *
        parity mod 8."""
        start = 4 * parity
        w = _Buf(bytes(start), origin=0)
        w.stamp(0, 0)                     # header.stamp
        head = len(w.b)
        w.string(self._frame)             # header.frame_id
        w.u32(1)                          # results: one ObjectHypothesisWithPose
        w.string(class_id)                # hypothesis.class_id
        w.align(8)                        # hypothesis.score is a float64
        mid = bytes(w.b[head:])
        pos = len(w.b) + 8 + 24 + len(_POSE_REST) + _BBOX.size + 4 + id_len + 1  # score, pose, bbox, id
        pad = -pos % 4                    # the next Detection2D starts 4-aligned
        fmt = f"<iI{len(mid)}sd3d{len(_POSE_REST)}s5dI{id_len + 1}s{pad}x"
        return struct.Struct(fmt), mid, ((pos + pad) % 8) // 4, pad

    def encode(self, stamp_ns: int, boxes_tlwh: np.ndarray | Sequence[Sequence[float]],
               scores: np.ndarray | Sequence[float], ids: Sequence[str | int] | None = None, *,
               validate: bool = True, positions: Sequence[Sequence[float] | None] | None = None,
               class_ids: Sequence[str] | None = None) -> bytes:
        """The CDR bytes of a Detection2DArray of N tlwh boxes (px), scores and ids (``""`` when None).
        ``class_ids`` gives each detection its class (default: the encoder's ``class_id`` for all).
        ``positions`` (one (x, y) in metres or None per box) sets ``results[0].pose.pose.position`` to (x, y, 0)
        (a track's place on the ground); None and no ``positions`` leave it at the origin.
        ``validate=False`` skips :func:`~msg_adapters.vision.check_rows` for rows already checked (finite,
        positive sizes, matching lengths), such as those ``read_mot_file`` returns; ids may then also be
        UTF-8 ``bytes``."""
        if validate:
            boxes, sc, id_strs = check_rows(boxes_tlwh, scores, ids)
        else:
            boxes, sc = boxes_tlwh, scores  # type: ignore[assignment]
            id_strs = ("",) * len(boxes) if ids is None else [i if isinstance(i, (str, bytes)) else str(i) for i in ids]
        sec, nanosec = split_ns(stamp_ns)
        frame = self._frame
        parts = [self._head.pack(CDR_LE, sec, nanosec, len(frame) + 1, frame, len(boxes))]
        parity = self._first_parity
        structs, layout, rest = self._structs, self._layout, _POSE_REST
        box_list = boxes.tolist() if isinstance(boxes, np.ndarray) else boxes
        score_list = sc.tolist() if isinstance(sc, np.ndarray) else sc
        if positions is not None and len(positions) != len(box_list):
            raise AdapterError(f"{len(positions)} positions for {len(box_list)} boxes")
        places = [(0.0, 0.0) if p is None else (float(p[0]), float(p[1]))
                  for p in (positions if positions is not None else [None] * len(box_list))]
        if class_ids is None:
            classes: Sequence[bytes] = (self._class,) * len(box_list)
        elif len(class_ids) != len(box_list):
            raise AdapterError(f"{len(class_ids)} class ids for {len(box_list)} boxes")
        else:
            classes = [_text(c, "class_id") for c in class_ids]
        for (x, y, bw, bh), s, ident, (px, py), cls in zip(box_list, score_list, id_strs, places, classes):
            idb = ident if type(ident) is bytes else _text(ident, "id") if ident else b""
            key = (parity, cls, len(idb))
            entry = structs.get(key)
            if entry is None:
                entry = structs[key] = layout(*key)
            st, mid, parity, pad = entry
            parts.append(st.pack(sec, nanosec, mid, s, px, py, 0.0, rest, x + bw / 2.0, y + bh / 2.0, 0.0, bw, bh,
                                 len(idb) + 1, idb))
        if len(parts) > 1 and pad:
            parts[-1] = parts[-1][:-pad]  # no padding after the last Detection2D
        return b"".join(parts)

