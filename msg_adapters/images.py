"""``sensor_msgs/msg/CompressedImage`` and ``sensor_msgs/msg/Image`` for either flavour.

Images on the project side are numpy uint8 BGR (H, W, 3) arrays, as OpenCV decodes them. A compressed image
carries the encoded file bytes unchanged; ``format`` is ``"jpeg"`` or ``"png"`` (what image_transport's
compressed plugin and Foxglove accept).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from msg_adapters.common import header
from msg_adapters.errors import AdapterError
from msg_adapters.factory import MessageFactory

COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
_CHANNELS = {"bgr8": 3, "rgb8": 3, "mono8": 1}


def compressed_image(f: MessageFactory, stamp_ns: int, frame_id: str, data: bytes | memoryview,
                     fmt: str = "jpeg") -> Any:
    """A CompressedImage holding the encoded bytes ``data`` as they are (no re-encoding)."""
    if len(data) == 0:
        raise AdapterError("CompressedImage.data: empty image")
    return f.new(COMPRESSED_IMAGE, header=header(f, stamp_ns, frame_id), format=str(fmt),
                 data=f.uint8_array(data))


def bgr8_image(f: MessageFactory, stamp_ns: int, frame_id: str, image: np.ndarray) -> Any:
    """An Image with encoding ``bgr8`` from a uint8 (H, W, 3) BGR array (row-major, step = 3 W)."""
    if not (isinstance(image, np.ndarray) and image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3):
        raise AdapterError(f"Image: expected a uint8 (H, W, 3) BGR array, got "
                           f"{getattr(image, 'dtype', type(image).__name__)} {getattr(image, 'shape', '')}")
    h, w = image.shape[:2]
    return f.new(IMAGE, header=header(f, stamp_ns, frame_id), height=h, width=w, encoding="bgr8",
                 is_bigendian=0, step=3 * w, data=f.uint8_array(np.ascontiguousarray(image)))


def compressed_image_bytes(msg: Any) -> bytes:
    """The encoded bytes of a CompressedImage (a copy; the message is not modified)."""
    return bytes(memoryview(msg.data).cast("B")) if not isinstance(msg.data, (list, tuple)) else bytes(msg.data)


def image_to_bgr(msg: Any, copy: bool = True) -> np.ndarray:
    """A uint8 (H, W, 3) BGR array from an Image with encoding bgr8, rgb8 or mono8 (honours ``step``); also from
    a :class:`~msg_adapters.cdr_reader.RawImage`. A new array, or with ``copy=False`` a read-only view of
    ``msg.data`` where the encoding is bgr8 (for data the caller owns, such as a raw subscription's bytes)."""
    enc = str(msg.encoding)
    if enc not in _CHANNELS:
        raise AdapterError(f"Image.encoding {enc!r}: supported are {', '.join(_CHANNELS)}")
    h, w, step, ch = int(msg.height), int(msg.width), int(msg.step), _CHANNELS[enc]
    raw = np.frombuffer(memoryview(msg.data).cast("B"), dtype=np.uint8) \
        if not isinstance(msg.data, (list, tuple)) else np.array(msg.data, dtype=np.uint8)
    if step < w * ch or raw.size < step * h:
        raise AdapterError(f"Image {w}x{h} {enc}: step {step} and {raw.size} data bytes are too small")
    rows = raw[: step * h].reshape(h, step)[:, : w * ch].reshape(h, w, ch)
    if enc == "bgr8":
        if copy:
            return rows.copy()
        rows.flags.writeable = False
        return rows
    if enc == "rgb8":
        return rows[:, :, ::-1].copy()
    return np.repeat(rows, 3, axis=2)


def compressed_image_to_bgr(msg: Any) -> np.ndarray:
    """A new uint8 (H, W, 3) BGR array decoded (OpenCV) from a CompressedImage (or a
    :class:`~msg_adapters.cdr_reader.RawCompressedImage`); AdapterError if it fails. ``msg.data`` is read in
    place, not copied."""
    import cv2

    data = np.frombuffer(memoryview(msg.data).cast("B"), dtype=np.uint8) \
        if not isinstance(msg.data, (list, tuple)) else np.array(msg.data, dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    if image is None:
        raise AdapterError(f"CompressedImage ({str(msg.format)!r}, {data.size} bytes): does not decode")
    return image
